#pragma once
// Star catalogs: Stellarium's binary catalog (Debian package stellarium-data), Hipparcos
// hip_main.dat (CDS I/239) and a plain CSV, loaded into one type with proper-motion
// propagation and an exact cone search.
//
// Quick use (the simulator's entry point):
//   StarCatalog cat = StarCatalog::load_default(6.5);          // V < 6.5, positions J2000
//   StarCatalog now = cat.propagated_to(2026.9);               // or load with epoch option
//   for (std::size_t i : now.cone_search(boresight, 10 * kDegToRad, 6.0)) now.stars()[i]...
//
// Stars are kept sorted by V magnitude, brightest first, so index order == magnitude order
// and cone_search results (ascending indices) come brightest first.
#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace startrail {

struct CatalogStar {
  long long hip = 0;          // Hipparcos number; 0 = none (Tycho-only or CSV without id)
  double ra_deg = 0;          // ICRS right ascension at epoch_jyear, degrees [0, 360)
  double dec_deg = 0;         // ICRS declination at epoch_jyear, degrees
  double pmra_masyr = 0;      // proper motion in RA, μα·cosδ, mas/yr
  double pmdec_masyr = 0;     // proper motion in Dec, mas/yr
  double parallax_mas = 0;    // parallax, mas (0 = unknown)
  double epoch_jyear = 2000;  // Julian epoch of ra_deg/dec_deg (e.g. 1991.25 or 2000.0)
  double vmag = 0;            // V magnitude (Stellarium: decoded value + 0.025 midpoint)
  double bv = std::numeric_limits<double>::quiet_NaN();  // B−V colour; NaN if unknown
  // Unit vector (ICRS) of the position propagated to the catalog's epoch()
  // (StarCatalog::epoch()), linear space motion from ra/dec/pm (parallax, radial velocity
  // ignored).
  Eigen::Vector3d unit = Eigen::Vector3d::UnitX();
};

enum class CatalogSource {
  stellarium,  // binary stars_0_0v0_8.cat (+ stars_1_0v0_8.cat when max_vmag > 6) in dir
  hip_main,    // Hipparcos hip_main.dat (CDS I/239, '|'-separated), path in `file`
  csv,         // CSV with columns hip|id, ra_deg, dec_deg, vmag [, pmra_mas_yr,
               // pmdec_mas_yr, bv, epoch]; path in `file`
};

// How the epoch of a Stellarium position is decided. Measured (evidence in
// src/startrail/catalog/README.md): positions that lie on a 1e-6° grid in both RA and Dec
// were copied from a J2000 source; all others are the Hipparcos J1991.25 values.
enum class StellariumEpochRule {
  microdegree_grid,  // default: on the 1e-6° grid (within decoding resolution) → J2000
  magnitude,         // V < stellarium_j2000_below_vmag → J2000 (the naive rule; see notes)
  all_j1991,         // every position at J1991.25
  all_j2000,         // every position at J2000.0
};

// Default folder of the Debian package stellarium-data.
inline constexpr const char* kDefaultStellariumDir = "/usr/share/stellarium/stars/default";
// Environment variable overriding the Stellarium folder (when CatalogOptions::dir is empty).
inline constexpr const char* kCatalogDirEnv = "STARTRAIL_CATALOG_DIR";

struct CatalogOptions {
  CatalogSource source = CatalogSource::stellarium;
  // Stellarium folder. Empty: $STARTRAIL_CATALOG_DIR if set, else kDefaultStellariumDir.
  std::filesystem::path dir;
  // Input file for hip_main / csv.
  std::filesystem::path file;
  // Keep stars with V < max_vmag (strictly below). Default 6.5.
  double max_vmag = 6.5;
  // Julian epoch the unit vectors are propagated to. Default J2000.0.
  double epoch_jyear = 2000.0;
  // Entries (V < max_vmag) with the same HIP number closer than this at epoch_jyear are
  // merged into the brightest one, with the flux-sum magnitude. Default 5 arcsec; 0 = off.
  double merge_radius_arcsec = 5.0;
  // Stellarium only: how each star's catalog epoch is decided (the file does not say).
  StellariumEpochRule stellarium_epoch_rule = StellariumEpochRule::microdegree_grid;
  // For StellariumEpochRule::magnitude: stars with V below this are taken at J2000.
  double stellarium_j2000_below_vmag = 2.0;
  // Epoch assumed for hip_main (J1991.25 by definition of I/239) is fixed; for CSV rows
  // without an 'epoch' column this is used. Default J2000.0.
  double csv_epoch_jyear = 2000.0;
};

// What a load did, for summaries and diagnostics.
struct CatalogSummary {
  std::vector<std::string> files_read;  // paths actually read
  std::size_t records_read = 0;         // records decoded (all magnitudes)
  std::size_t below_mag_limit = 0;      // records with V < max_vmag before merging
  std::size_t duplicates_merged = 0;    // entries removed by merging same-HIP neighbours
  std::size_t spurious_dropped = 0;     // e.g. the spurious second Arcturus (V 3.45)
  std::size_t stars = 0;                // stars kept
  std::size_t at_j1991 = 0;             // stars kept whose catalog epoch is J1991.25
  std::size_t at_j2000 = 0;             // stars kept whose catalog epoch is J2000.0
  double min_vmag = 0, max_vmag = 0;    // magnitude range of the kept stars
  double epoch_jyear = 2000.0;          // epoch of the unit vectors
  std::string epoch_assumption;         // human-readable statement of the epoch rule
};

class StarCatalog {
 public:
  StarCatalog() = default;

  // Loads according to the options. Throws Error naming the path (and, for a missing
  // Stellarium folder, the apt-get command) or file:line for malformed input.
  static StarCatalog load(const CatalogOptions& options);
  // Stellarium catalog from the default folder (or $STARTRAIL_CATALOG_DIR), V < max_vmag,
  // unit vectors at epoch_jyear.
  static StarCatalog load_default(double max_vmag, double epoch_jyear = 2000.0);
  // Builds a catalog from given stars (their `unit` is recomputed at epoch_jyear).
  static StarCatalog from_stars(std::vector<CatalogStar> stars, double epoch_jyear = 2000.0);

  // A copy with only the stars with V < max_vmag.
  StarCatalog filtered(double max_vmag) const;
  // A copy with unit vectors propagated to another Julian epoch (ra/dec stay at each
  // star's catalog epoch).
  StarCatalog propagated_to(double julian_epoch) const;

  double epoch() const { return epoch_; }
  std::size_t size() const { return stars_.size(); }
  bool empty() const { return stars_.empty(); }
  const std::vector<CatalogStar>& stars() const { return stars_; }
  const CatalogStar& operator[](std::size_t i) const { return stars_[i]; }
  const CatalogSummary& summary() const { return summary_; }

  // Indices (ascending, i.e. brightest first) of all stars whose unit vector is within
  // radius_rad (inclusive) of `direction` (need not be normalised) and with V < max_vmag.
  // Exact. Radius ≥ π returns every star.
  std::vector<std::size_t> cone_search(
      const Eigen::Vector3d& direction, double radius_rad,
      double max_vmag = std::numeric_limits<double>::infinity()) const;
  // Same, appending into `out` (cleared first) to avoid allocations in loops.
  void cone_search(const Eigen::Vector3d& direction, double radius_rad, double max_vmag,
                   std::vector<std::size_t>& out) const;

 private:
  void build_index();

  std::vector<CatalogStar> stars_;
  double epoch_ = 2000.0;
  CatalogSummary summary_;
  // Spatial index: declination bands, each holding star indices sorted by RA.
  struct Band {
    std::vector<double> ra;             // RA of the unit vectors, radians, sorted
    std::vector<std::size_t> index;     // star index per entry
    std::vector<double> vmag;           // magnitude per entry
    std::vector<Eigen::Vector3d> unit;  // unit vector per entry
  };
  std::vector<Band> bands_;
  double band_height_rad_ = 0;
};

// Direction of a star at another Julian epoch: straight-line space motion across the line of
// sight at the catalogued proper motion (radial velocity and parallax ignored; the error of
// that is far below 1 mas over decades for all but a handful of the nearest stars).
Eigen::Vector3d propagate_unit(const CatalogStar& star, double julian_epoch);

}  // namespace startrail
