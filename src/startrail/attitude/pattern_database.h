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
// File (binary, little-endian, versioned): "STRTLDB\0", uint32 version (1), uint32 length
// of a JSON header (format "startrail.pattern_database", parameters, counts), the header,
// then stars (ra_deg, dec_deg at their catalog epoch, pmra·cosδ and pmdec in mas/yr, that
// epoch, vmag: double; hip: int64) and patterns (4 × uint32
// star indices, uint32 key, uint32 level), sorted by key. The key table is rebuilt on
// loading.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/catalog/star_catalog.h"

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
  const std::vector<Pattern>& patterns() const { return patterns_; }
  // Catalog stars V < max_vmag, brightest first (as a StarCatalog, for cone searches).
  const StarCatalog& catalog() const { return catalog_; }
  const Eigen::Vector3d& unit(std::uint32_t star) const { return catalog_[star].unit; }
  double ratio_bin() const { return 2 * options_.ratio_tolerance; }
  // Level whose field is nearest (in log scale) to a horizontal field of view.
  std::size_t nearest_level(double fov_deg) const;

  // Packs quantised ratio bins into a key (6 bits each).
  static std::uint32_t pack_key(const int bins[5]);
  // Calls f(pattern_index) for every pattern stored under `key`.
  // Patterns are kept sorted by key, so one table probe gives a contiguous range.
  template <class F>
  void for_each_with_key(std::uint32_t key, F&& f) const {
    if (table_.empty()) return;
    std::size_t slot = slot_of(key);
    while (true) {
      const Slot& s = table_[slot];
      if (s.count == 0) return;
      if (s.key == key) {
        for (std::uint32_t p = s.start; p < s.start + s.count; ++p) f(p);
        return;
      }
      slot = (slot + 1) & (table_.size() - 1);
    }
  }
  std::string summary() const;

 private:
  struct Slot {
    std::uint32_t key = 0, start = 0, count = 0;  // count 0 = empty slot
  };
  std::size_t slot_of(std::uint32_t key) const;
  void build_table();

  PatternDatabaseOptions options_;
  double epoch_ = 2000.0;
  std::vector<PatternLevel> levels_;
  std::vector<Pattern> patterns_;
  StarCatalog catalog_;
  std::vector<Slot> table_;  // unique keys; open addressing, linear probing, 2^k slots
};

// Sorted edge ratios of four unit vectors: edges (angles) sorted ascending, ratios
// edge[k]/edge[5] for k = 0..4; returns the largest edge (radians).
double pattern_ratios(const Eigen::Vector3d* v, double ratios[5]);

}  // namespace startrail
