// Extraction on the two real night-sky frames (STARTRAIL_SHARED_DIR/data/real, 1024 × 768,
// 12-bit data × 16, the first with saturated pixels). The points must be stars, not noise:
// they are stable under small changes of the threshold. An overlay PNG (full frame and a 3×
// magnified crop) is written for inspection by eye; its path is printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "startrail/extract/extractor.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"

namespace startrail {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> real_frames() {
  std::vector<fs::path> v;
  const fs::path dir = fs::path(STARTRAIL_SHARED_DIR) / "data" / "real";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return v;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".tiff") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

ExtractResult run(const Image& img, double k, CentroidMethod m = CentroidMethod::kCog) {
  ExtractOptions o;
  o.detection.sigma_k = k;
  o.method = m;
  return extract_star_points(img, o);
}

// Index of the point of `in` within `reach` px of p, -1 if none.
int find_near(const std::vector<StarPoint>& in, const StarPoint& p, double reach) {
  int best = -1;
  double best_d = reach;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const double d = std::hypot(in[i].x - p.x, in[i].y - p.y);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

void write_overlays(const Image& img, const std::vector<StarPoint>& pts, const fs::path& stem) {
  RgbImage rgb = render_grey(img);
  for (const auto& p : pts)
    draw_circle(rgb, p.x, p.y, 6, p.flags & kFlagSaturated ? kYellow : kGreen);
  write_png_rgb(stem.string() + "_full.png", rgb);
  // 3× crop of the central 320 × 240 pixels, stretched on the crop alone.
  const int cw = 320, ch = 240, x0 = (img.width - cw) / 2, y0 = (img.height - ch) / 2, s = 3;
  Image crop(cw, ch);
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x) crop.at(x, y) = img.at(x0 + x, y0 + y);
  RgbImage small = render_grey(crop);
  RgbImage big(cw * s, ch * s);
  for (int y = 0; y < ch * s; ++y)
    for (int x = 0; x < cw * s; ++x) std::copy_n(small.at(x / s, y / s), 3, big.at(x, y));
  for (const auto& p : pts)
    if (p.x >= x0 && p.x < x0 + cw && p.y >= y0 && p.y < y0 + ch)
      draw_circle(big, (p.x - x0 + 0.5) * s - 0.5, (p.y - y0 + 0.5) * s - 0.5, 12, kGreen);
  write_png_rgb(stem.string() + "_crop.png", big);
}

TEST(RealFrames, PointsAreStableStarsUnderThresholdChanges) {
  const auto frames = real_frames();
  if (frames.empty()) GTEST_SKIP() << "no real frames in " << STARTRAIL_SHARED_DIR << "/data/real";
  int index = 0;
  for (const auto& path : frames) {
    const Image img = read_image(path);
    ASSERT_EQ(img.width, 1024);
    ASSERT_EQ(img.height, 768);
    const ExtractResult r5 = run(img, 5.0), r45 = run(img, 4.5), r55 = run(img, 5.5);
    const auto& d = r5.diagnostics;
    std::printf(
        "%s: background %.1f ADU, noise %.2f ADU, %d components, %d small, %d hot, "
        "%d large -> %zu points (k=4.5: %zu, k=5.5: %zu), %.2f ms\n",
        path.filename().c_str(), d.background, d.noise, d.components_found, d.rejected_small,
        d.rejected_hot, d.rejected_large, r5.points.size(), r45.points.size(), r55.points.size(),
        d.elapsed_ms);
    ASSERT_GE(r5.points.size(), 20u);
    ASSERT_LE(r5.points.size(), 1000u);
    // ≥ 95 % of the k = 5 points re-found within 0.5 px at k = 4.5 and 5.5 (at 5.5 a point
    // just above 5σ may drop out: count only those clearly above it, peak > 6.5σ and ≥ 6
    // pixels at 5σ — an undersampled 3-pixel star loses its pixels between 5σ and 5.5σ).
    int refound45 = 0, refound55 = 0, eligible55 = 0, refound55_all = 0;
    for (const auto& p : r5.points) {
      refound45 += find_near(r45.points, p, 0.5) >= 0;
      refound55_all += find_near(r55.points, p, 0.5) >= 0;
      if (p.peak > 6.5 * d.noise && p.pixels >= 6) {
        ++eligible55;
        refound55 += find_near(r55.points, p, 0.5) >= 0;
      }
    }
    EXPECT_GE(refound45, 0.95 * static_cast<double>(r5.points.size())) << path;
    EXPECT_GE(refound55, 0.95 * eligible55) << path;
    std::printf(
        "  re-found within 0.5 px: k=4.5 %d of %zu; k=5.5 %d of %d (peak > 6.5 sigma, >= 6 px)\n",
        refound45, r5.points.size(), refound55, eligible55);
    // The brightest 20 are the same stars at all three thresholds: each is among the
    // brightest 25 at k = 4.5 and 5.5 (flux ranks near the cut may swap), within 0.25 px
    // (the CoG of a 6–10 pixel component moves by ~0.1 px when a pixel joins it).
    auto brightest = [](std::vector<StarPoint> v, std::size_t n) {
      std::sort(v.begin(), v.end(),
                [](const StarPoint& a, const StarPoint& b) { return a.flux > b.flux; });
      v.resize(std::min(n, v.size()));
      return v;
    };
    const std::vector<StarPoint> bright = brightest(r5.points, 20);
    const std::vector<StarPoint> b45 = brightest(r45.points, 25), b55 = brightest(r55.points, 25);
    double worst = 0;
    for (const auto& p : bright) {
      const int i45 = find_near(b45, p, 0.25), i55 = find_near(b55, p, 0.25);
      EXPECT_GE(i45, 0) << p.x << "," << p.y;
      EXPECT_GE(i55, 0) << p.x << "," << p.y;
      if (i45 >= 0) worst = std::max(worst, std::hypot(b45[i45].x - p.x, b45[i45].y - p.y));
      if (i55 >= 0) worst = std::max(worst, std::hypot(b55[i55].x - p.x, b55[i55].y - p.y));
    }
    std::printf("  brightest 20: largest CoG shift between k = 4.5/5/5.5: %.3f px\n", worst);
    // The Gaussian fit agrees with the CoG on the bright unsaturated stars (< 0.4 px; with
    // the default matched filter the CoG aperture of a star of peak SNR ~15 is the ~30
    // filtered pixels above 5σ_f instead of the 7 raw ones: measured worst 0.36 px, 0.24
    // px with filter none).
    const ExtractResult g = run(img, 5.0, CentroidMethod::kGauss);
    double worst_g = 0;
    for (const auto& p : bright) {
      if (p.flags & (kFlagSaturated | kFlagEdge | kFlagBlended)) continue;
      const int j = find_near(g.points, p, 0.4);
      EXPECT_GE(j, 0) << p.x << "," << p.y;
      if (j >= 0) worst_g = std::max(worst_g, std::hypot(g.points[j].x - p.x, g.points[j].y - p.y));
    }
    std::printf("  brightest 20: largest gauss - cog difference %.3f px\n", worst_g);
    if (index == 0) {  // the first frame has saturated stars, flagged
      const bool any_saturated = std::any_of(r5.points.begin(), r5.points.end(), [](auto& p) {
        return (p.flags & kFlagSaturated) != 0;
      });
      EXPECT_TRUE(any_saturated);
    }
    const fs::path stem =
        fs::path(::testing::TempDir()) / ("startrail_extract_real_" + std::to_string(index));
    write_overlays(img, r5.points, stem);
    std::printf("overlay: %s_full.png, %s_crop.png\n", stem.c_str(), stem.c_str());
    ++index;
  }
}

}  // namespace
}  // namespace startrail
