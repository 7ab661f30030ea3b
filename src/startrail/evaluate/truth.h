#pragma once
// The simulator's per-star truth (truth_stars.csv), read back for evaluation.
// Pixel convention (DESIGN.md): centre of the top-left pixel at (0, 0), x right, y down.
#include <filesystem>
#include <vector>

namespace startrail {

struct TruthStar {
  int frame = 0;
  long long hip = 0;
  double vmag = 0;
  double x_mid = 0, y_mid = 0;  // true position at mid-exposure, px
  double x_avg = 0, y_avg = 0;  // exposure-averaged true position, px
  double photons = 0;           // expected photo-electrons over the exposure
};

// Reads truth_stars.csv (columns frame,hip,vmag,x_mid,y_mid,x_avg,y_avg,photons; others
// ignored). Throws Error naming the file and line on missing columns or bad values.
std::vector<TruthStar> read_truth_stars(const std::filesystem::path& path);

}  // namespace startrail
