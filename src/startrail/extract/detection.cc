#include "startrail/extract/detection.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "startrail/core/error.h"

namespace startrail {

namespace {

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

void unite(std::vector<int>& parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a == b) return;
  if (a < b)
    parent[b] = a;
  else
    parent[a] = b;
}

struct LocalMax {
  int x, y;
  float value;
};

bool is_blended(const Image& image, const Component& c, const DetectionOptions& o) {
  if (c.pixels < 5) return false;
  std::vector<LocalMax> maxima;
  for (const PixelRun& r : c.runs)
    for (int x = r.x0; x < r.x1; ++x) {
      const float v = image.at(x, r.y);
      bool is_max = true;
      for (int dy = -1; dy <= 1 && is_max; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          int u = x + dx, w = r.y + dy;
          if (u < 0 || w < 0 || u >= image.width || w >= image.height) continue;
          const float n = image.at(u, w);
          // Ties: only the first in raster order counts as the maximum.
          if (n > v || (n == v && (dy < 0 || (dy == 0 && dx < 0)))) {
            is_max = false;
            break;
          }
        }
      if (is_max) maxima.push_back({x, r.y, v});
    }
  if (maxima.size() < 2) return false;
  std::sort(maxima.begin(), maxima.end(),
            [](const LocalMax& a, const LocalMax& b) { return a.value > b.value; });
  if (maxima.size() > 16) maxima.resize(16);
  const LocalMax& main = maxima[0];
  for (std::size_t i = 1; i < maxima.size(); ++i) {
    const LocalMax& m = maxima[i];
    const double h = m.value - c.background;
    if (h < o.sigma_k * c.noise) continue;
    const double dx = main.x - m.x, dy = main.y - m.y;
    const double dist = std::hypot(dx, dy);
    if (dist < o.deblend_min_separation) continue;
    const int steps = static_cast<int>(std::ceil(dist));
    double lowest = m.value;
    for (int s = 1; s < steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      const int px = static_cast<int>(std::lround(m.x + t * dx));
      const int py = static_cast<int>(std::lround(m.y + t * dy));
      lowest = std::min(lowest, static_cast<double>(image.at(px, py)));
    }
    const double dip = m.value - lowest;
    if (dip > std::max(o.deblend_contrast_sigma * c.noise, o.deblend_contrast_fraction * h))
      return true;
  }
  return false;
}

}  // namespace

DetectionResult detect_components(const Image& image, const BackgroundMap& bg,
                                  const DetectionOptions& o) {
  if (!(o.sigma_k > 0))
    throw Error(fmt::format("detection: sigma_k must be > 0, got {}", o.sigma_k));
  if (o.min_pixels < 1)
    throw Error(fmt::format("detection: min_pixels must be >= 1, got {}", o.min_pixels));
  if (o.max_pixels < o.min_pixels)
    throw Error(
        fmt::format("detection: max_pixels ({}) < min_pixels ({})", o.max_pixels, o.min_pixels));
  DetectionResult result;
  if (image.empty()) return result;
  if (bg.width != image.width || bg.height != image.height)
    throw Error(fmt::format("detection: background map is {}x{}, image {}x{}", bg.width, bg.height,
                            image.width, image.height));
  const int w = image.width, h = image.height;
  // Threshold grid: bilinear interpolation is linear, so interpolating level + k·σ per tile
  // equals level + k·σ of the interpolated maps; one row pass instead of three.
  std::vector<float> thr_grid(bg.level.size());
  for (std::size_t i = 0; i < thr_grid.size(); ++i)
    thr_grid[i] = bg.level[i] + static_cast<float>(o.sigma_k) * bg.noise[i];
  std::vector<float> thr(static_cast<std::size_t>(w));
  std::vector<PixelRun> runs;
  runs.reserve(1024);
  std::vector<int> parent;
  parent.reserve(1024);
  std::size_t prev_begin = 0, prev_end = 0;
  for (int y = 0; y < h; ++y) {
    bg.row(thr_grid, y, thr.data());
    const float* t = thr.data();
    const float* row = image.data.data() + static_cast<std::size_t>(y) * w;
    const std::size_t cur_begin = runs.size();
    int x = 0;
    while (x < w) {
      // Fast skip of pixels at or below the threshold (NaN compares false: never above):
      // blocks of 16 first (vectorised), then single pixels.
      while (x + 16 <= w) {
        int any = 0;
        for (int j = 0; j < 16; ++j) any |= row[x + j] > t[x + j];
        if (any) break;
        x += 16;
      }
      while (x < w && !(row[x] > t[x])) ++x;
      if (x >= w) break;
      const int x0 = x;
      while (x < w && row[x] > t[x]) ++x;
      runs.push_back({y, x0, x});
      parent.push_back(static_cast<int>(runs.size() - 1));
    }
    const std::size_t cur_end = runs.size();
    // 8-connectivity with the previous row: [a.x0, a.x1) and [b.x0, b.x1) touch if
    // a.x0 <= b.x1 and b.x0 <= a.x1.
    std::size_t p = prev_begin;
    for (std::size_t c = cur_begin; c < cur_end; ++c) {
      while (p < prev_end && runs[p].x1 < runs[c].x0) ++p;
      for (std::size_t q = p; q < prev_end && runs[q].x0 <= runs[c].x1; ++q)
        unite(parent, static_cast<int>(c), static_cast<int>(q));
    }
    prev_begin = cur_begin;
    prev_end = cur_end;
  }
  if (runs.empty()) return result;
  // Group runs by root (roots are the smallest index of their set: raster order).
  const int nruns = static_cast<int>(runs.size());
  std::vector<int> label(static_cast<std::size_t>(nruns), -1);
  std::vector<int> root_to_component(static_cast<std::size_t>(nruns), -1);
  std::vector<Component> all;
  for (int i = 0; i < nruns; ++i) {
    const int r = find_root(parent, i);
    if (root_to_component[r] < 0) {
      root_to_component[r] = static_cast<int>(all.size());
      all.emplace_back();
    }
    label[i] = root_to_component[r];
  }
  for (auto& c : all) {
    c.x_min = w;
    c.y_min = h;
    c.x_max = -1;
    c.y_max = -1;
    c.peak_value = -INFINITY;
  }
  const float saturation = static_cast<float>(image.info.saturation);
  for (int i = 0; i < nruns; ++i) {
    Component& c = all[label[i]];
    const PixelRun& r = runs[i];
    c.runs.push_back(r);
    c.pixels += r.x1 - r.x0;
    c.x_min = std::min(c.x_min, r.x0);
    c.x_max = std::max(c.x_max, r.x1 - 1);
    c.y_min = std::min(c.y_min, r.y);
    c.y_max = std::max(c.y_max, r.y);
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * w;
    for (int x = r.x0; x < r.x1; ++x) {
      if (row[x] > c.peak_value) {
        c.peak_value = row[x];
        c.peak_x = x;
        c.peak_y = r.y;
      }
      if (row[x] >= saturation) c.saturated = true;
    }
  }
  result.found = static_cast<int>(all.size());
  for (auto& c : all) {
    if (c.pixels < o.min_pixels) {
      ++result.rejected_small;
      continue;
    }
    if (c.pixels > o.max_pixels) {
      ++result.rejected_large;
      continue;
    }
    c.background = bg.level_at(c.peak_x, c.peak_y);
    c.noise = bg.noise_at(c.peak_x, c.peak_y);
    if (o.min_neighbour_fraction > 0) {
      const double peak = c.peak_value - c.background;
      double best = -INFINITY;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int u = c.peak_x + dx, v = c.peak_y + dy;
          if ((dx == 0 && dy == 0) || u < 0 || v < 0 || u >= w || v >= h) continue;
          const float val = image.at(u, v);
          if (std::isfinite(val)) best = std::max(best, val - c.background);
        }
      if (best < o.min_neighbour_fraction * peak) {
        ++result.rejected_hot;
        continue;
      }
    }
    c.touches_edge = c.x_min == 0 || c.y_min == 0 || c.x_max == w - 1 || c.y_max == h - 1;
    c.blended = is_blended(image, c, o);
    result.components.push_back(std::move(c));
  }
  return result;
}

}  // namespace startrail
