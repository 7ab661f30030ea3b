#include "startrail/attitude/pattern_database.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

constexpr char kMagic[8] = {'S', 'T', 'R', 'T', 'L', 'D', 'B', '\0'};
constexpr std::uint32_t kVersion = 1;
constexpr double kLevelStep = 1.35;  // ratio of consecutive level fields

double angle_of_dot(double d) { return std::acos(std::clamp(d, -1.0, 1.0)); }

void check_options(const PatternDatabaseOptions& o) {
  if (!(o.fov_min_deg > 0.1 && o.fov_min_deg <= 120))
    throw Error(fmt::format("database: field of view {} deg outside (0.1, 120]", o.fov_min_deg));
  if (!(o.fov_max_deg >= o.fov_min_deg && o.fov_max_deg <= 120))
    throw Error(fmt::format("database: largest field {} deg must be in [{}, 120]", o.fov_max_deg,
                            o.fov_min_deg));
  if (!std::isfinite(o.max_vmag)) throw Error("database: magnitude limit must be finite");
  if (o.pattern_stars_per_fov < 4 || o.pattern_stars_per_fov > 100)
    throw Error("database: pattern stars per field must be in [4, 100]");
  if (!(o.ratio_tolerance > 0 && o.ratio_tolerance <= 0.05))
    throw Error("database: ratio tolerance must be in (0, 0.05]");
}

}  // namespace

double pattern_ratios(const Eigen::Vector3d* v, double ratios[5]) {
  double e[6];
  int k = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) e[k++] = angle_of_dot(v[i].dot(v[j]));
  std::sort(e, e + 6);
  for (int i = 0; i < 5; ++i) ratios[i] = e[5] > 0 ? e[i] / e[5] : 0;
  return e[5];
}

std::uint32_t PatternDatabase::pack_key(const int bins[5]) {
  std::uint32_t key = 0;
  for (int i = 0; i < 5; ++i)
    key = (key << 6) | static_cast<std::uint32_t>(std::clamp(bins[i], 0, 63));
  return key;
}

std::size_t PatternDatabase::slot_of(std::uint32_t key) const {
  return static_cast<std::size_t>(mix64(key)) & (table_.size() - 1);
}

void PatternDatabase::build_table() {
  auto by_key = [](const Pattern& a, const Pattern& b) { return a.key < b.key; };
  if (!std::is_sorted(patterns_.begin(), patterns_.end(), by_key))  // saved files are sorted
    std::stable_sort(patterns_.begin(), patterns_.end(), by_key);
  std::size_t unique = 0;
  for (std::size_t i = 0; i < patterns_.size(); ++i)
    if (i == 0 || patterns_[i].key != patterns_[i - 1].key) ++unique;
  std::size_t size = 16;
  while (size < 2 * unique + 1) size *= 2;
  table_.assign(size, Slot{});
  for (std::size_t i = 0; i < patterns_.size();) {
    std::size_t j = i;
    while (j < patterns_.size() && patterns_[j].key == patterns_[i].key) ++j;
    std::size_t slot = slot_of(patterns_[i].key);
    while (table_[slot].count != 0) slot = (slot + 1) & (size - 1);
    table_[slot] =
        Slot{patterns_[i].key, static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j - i)};
    i = j;
  }
}

std::size_t PatternDatabase::nearest_level(double fov_deg) const {
  std::size_t best = 0;
  double best_d = 1e300;
  for (std::size_t i = 0; i < levels_.size(); ++i) {
    double d = std::abs(std::log(levels_[i].fov_deg / fov_deg));
    if (d < best_d) best_d = d, best = i;
  }
  return best;
}

PatternDatabase PatternDatabase::build(const StarCatalog& catalog,
                                       const PatternDatabaseOptions& options) {
  check_options(options);
  PatternDatabase db;
  db.options_ = options;
  db.epoch_ = catalog.epoch();
  // Keep V < max_vmag with their catalog positions and proper motions (set_epoch()
  // re-propagates them); directions at the catalog's epoch.
  std::vector<CatalogStar> stars;
  for (const auto& s : catalog.stars())
    if (s.vmag < options.max_vmag) stars.push_back(s);
  if (stars.size() < 4) throw Error("database: fewer than 4 catalog stars below the limit");
  db.catalog_ = StarCatalog::from_stars(std::move(stars), catalog.epoch());
  const StarCatalog& cat = db.catalog_;
  const double pattern_mag = std::min(options.pattern_max_vmag, options.max_vmag);

  std::vector<double> level_fovs;
  for (double f = options.fov_max_deg; f >= options.fov_min_deg / kLevelStep * 1.0001;
       f /= kLevelStep)
    level_fovs.push_back(f);
  if (level_fovs.empty()) level_fovs.push_back(options.fov_max_deg);

  std::vector<std::size_t> near;
  for (std::uint32_t lv = 0; lv < level_fovs.size(); ++lv) {
    PatternLevel level;
    level.fov_deg = level_fovs[lv];
    level.separation_deg = level.fov_deg * 0.6 / std::sqrt(options.pattern_stars_per_fov);
    const double sep = level.separation_deg * kDegToRad;
    // 1. brightest-first thinning.
    std::vector<char> kept(cat.size(), 0);
    std::vector<std::uint32_t> pattern_stars;
    for (std::size_t i = 0; i < cat.size(); ++i) {
      if (!(cat[i].vmag < pattern_mag)) break;
      cat.cone_search(cat[i].unit, sep, options.max_vmag, near);
      bool crowded = false;
      for (std::size_t j : near)
        if (j < i && kept[j]) crowded = true;
      if (crowded) continue;
      kept[i] = 1;
      pattern_stars.push_back(static_cast<std::uint32_t>(i));
    }
    level.pattern_stars = static_cast<std::uint32_t>(pattern_stars.size());
    // 2. all 4-subsets within the level's field.
    const double fov = level.fov_deg * kDegToRad, cos_fov = std::cos(fov);
    std::vector<std::uint32_t> neigh;
    const double bin = db.ratio_bin();
    std::size_t before = db.patterns_.size();
    for (std::uint32_t a : pattern_stars) {
      cat.cone_search(cat[a].unit, fov, options.max_vmag, near);
      neigh.clear();
      for (std::size_t j : near)
        if (j > a && kept[j]) neigh.push_back(static_cast<std::uint32_t>(j));
      const std::size_t m = neigh.size();
      for (std::size_t ib = 0; ib < m; ++ib) {
        const Eigen::Vector3d& vb = cat[neigh[ib]].unit;
        for (std::size_t ic = ib + 1; ic < m; ++ic) {
          const Eigen::Vector3d& vc = cat[neigh[ic]].unit;
          if (vb.dot(vc) < cos_fov) continue;
          for (std::size_t id = ic + 1; id < m; ++id) {
            const Eigen::Vector3d& vd = cat[neigh[id]].unit;
            if (vb.dot(vd) < cos_fov || vc.dot(vd) < cos_fov) continue;
            Eigen::Vector3d v[4] = {cat[a].unit, vb, vc, vd};
            double r[5];
            pattern_ratios(v, r);
            int bins[5];
            for (int k = 0; k < 5; ++k) bins[k] = static_cast<int>(std::floor(r[k] / bin));
            Pattern p;
            p.star[0] = a;
            p.star[1] = neigh[ib];
            p.star[2] = neigh[ic];
            p.star[3] = neigh[id];
            p.key = pack_key(bins);
            p.level = lv;
            db.patterns_.push_back(p);
          }
        }
      }
    }
    level.patterns = static_cast<std::uint32_t>(db.patterns_.size() - before);
    db.levels_.push_back(level);
  }
  if (db.patterns_.size() >= 0xFFFFFFF0u) throw Error("database: too many patterns");
  db.build_table();
  return db;
}

void PatternDatabase::set_epoch(double julian_epoch) {
  if (!std::isfinite(julian_epoch) || julian_epoch < 1000 || julian_epoch > 3000)
    throw Error(fmt::format("database: epoch {} is not a plausible Julian year", julian_epoch));
  if (julian_epoch == epoch_) return;
  catalog_ = catalog_.propagated_to(julian_epoch);
  epoch_ = julian_epoch;
}

std::string PatternDatabase::summary() const {
  std::string s = fmt::format(
      "pattern database: {} stars V < {:g} at epoch J{:.3f}, {} patterns, ratio tolerance "
      "{:g}\n",
      catalog_.size(), options_.max_vmag, epoch_, patterns_.size(), options_.ratio_tolerance);
  for (const auto& l : levels_)
    s += fmt::format(
        "  level field {:.3f} deg: {} pattern stars (separation {:.3f} deg), {} "
        "patterns\n",
        l.fov_deg, l.pattern_stars, l.separation_deg, l.patterns);
  return s;
}

void PatternDatabase::save(const std::filesystem::path& path) const {
  nlohmann::json h;
  h["format"] = "startrail.pattern_database";
  h["version"] = kVersion;
  h["fov_min_deg"] = options_.fov_min_deg;
  h["fov_max_deg"] = options_.fov_max_deg;
  h["max_vmag"] = options_.max_vmag;
  h["pattern_stars_per_fov"] = options_.pattern_stars_per_fov;
  h["ratio_tolerance"] = options_.ratio_tolerance;
  h["pattern_max_vmag"] = options_.pattern_max_vmag;
  h["epoch_jyear"] = epoch_;
  h["stars"] = catalog_.size();
  h["patterns"] = patterns_.size();
  nlohmann::json lv = nlohmann::json::array();
  for (const auto& l : levels_)
    lv.push_back({{"fov_deg", l.fov_deg},
                  {"separation_deg", l.separation_deg},
                  {"pattern_stars", l.pattern_stars},
                  {"patterns", l.patterns}});
  h["levels"] = lv;
  const std::string header = h.dump();
  AtomicFile out(path);
  auto& os = out.stream();
  os.write(kMagic, 8);
  const std::uint32_t version = kVersion, len = static_cast<std::uint32_t>(header.size());
  os.write(reinterpret_cast<const char*>(&version), 4);
  os.write(reinterpret_cast<const char*>(&len), 4);
  os.write(header.data(), static_cast<std::streamsize>(header.size()));
  for (const auto& s : catalog_.stars()) {
    double d[6] = {s.ra_deg, s.dec_deg, s.pmra_masyr, s.pmdec_masyr, s.epoch_jyear, s.vmag};
    std::int64_t hip = s.hip;
    os.write(reinterpret_cast<const char*>(d), sizeof d);
    os.write(reinterpret_cast<const char*>(&hip), sizeof hip);
  }
  static_assert(sizeof(Pattern) == 24);
  os.write(reinterpret_cast<const char*>(patterns_.data()),
           static_cast<std::streamsize>(patterns_.size() * sizeof(Pattern)));
  out.commit();
}

PatternDatabase PatternDatabase::load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("cannot open database '{}'", path.string()));
  char magic[8];
  std::uint32_t version = 0, len = 0;
  in.read(magic, 8);
  if (!in || std::memcmp(magic, kMagic, 8) != 0)
    throw Error(
        fmt::format("'{}' is not a startrail pattern database (made by `startrail "
                    "database`)",
                    path.string()));
  in.read(reinterpret_cast<char*>(&version), 4);
  in.read(reinterpret_cast<char*>(&len), 4);
  if (!in || version != kVersion)
    throw Error(
        fmt::format("database '{}': version {} not supported (this build reads {}); "
                    "rebuild it with `startrail database`",
                    path.string(), version, kVersion));
  if (len > (1u << 24)) throw Error(fmt::format("database '{}': corrupt header", path.string()));
  std::string header(len, '\0');
  in.read(header.data(), len);
  nlohmann::json h;
  PatternDatabase db;
  std::size_t nstars = 0, npatterns = 0;
  try {
    h = nlohmann::json::parse(header);
    if (h.at("format") != "startrail.pattern_database") throw Error("wrong format name");
    auto& o = db.options_;
    o.fov_min_deg = h.at("fov_min_deg");
    o.fov_max_deg = h.at("fov_max_deg");
    o.max_vmag = h.at("max_vmag");
    o.pattern_stars_per_fov = h.at("pattern_stars_per_fov");
    o.ratio_tolerance = h.at("ratio_tolerance");
    o.pattern_max_vmag = h.at("pattern_max_vmag");
    db.epoch_ = h.at("epoch_jyear");
    nstars = h.at("stars");
    npatterns = h.at("patterns");
    for (const auto& l : h.at("levels")) {
      PatternLevel pl;
      pl.fov_deg = l.at("fov_deg");
      pl.separation_deg = l.at("separation_deg");
      pl.pattern_stars = l.at("pattern_stars");
      pl.patterns = l.at("patterns");
      db.levels_.push_back(pl);
    }
  } catch (const std::exception& e) {
    throw Error(fmt::format("database '{}': bad header: {}", path.string(), e.what()));
  }
  std::vector<CatalogStar> stars(nstars);
  for (auto& s : stars) {
    double d[6];
    std::int64_t hip = 0;
    in.read(reinterpret_cast<char*>(d), sizeof d);
    in.read(reinterpret_cast<char*>(&hip), sizeof hip);
    if (!in) throw Error(fmt::format("database '{}': truncated (stars)", path.string()));
    for (double x : d)
      if (!std::isfinite(x)) throw Error(fmt::format("database '{}': corrupt star", path.string()));
    s.ra_deg = d[0];
    s.dec_deg = d[1];
    s.pmra_masyr = d[2];
    s.pmdec_masyr = d[3];
    s.epoch_jyear = d[4];
    s.vmag = d[5];
    s.hip = hip;
  }
  db.catalog_ = StarCatalog::from_stars(std::move(stars), db.epoch_);
  db.patterns_.resize(npatterns);
  in.read(reinterpret_cast<char*>(db.patterns_.data()),
          static_cast<std::streamsize>(npatterns * sizeof(Pattern)));
  if (!in) throw Error(fmt::format("database '{}': truncated (patterns)", path.string()));
  for (const auto& p : db.patterns_)
    for (auto s : p.star)
      if (s >= nstars || p.level >= db.levels_.size())
        throw Error(fmt::format("database '{}': corrupt pattern", path.string()));
  db.build_table();
  return db;
}

}  // namespace startrail
