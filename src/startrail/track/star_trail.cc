#include "startrail/track/star_trail.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"

namespace startrail {

namespace fs = std::filesystem;

std::vector<fs::path> list_image_files(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw Error(fmt::format("'{}' is not a folder", dir.string()));
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    if (detect_image_format(entry.path()) != ImageFormat::kUnknown) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw Error(
        fmt::format("'{}': no image files (FITS, PNG, TIFF, JPEG, PNM) found", dir.string()));
  return files;
}

Image max_stack(const std::vector<fs::path>& frames) {
  if (frames.empty()) throw Error("max_stack: no frames given");
  Image acc = read_image(frames.front());
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const Image img = read_image(frames[k]);
    if (img.width != acc.width || img.height != acc.height)
      throw Error(
          fmt::format("'{}': image is {} x {}, but '{}' is {} x {}; all frames must "
                      "have the same size",
                      frames[k].string(), img.width, img.height, frames.front().string(), acc.width,
                      acc.height));
    for (std::size_t i = 0; i < acc.data.size(); ++i)
      acc.data[i] = std::max(acc.data[i], img.data[i]);
  }
  return acc;
}

Rgb trajectory_colour(int id) {
  // Hue from the golden ratio, full saturation except a little white, full value.
  double h = std::fmod(0.13 + 0.6180339887498949 * id, 1.0);
  if (h < 0) h += 1.0;
  const double s = 0.8, v = 1.0;
  const double hh = h * 6.0;
  const int sector = static_cast<int>(hh) % 6;
  const double f = hh - std::floor(hh);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = 0, g = 0, b = 0;
  switch (sector) {
    case 0:
      r = v, g = t, b = p;
      break;
    case 1:
      r = q, g = v, b = p;
      break;
    case 2:
      r = p, g = v, b = t;
      break;
    case 3:
      r = p, g = q, b = v;
      break;
    case 4:
      r = t, g = p, b = v;
      break;
    default:
      r = v, g = p, b = q;
      break;
  }
  auto byte = [](double c) { return static_cast<std::uint8_t>(std::lround(255.0 * c)); };
  return {byte(r), byte(g), byte(b)};
}

RgbImage render_star_trail(const std::vector<Trajectory>& trajectories,
                           const StarTrailOptions& options, const Image* background) {
  int w = options.width, h = options.height;
  if (w < 0 || h < 0) throw Error("star trail: width and height must be >= 0");
  if (background && !background->empty()) {
    if (w == 0) w = background->width;
    if (h == 0) h = background->height;
  }
  if (w == 0 || h == 0) {
    double mx = 0, my = 0;
    for (const auto& t : trajectories)
      for (const auto& p : t.points) {
        mx = std::max(mx, p.x);
        my = std::max(my, p.y);
      }
    auto side = [](double m) {
      return static_cast<int>(std::clamp(std::ceil(m) + 1.0, 16.0, 8192.0));
    };
    if (w == 0) w = side(mx);
    if (h == 0) h = side(my);
  }
  // Bounded memory: 3 bytes per pixel, at most 64 Mpx (192 MiB).
  if (static_cast<long long>(w) * h > (64LL << 20))
    throw Error(
        fmt::format("star trail: {} x {} px is more than the 64 Mpx (192 MiB) a picture may "
                    "take; give a smaller --width/--height",
                    w, h));
  RgbImage img(w, h, 0);
  const bool have_bg = background && !background->empty();
  if (have_bg) {
    const RgbImage grey = render_grey(*background, options.stretch);
    const int cw = std::min(w, grey.width), ch = std::min(h, grey.height);
    for (int y = 0; y < ch; ++y)
      for (int x = 0; x < cw; ++x) std::copy_n(grey.at(x, y), 3, img.at(x, y));
  }
  if (have_bg && !options.draw_trajectories) return img;
  for (const auto& t : trajectories) {
    const Rgb c = trajectory_colour(t.id);
    for (std::size_t k = 1; k < t.points.size(); ++k)
      draw_line(img, t.points[k - 1].x, t.points[k - 1].y, t.points[k].x, t.points[k].y, c);
    if (options.draw_points)
      for (const auto& p : t.points) {
        if (!(p.x > -2 && p.x < w + 1 && p.y > -2 && p.y < h + 1)) continue;  // off the picture
        const int px = static_cast<int>(std::lround(p.x)), py = static_cast<int>(std::lround(p.y));
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) draw_pixel(img, px + dx, py + dy, c);
      }
  }
  return img;
}

}  // namespace startrail
