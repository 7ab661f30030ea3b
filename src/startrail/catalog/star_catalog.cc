#include "startrail/catalog/star_catalog.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <unordered_map>

#include "startrail/catalog/stellarium_reader.h"
#include "startrail/catalog/text_readers.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

constexpr double kMasToRad = kArcsecToRad / 1000.0;
constexpr int kBands = 180;  // declination bands of 1°

std::filesystem::path resolve_dir(const CatalogOptions& o) {
  if (!o.dir.empty()) return o.dir;
  if (const char* env = std::getenv(kCatalogDirEnv); env != nullptr && *env != '\0') return env;
  return kDefaultStellariumDir;
}

std::string install_hint() {
  return "install the Debian package with 'apt-get install --no-install-recommends "
         "stellarium-data', or point --catalog-dir / $STARTRAIL_CATALOG_DIR at a folder holding "
         "the Stellarium star files";
}

// Flux-sum magnitude of two unresolved stars.
double combined_magnitude(double m1, double m2) {
  return -2.5 * std::log10(std::pow(10.0, -0.4 * m1) + std::pow(10.0, -0.4 * m2));
}

struct MergeResult {
  std::size_t merged = 0;
  std::size_t spurious = 0;
};

constexpr long long kArcturusHip = 69673;

// Same-HIP entries within merge_radius are one unresolved star (double-star components the
// sensor cannot separate): keep the brightest entry's astrometry, with the flux-sum
// magnitude. Stellarium's second Arcturus (HIP 69673 at V 3.45, 0.25" from the real one) is
// a spurious record, not a companion: dropped without adding its flux.
MergeResult merge_duplicates(std::vector<CatalogStar>& stars, double radius_arcsec, double epoch) {
  MergeResult r;
  std::vector<bool> drop(stars.size(), false);
  for (std::size_t i = 0; i < stars.size(); ++i) {
    if (stars[i].hip == kArcturusHip && stars[i].vmag > 3.0) {
      drop[i] = true;
      ++r.spurious;
    }
  }
  std::unordered_map<long long, std::vector<std::size_t>> by_hip;
  if (radius_arcsec > 0) {
    for (std::size_t i = 0; i < stars.size(); ++i)
      if (stars[i].hip > 0 && !drop[i]) by_hip[stars[i].hip].push_back(i);
  }
  const double radius_rad = radius_arcsec * kArcsecToRad;
  for (auto& [hip, idx] : by_hip) {
    if (idx.size() < 2) continue;
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
      return stars[a].vmag < stars[b].vmag || (stars[a].vmag == stars[b].vmag && a < b);
    });
    std::vector<std::size_t> kept;
    for (std::size_t i : idx) {
      Eigen::Vector3d ui = propagate_unit(stars[i], epoch);
      bool absorbed = false;
      for (std::size_t k : kept) {
        if (angle_between(ui, propagate_unit(stars[k], epoch)) <= radius_rad) {
          stars[k].vmag = combined_magnitude(stars[k].vmag, stars[i].vmag);
          drop[i] = true;
          ++r.merged;
          absorbed = true;
          break;
        }
      }
      if (!absorbed) kept.push_back(i);
    }
  }
  std::size_t w = 0;
  for (std::size_t i = 0; i < stars.size(); ++i)
    if (!drop[i]) stars[w++] = stars[i];
  stars.resize(w);
  return r;
}

}  // namespace

Eigen::Vector3d propagate_unit(const CatalogStar& s, double julian_epoch) {
  const double ra = s.ra_deg * kDegToRad, dec = s.dec_deg * kDegToRad;
  const double ca = std::cos(ra), sa = std::sin(ra), cd = std::cos(dec), sd = std::sin(dec);
  const Eigen::Vector3d u(cd * ca, cd * sa, sd);
  const double dt = julian_epoch - s.epoch_jyear;
  if (dt == 0 || (s.pmra_masyr == 0 && s.pmdec_masyr == 0)) return u;
  const Eigen::Vector3d east(-sa, ca, 0);
  const Eigen::Vector3d north(-sd * ca, -sd * sa, cd);
  // Straight-line motion at constant speed across the line of sight (zero radial velocity).
  return (u + dt * kMasToRad * (s.pmra_masyr * east + s.pmdec_masyr * north)).normalized();
}

StarCatalog StarCatalog::from_stars(std::vector<CatalogStar> stars, double epoch_jyear) {
  StarCatalog c;
  c.stars_ = std::move(stars);
  c.epoch_ = epoch_jyear;
  std::stable_sort(c.stars_.begin(), c.stars_.end(),
                   [](const CatalogStar& a, const CatalogStar& b) { return a.vmag < b.vmag; });
  for (auto& s : c.stars_) s.unit = propagate_unit(s, epoch_jyear);
  c.summary_.stars = c.stars_.size();
  c.summary_.epoch_jyear = epoch_jyear;
  c.summary_.epoch_assumption = "as given per star";
  if (!c.stars_.empty()) {
    c.summary_.min_vmag = c.stars_.front().vmag;
    c.summary_.max_vmag = c.stars_.back().vmag;
  }
  for (const auto& s : c.stars_) {
    if (s.epoch_jyear == 1991.25) ++c.summary_.at_j1991;
    if (s.epoch_jyear == 2000.0) ++c.summary_.at_j2000;
  }
  c.build_index();
  return c;
}

StarCatalog StarCatalog::load_default(double max_vmag, double epoch_jyear) {
  CatalogOptions o;
  o.max_vmag = max_vmag;
  o.epoch_jyear = epoch_jyear;
  return load(o);
}

StarCatalog StarCatalog::load(const CatalogOptions& o) {
  if (!std::isfinite(o.max_vmag)) throw Error("catalog: magnitude limit must be finite");
  if (!std::isfinite(o.epoch_jyear)) throw Error("catalog: epoch must be finite");
  std::vector<CatalogStar> all;
  CatalogSummary sum;
  std::string assumption;
  if (o.source == CatalogSource::stellarium) {
    const std::filesystem::path dir = resolve_dir(o);
    if (!std::filesystem::is_directory(dir)) {
      throw Error(
          fmt::format("star catalog folder '{}' does not exist: {}", dir.string(), install_hint()));
    }
    std::vector<std::filesystem::path> files{dir / "stars_0_0v0_8.cat"};
    if (o.max_vmag > 6.0) files.push_back(dir / "stars_1_0v0_8.cat");
    // File 2 (V 7.5–9, complete there; 150,826 records, with the Hipparcos stars fainter than
    // V 9 too) has the same 28-byte records at level 2: read only when asked for, so that the
    // usual limits (V < 6–7.5) cost nothing more. A folder without it (a trimmed install)
    // keeps the V 7.5 limit, said in the assumptions.
    const std::filesystem::path file2 = dir / "stars_2_0v0_8.cat";
    const bool deep = o.max_vmag > 7.5 && std::filesystem::exists(file2);
    if (deep) files.push_back(file2);
    for (const auto& f : files) {
      if (!std::filesystem::exists(f)) {
        throw Error(
            fmt::format("star catalog file '{}' is missing: {}", f.string(), install_hint()));
      }
      StellariumFile sf = read_stellarium_file(f);
      sum.files_read.push_back(f.string());
      sum.records_read += sf.stars.size();
      for (auto& s : sf.stars) {
        bool j2000 = false;
        switch (o.stellarium_epoch_rule) {
          case StellariumEpochRule::microdegree_grid:
            // File 2 holds J2000 positions throughout (Tycho-2's epoch): its fastest stars,
            // Barnard's, Kapteyn's and GJ 1 (5–10″/yr), sit within 0.4″ of their J2000
            // places, 50–90″ from where J1991.25 would put them, and are off the grid.
            j2000 = sf.header.level >= 2 || on_microdegree_grid(s, sf.header.level);
            break;
          case StellariumEpochRule::magnitude:
            j2000 = s.vmag < o.stellarium_j2000_below_vmag;
            break;
          case StellariumEpochRule::all_j1991:
            break;
          case StellariumEpochRule::all_j2000:
            j2000 = true;
            break;
        }
        s.epoch_jyear = j2000 ? 2000.0 : 1991.25;
        all.push_back(s);
      }
    }
    switch (o.stellarium_epoch_rule) {
      case StellariumEpochRule::microdegree_grid:
        assumption =
            "Stellarium positions lying on a 1e-6 deg grid in RA and Dec are taken at J2000.0 "
            "(copied from a J2000 source), all others at the Hipparcos epoch J1991.25";
        if (deep) assumption += "; file 2 (V > 7.5) entirely at J2000.0";
        break;
      case StellariumEpochRule::magnitude:
        assumption = fmt::format(
            "Stellarium positions taken at J2000.0 for V < {:g}, J1991.25 for all others",
            o.stellarium_j2000_below_vmag);
        break;
      case StellariumEpochRule::all_j1991:
        assumption = "all Stellarium positions taken at J1991.25";
        break;
      case StellariumEpochRule::all_j2000:
        assumption = "all Stellarium positions taken at J2000.0";
        break;
    }
    if (o.max_vmag > 7.5 && !deep) {
      assumption += "; note: only files 0 and 1 are read (no stars_2_0v0_8.cat), complete to V 7.5";
    } else if (o.max_vmag > 9.0) {
      assumption += "; note: files 0-2 are read, complete to V 9 (fainter: Hipparcos stars only)";
    }
  } else if (o.source == CatalogSource::hip_main || o.source == CatalogSource::csv) {
    if (o.file.empty()) {
      throw Error(fmt::format("catalog source '{}' needs a file (--file)",
                              o.source == CatalogSource::hip_main ? "hip_main" : "csv"));
    }
    TextCatalog t = o.source == CatalogSource::hip_main
                        ? read_hip_main(o.file)
                        : read_catalog_csv(o.file, o.csv_epoch_jyear);
    sum.files_read.push_back(o.file.string());
    sum.records_read = t.stars.size();
    all = std::move(t.stars);
    assumption = o.source == CatalogSource::hip_main
                     ? std::string("hip_main.dat positions at J1991.25 (I/239 definition)")
                     : fmt::format("CSV positions at the per-row 'epoch' column, else J{:g}",
                                   o.csv_epoch_jyear);
  } else {
    throw Error("catalog: unknown source");
  }

  sum.below_mag_limit = static_cast<std::size_t>(std::count_if(
      all.begin(), all.end(), [&](const CatalogStar& s) { return s.vmag < o.max_vmag; }));
  // Filter first, then merge among the kept records: stars + merged + spurious ==
  // below_mag_limit, and a merged star (flux sum) stays below the limit.
  all.erase(std::remove_if(all.begin(), all.end(),
                           [&](const CatalogStar& s) { return !(s.vmag < o.max_vmag); }),
            all.end());
  MergeResult mr = merge_duplicates(all, o.merge_radius_arcsec, o.epoch_jyear);
  StarCatalog c = from_stars(std::move(all), o.epoch_jyear);
  sum.duplicates_merged = mr.merged;
  sum.spurious_dropped = mr.spurious;
  sum.stars = c.summary_.stars;
  sum.at_j1991 = c.summary_.at_j1991;
  sum.at_j2000 = c.summary_.at_j2000;
  sum.min_vmag = c.summary_.min_vmag;
  sum.max_vmag = c.summary_.max_vmag;
  sum.epoch_jyear = o.epoch_jyear;
  sum.epoch_assumption = assumption;
  c.summary_ = sum;
  return c;
}

StarCatalog StarCatalog::filtered(double max_vmag) const {
  StarCatalog c;
  c.epoch_ = epoch_;
  c.summary_ = summary_;
  for (const auto& s : stars_)
    if (s.vmag < max_vmag) c.stars_.push_back(s);
  c.summary_.stars = c.stars_.size();
  c.summary_.at_j1991 = c.summary_.at_j2000 = 0;
  for (const auto& s : c.stars_) {
    if (s.epoch_jyear == 1991.25) ++c.summary_.at_j1991;
    if (s.epoch_jyear == 2000.0) ++c.summary_.at_j2000;
  }
  if (!c.stars_.empty()) {
    c.summary_.min_vmag = c.stars_.front().vmag;
    c.summary_.max_vmag = c.stars_.back().vmag;
  }
  c.build_index();
  return c;
}

StarCatalog StarCatalog::propagated_to(double julian_epoch) const {
  StarCatalog c = *this;
  c.epoch_ = julian_epoch;
  c.summary_.epoch_jyear = julian_epoch;
  for (auto& s : c.stars_) s.unit = propagate_unit(s, julian_epoch);
  c.build_index();
  return c;
}

void StarCatalog::build_index() {
  bands_.assign(kBands, Band{});
  band_height_rad_ = kPi / kBands;
  std::vector<std::vector<std::pair<double, std::size_t>>> tmp(kBands);
  for (std::size_t i = 0; i < stars_.size(); ++i) {
    const Eigen::Vector3d& u = stars_[i].unit;
    double ra = std::atan2(u.y(), u.x());
    if (ra < 0) ra += 2 * kPi;
    double dec = std::atan2(u.z(), std::hypot(u.x(), u.y()));
    int b = static_cast<int>(std::floor((dec + kPi / 2) / band_height_rad_));
    b = std::clamp(b, 0, kBands - 1);
    tmp[static_cast<std::size_t>(b)].emplace_back(ra, i);
  }
  for (std::size_t b = 0; b < tmp.size(); ++b) {
    auto& t = tmp[b];
    std::sort(t.begin(), t.end());
    Band& band = bands_[b];
    band.ra.reserve(t.size());
    band.index.reserve(t.size());
    band.vmag.reserve(t.size());
    band.unit.reserve(t.size());
    for (const auto& [ra, i] : t) {
      band.ra.push_back(ra);
      band.index.push_back(i);
      band.vmag.push_back(stars_[i].vmag);
      band.unit.push_back(stars_[i].unit);
    }
  }
}

std::vector<std::size_t> StarCatalog::cone_search(const Eigen::Vector3d& direction,
                                                  double radius_rad, double max_vmag) const {
  std::vector<std::size_t> out;
  cone_search(direction, radius_rad, max_vmag, out);
  return out;
}

void StarCatalog::cone_search(const Eigen::Vector3d& direction, double radius_rad, double max_vmag,
                              std::vector<std::size_t>& out) const {
  out.clear();
  const double n = direction.norm();
  if (!(n > 0) || !std::isfinite(n))
    throw Error("cone_search: direction must be a non-zero vector");
  if (std::isnan(radius_rad) || radius_rad < 0) return;
  const Eigen::Vector3d d = direction / n;
  if (radius_rad >= kPi) {
    for (std::size_t i = 0; i < stars_.size(); ++i)
      if (stars_[i].vmag < max_vmag) out.push_back(i);
    return;
  }
  const double cos_r = std::cos(radius_rad);
  constexpr double kPad = 1e-9;  // radians; keeps the candidate window a superset
  const double dec0 = std::atan2(d.z(), std::hypot(d.x(), d.y()));
  double ra0 = std::atan2(d.y(), d.x());
  if (ra0 < 0) ra0 += 2 * kPi;
  const double dec_lo = dec0 - radius_rad - kPad, dec_hi = dec0 + radius_rad + kPad;
  // Half-width in RA of the cap, valid when it does not contain a pole.
  bool full = dec_hi >= kPi / 2 || dec_lo <= -kPi / 2;
  double half = 0;
  if (!full) {
    const double s = std::sin(radius_rad) / std::cos(dec0);
    if (s >= 1) {
      full = true;
    } else {
      half = std::asin(s) + kPad;
      if (half >= kPi) full = true;
    }
  }
  const int b_lo = std::clamp(static_cast<int>(std::floor((dec_lo + kPi / 2) / band_height_rad_)),
                              0, kBands - 1);
  const int b_hi = std::clamp(static_cast<int>(std::floor((dec_hi + kPi / 2) / band_height_rad_)),
                              0, kBands - 1);
  auto scan = [&](const Band& band, std::size_t from, std::size_t to) {
    for (std::size_t k = from; k < to; ++k) {
      if (band.vmag[k] < max_vmag && band.unit[k].dot(d) >= cos_r) out.push_back(band.index[k]);
    }
  };
  for (int b = b_lo; b <= b_hi; ++b) {
    const Band& band = bands_[static_cast<std::size_t>(b)];
    if (band.ra.empty()) continue;
    if (full) {
      scan(band, 0, band.ra.size());
      continue;
    }
    auto range = [&](double lo, double hi) {
      auto first = std::lower_bound(band.ra.begin(), band.ra.end(), lo);
      auto last = std::upper_bound(first, band.ra.end(), hi);
      scan(band, static_cast<std::size_t>(first - band.ra.begin()),
           static_cast<std::size_t>(last - band.ra.begin()));
    };
    double lo = ra0 - half, hi = ra0 + half;
    if (lo < 0) {
      range(lo + 2 * kPi, 2 * kPi);
      range(0, hi);
    } else if (hi >= 2 * kPi) {
      range(lo, 2 * kPi);
      range(0, hi - 2 * kPi);
    } else {
      range(lo, hi);
    }
  }
  std::sort(out.begin(), out.end());
}

}  // namespace startrail
