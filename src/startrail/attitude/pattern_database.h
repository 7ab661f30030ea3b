#pragma once
// The lost-in-space identification database: catalog star directions at one epoch and a hash
// table of 4-star patterns (tetra-style, after Brown & Stubis's tetra and ESA's tetra3),
// keyed by the five sorted edge ratios of each pattern, which do not depend on the focal
// length, so a field of view known only roughly still finds its pattern.
//
// Building (per scale level, for cameras whose horizontal field lies in the level's range):
//  1. pattern stars: the catalog, brightest first, thinned so that no two kept stars are
//     closer than separation = level_fov · 0.6 / √pattern_stars_per_fov (bright stars
//     evenly spread; a dense cluster does not use up all patterns);
//  2. every 4-subset of pattern stars whose six pairwise angles are all ≤ level_fov;
//  3. key = the five ratios edge_k / edge_max (edges sorted), each quantised to
//     floor(ratio / bin), bin = 2 · ratio_tolerance, so a query within ±tolerance of a
//     ratio touches at most two bins per ratio (≤ 32 probes per image pattern).
// Levels: fov_max, fov_max/1.35, … down to fov_min (one level when they are equal).
//
// File (binary, little-endian, versioned; version 2): "STRTLDB\0", uint32 version, uint32
// length of a JSON header (format "startrail.pattern_database", parameters, counts, section
// offsets), uint64 FNV-1a checksum of the header and the star section, the header, zero
// padding to a multiple of 8, then the sections at the offsets the header states:
//  - stars (ra_deg, dec_deg at their catalog epoch, pmra·cosδ and pmdec in mas/yr, that
//    epoch, vmag: double; hip: int64), brightest first;
//  - patterns (4 × uint32 star indices, uint32 key, uint32 level), sorted by key;
//  - the key table itself (Slot: key, start, count; 2^k slots, linear probing).
// Loading memory-maps the file read-only and uses patterns and table in place: nothing is
// rebuilt, and only the pages a query touches are read (`startrail solve` with the 56 MB
// 20° database has a 20 MB resident size, image included). The header and stars are checksummed and
// all sizes and offsets checked against the file size; the patterns and the table are too big to
// scan at load, so every probe checks its slot range and every pattern's star indices and level
// before use (a corrupt entry is skipped, never dereferenced). Version 1 files (table rebuilt at
// load) are refused with a message to rebuild them.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "startrail/catalog/star_catalog.h"
#include "startrail/geometry/camera.h"

namespace startrail {

struct PatternDatabaseOptions {
  double fov_min_deg = 20.0;  // smallest horizontal field served, degrees
  double fov_max_deg = 20.0;  // largest horizontal field served, degrees
  double max_vmag = 6.5;      // stars kept (patterns and verification): V < max_vmag
  // Pattern stars per field (before the edge effect); more: more patterns, more robust
  // to missing stars, bigger file. tetra3 uses 10 by default.
  int pattern_stars_per_fov = 12;
  // Largest error of an edge ratio tolerated when matching (sets the key bin width).
  double ratio_tolerance = 0.01;
  // Magnitude limit of pattern stars (≤ max_vmag). Default: max_vmag.
  double pattern_max_vmag = 99;
};

struct PatternLevel {
  double fov_deg = 0;         // largest pattern edge at this level, degrees
  double separation_deg = 0;  // thinning separation of its pattern stars
  std::uint32_t pattern_stars = 0;
  std::uint32_t patterns = 0;
};

struct Pattern {
  std::uint32_t star[4] = {0, 0, 0, 0};  // indices into stars()
  std::uint32_t key = 0;                 // packed quantised ratios
  std::uint32_t level = 0;
};

class PatternDatabase {
 public:
  PatternDatabase() = default;
  // Builds from a catalog (its unit vectors, i.e. its epoch, are used as they are).
  static PatternDatabase build(const StarCatalog& catalog, const PatternDatabaseOptions& options);
  // Throws Error naming the file for a missing, truncated or foreign file.
  static PatternDatabase load(const std::filesystem::path& path);
  void save(const std::filesystem::path& path) const;  // atomic

  // Re-propagates the star directions (proper motion) to another Julian epoch, e.g. the
  // observation's: over 16 years proper motion alone biases a 20° field's attitude by ≈ 2″.
  // The patterns stay (stars move far less than the ratio tolerance).
  void set_epoch(double julian_epoch);

  const PatternDatabaseOptions& options() const { return options_; }
  double epoch_jyear() const { return epoch_; }
  const std::vector<PatternLevel>& levels() const { return levels_; }
  // The patterns, sorted by key (in the memory-mapped file when loaded).
  std::span<const Pattern> patterns() const { return {patterns_, npatterns_}; }
  // Catalog stars V < max_vmag, brightest first (as a StarCatalog, for cone searches).
  const StarCatalog& catalog() const { return catalog_; }
  const Eigen::Vector3d& unit(std::uint32_t star) const { return catalog_[star].unit; }
  double ratio_bin() const { return 2 * options_.ratio_tolerance; }
  // Level whose field is nearest (in log scale) to a horizontal field of view.
  std::size_t nearest_level(double fov_deg) const;

  // Packs quantised ratio bins into a key (6 bits each).
  static std::uint32_t pack_key(const int bins[5]);
  // Calls f(pattern_index) for every pattern stored under `key`.
  // Patterns are kept sorted by key, so one table probe gives a contiguous range. Entries
  // of a corrupt file (range past the end, star index or level out of range, no empty
  // slot) are skipped, so a damaged file can give no match but never a crash.
  template <class F>
  void for_each_with_key(std::uint32_t key, F&& f) const {
    if (table_size_ == 0) return;
    std::size_t slot = slot_of(key);
    for (std::size_t probes = 0; probes < table_size_; ++probes) {
      const Slot& s = table_[slot];
      if (s.count == 0) return;
      if (s.key == key) {
        if (s.start > npatterns_ || s.count > npatterns_ - s.start) return;
        for (std::uint32_t p = s.start; p < s.start + s.count; ++p)
          if (valid(patterns_[p])) f(p);
        return;
      }
      slot = (slot + 1) & (table_size_ - 1);
    }
  }
  std::string summary() const;

 private:
  struct Slot {
    std::uint32_t key = 0, start = 0, count = 0;  // count 0 = empty slot
  };
  std::size_t slot_of(std::uint32_t key) const;
  bool valid(const Pattern& p) const {
    return p.star[0] < nstars_ && p.star[1] < nstars_ && p.star[2] < nstars_ &&
           p.star[3] < nstars_ && p.level < levels_.size();
  }
  // Sorts the owned patterns and builds the owned table (after build()).
  void build_table(std::vector<Pattern> patterns);

  PatternDatabaseOptions options_;
  double epoch_ = 2000.0;
  std::vector<PatternLevel> levels_;
  StarCatalog catalog_;
  std::size_t nstars_ = 0;  // catalog_.size(), for the per-use index checks
  // Patterns and table: immutable, either owned (built) or in the mapped file (loaded);
  // `storage_` keeps whichever alive and is shared by copies.
  std::shared_ptr<const void> storage_;
  const Pattern* patterns_ = nullptr;
  std::size_t npatterns_ = 0;
  const Slot* table_ = nullptr;  // unique keys; open addressing, linear probing, 2^k slots
  std::size_t table_size_ = 0;
};

// The database for one camera when none was saved: a single level at the camera's horizontal
// field, stars V < max_vmag of the Stellarium catalog in `catalog_dir` (empty:
// $STARTRAIL_CATALOG_DIR or the default folder) at the Julian epoch `epoch_jyear`, the other
// options as `options` (their fields of view and max_vmag are replaced). What `startrail
// attitude` and `solve` build in memory, and what the experiments build once per camera.
// Throws Error for a missing catalog or an invalid camera.
PatternDatabase build_database_for_camera(const CameraModel& camera, double max_vmag,
                                          double epoch_jyear,
                                          const std::filesystem::path& catalog_dir = {},
                                          PatternDatabaseOptions options = {});

// Sorted edge ratios of four unit vectors: edges (angles) sorted ascending, ratios
// edge[k]/edge[5] for k = 0..4; returns the largest edge (radians).
double pattern_ratios(const Eigen::Vector3d* v, double ratios[5]);

}  // namespace startrail
