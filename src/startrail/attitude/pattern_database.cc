#include "startrail/attitude/pattern_database.h"

#include <fmt/format.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

constexpr char kMagic[8] = {'S', 'T', 'R', 'T', 'L', 'D', 'B', '\0'};
constexpr std::uint32_t kVersion = 2;
constexpr std::size_t kPrefixBytes = 8 + 4 + 4 + 8;  // magic, version, header length, checksum
constexpr std::size_t kStarBytes = 7 * 8;            // 6 doubles + int64 hip

std::size_t round_up8(std::size_t n) { return (n + 7) & ~std::size_t{7}; }

// FNV-1a, 64-bit: detects flipped bytes in the header and stars (not an authenticity check).
std::uint64_t fnv1a(const unsigned char* p, std::size_t n,
                    std::uint64_t h = 0xcbf29ce484222325ull) {
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

// A read-only memory mapping of a whole file (POSIX).
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw Error(fmt::format("cannot open database '{}'", path.string()));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw Error(fmt::format("database '{}' is not a regular file", path.string()));
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_ > 0) {
      void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      if (m == MAP_FAILED) {
        ::close(fd);
        throw Error(fmt::format("cannot map database '{}'", path.string()));
      }
      data_ = static_cast<const unsigned char*>(m);
    }
    ::close(fd);
  }
  ~MappedFile() {
    if (data_) ::munmap(const_cast<unsigned char*>(data_), size_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const unsigned char* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const unsigned char* data_ = nullptr;
  std::size_t size_ = 0;
};

template <class T>
T read_le(const unsigned char* p) {  // the formats are little-endian, as is every target
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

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
  return static_cast<std::size_t>(mix64(key)) & (table_size_ - 1);
}

void PatternDatabase::build_table(std::vector<Pattern> patterns) {
  struct Owned {
    std::vector<Pattern> patterns;
    std::vector<Slot> table;
  };
  auto owned = std::make_shared<Owned>();
  owned->patterns = std::move(patterns);
  auto& pats = owned->patterns;
  std::stable_sort(pats.begin(), pats.end(),
                   [](const Pattern& a, const Pattern& b) { return a.key < b.key; });
  std::size_t unique = 0;
  for (std::size_t i = 0; i < pats.size(); ++i)
    if (i == 0 || pats[i].key != pats[i - 1].key) ++unique;
  std::size_t size = 16;
  while (size < 2 * unique + 1) size *= 2;
  owned->table.assign(size, Slot{});
  patterns_ = pats.data();
  npatterns_ = pats.size();
  table_ = owned->table.data();
  table_size_ = size;
  for (std::size_t i = 0; i < pats.size();) {
    std::size_t j = i;
    while (j < pats.size() && pats[j].key == pats[i].key) ++j;
    std::size_t slot = slot_of(pats[i].key);
    while (owned->table[slot].count != 0) slot = (slot + 1) & (size - 1);
    owned->table[slot] =
        Slot{pats[i].key, static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j - i)};
    i = j;
  }
  storage_ = std::move(owned);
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

PatternDatabase build_database_for_camera(const CameraModel& camera, double max_vmag,
                                          double epoch_jyear,
                                          const std::filesystem::path& catalog_dir,
                                          PatternDatabaseOptions options) {
  camera.validate();
  CatalogOptions c;
  c.dir = catalog_dir;
  c.max_vmag = max_vmag;
  c.epoch_jyear = epoch_jyear;
  options.fov_min_deg = options.fov_max_deg = camera.fov_x_deg();
  options.max_vmag = max_vmag;
  return PatternDatabase::build(StarCatalog::load(c), options);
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
  db.nstars_ = cat.size();
  std::vector<Pattern> patterns;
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
    std::size_t before = patterns.size();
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
            patterns.push_back(p);
          }
        }
      }
    }
    level.patterns = static_cast<std::uint32_t>(patterns.size() - before);
    db.levels_.push_back(level);
  }
  if (patterns.size() >= 0xFFFFFFF0u) throw Error("database: too many patterns");
  db.build_table(std::move(patterns));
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
      catalog_.size(), options_.max_vmag, epoch_, npatterns_, options_.ratio_tolerance);
  for (const auto& l : levels_)
    s += fmt::format(
        "  level field {:.3f} deg: {} pattern stars (separation {:.3f} deg), {} "
        "patterns\n",
        l.fov_deg, l.pattern_stars, l.separation_deg, l.patterns);
  return s;
}

void PatternDatabase::save(const std::filesystem::path& path) const {
  static_assert(sizeof(Pattern) == 24 && sizeof(Slot) == 12);
  // Star section first (its bytes enter the checksum), then the header that states where
  // each section lies.
  std::string stars;
  stars.reserve(catalog_.size() * kStarBytes);
  for (const auto& s : catalog_.stars()) {
    double d[6] = {s.ra_deg, s.dec_deg, s.pmra_masyr, s.pmdec_masyr, s.epoch_jyear, s.vmag};
    std::int64_t hip = s.hip;
    stars.append(reinterpret_cast<const char*>(d), sizeof d);
    stars.append(reinterpret_cast<const char*>(&hip), sizeof hip);
  }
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
  h["patterns"] = npatterns_;
  h["table_slots"] = table_size_;
  nlohmann::json lv = nlohmann::json::array();
  for (const auto& l : levels_)
    lv.push_back({{"fov_deg", l.fov_deg},
                  {"separation_deg", l.separation_deg},
                  {"pattern_stars", l.pattern_stars},
                  {"patterns", l.patterns}});
  h["levels"] = lv;
  // Offsets depend on the header length, which depends on the offsets' digits: iterate to
  // a fixed point (two or three rounds).
  std::string header;
  std::size_t stars_at = 0;
  for (std::size_t guess = 0;;) {
    h["stars_offset"] = guess;
    h["patterns_offset"] = guess + stars.size();
    h["table_offset"] = guess + stars.size() + npatterns_ * sizeof(Pattern);
    header = h.dump();
    stars_at = round_up8(kPrefixBytes + header.size());
    if (stars_at == guess) break;
    guess = stars_at;
  }
  const auto* hb = reinterpret_cast<const unsigned char*>(header.data());
  const std::uint64_t sum = fnv1a(reinterpret_cast<const unsigned char*>(stars.data()),
                                  stars.size(), fnv1a(hb, header.size()));
  AtomicFile out(path);
  auto& os = out.stream();
  os.write(kMagic, 8);
  const std::uint32_t version = kVersion, len = static_cast<std::uint32_t>(header.size());
  os.write(reinterpret_cast<const char*>(&version), 4);
  os.write(reinterpret_cast<const char*>(&len), 4);
  os.write(reinterpret_cast<const char*>(&sum), 8);
  os.write(header.data(), static_cast<std::streamsize>(header.size()));
  const char zeros[8] = {};
  os.write(zeros, static_cast<std::streamsize>(stars_at - kPrefixBytes - header.size()));
  os.write(stars.data(), static_cast<std::streamsize>(stars.size()));
  os.write(reinterpret_cast<const char*>(patterns_),
           static_cast<std::streamsize>(npatterns_ * sizeof(Pattern)));
  os.write(reinterpret_cast<const char*>(table_),
           static_cast<std::streamsize>(table_size_ * sizeof(Slot)));
  out.commit();
}

PatternDatabase PatternDatabase::load(const std::filesystem::path& path) {
  auto file = std::make_shared<const MappedFile>(path);
  const unsigned char* base = file->data();
  const std::size_t size = file->size();
  const std::string name = path.string();
  auto corrupt = [&](const std::string& what) {
    return Error(
        fmt::format("database '{}': {} (rebuild it with `startrail database`)", name, what));
  };
  if (size < 8 || std::memcmp(base, kMagic, 8) != 0)
    throw Error(fmt::format(
        "'{}' is not a startrail pattern database (made by `startrail database`)", name));
  if (size < 16) throw corrupt("truncated (prefix)");
  const auto version = read_le<std::uint32_t>(base + 8);
  if (version != kVersion)
    throw Error(fmt::format(
        "database '{}': version {} not supported (this build reads {}); rebuild it with "
        "`startrail database`",
        name, version, kVersion));
  if (size < kPrefixBytes) throw corrupt("truncated (prefix)");
  const auto len = read_le<std::uint32_t>(base + 12);
  const auto sum = read_le<std::uint64_t>(base + 16);
  if (len > (1u << 24) || kPrefixBytes + len > size) throw corrupt("corrupt or truncated header");
  const std::string header(reinterpret_cast<const char*>(base + kPrefixBytes), len);
  PatternDatabase db;
  std::size_t nstars = 0, npatterns = 0, nslots = 0, stars_at = 0, patterns_at = 0, table_at = 0;
  try {
    const nlohmann::json h = nlohmann::json::parse(header);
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
    nslots = h.at("table_slots");
    stars_at = h.at("stars_offset");
    patterns_at = h.at("patterns_offset");
    table_at = h.at("table_offset");
    for (const auto& l : h.at("levels")) {
      PatternLevel pl;
      pl.fov_deg = l.at("fov_deg");
      pl.separation_deg = l.at("separation_deg");
      pl.pattern_stars = l.at("pattern_stars");
      pl.patterns = l.at("patterns");
      db.levels_.push_back(pl);
    }
  } catch (const std::exception& e) {
    throw corrupt(fmt::format("bad header: {}", e.what()));
  }
  // Sizes and offsets: each section where the header says, in order, aligned, and the file
  // ending exactly after the table (a shorter file is truncated, a longer one foreign).
  constexpr std::size_t kMaxCount = std::size_t{1} << 32;
  if (nstars < 4 || nstars >= kMaxCount || npatterns >= kMaxCount || nslots >= kMaxCount ||
      nslots < 16 || (nslots & (nslots - 1)) != 0 || db.levels_.empty() || db.levels_.size() > 64)
    throw corrupt("implausible counts in the header");
  if (stars_at != round_up8(kPrefixBytes + len) || patterns_at != stars_at + nstars * kStarBytes ||
      table_at != patterns_at + npatterns * sizeof(Pattern))
    throw corrupt("section offsets disagree with the header's counts");
  const std::size_t end = table_at + nslots * sizeof(Slot);
  if (size < end) throw corrupt(fmt::format("truncated ({} of {} bytes)", size, end));
  if (size > end) throw corrupt(fmt::format("{} bytes after the end of the table", size - end));
  if (fnv1a(base + stars_at, nstars * kStarBytes, fnv1a(base + kPrefixBytes, len)) != sum)
    throw corrupt("checksum of header and stars does not match (damaged file)");

  std::vector<CatalogStar> stars(nstars);
  const unsigned char* p = base + stars_at;
  for (auto& s : stars) {
    double d[6];
    std::memcpy(d, p, sizeof d);
    const auto hip = read_le<std::int64_t>(p + sizeof d);
    p += kStarBytes;
    for (double x : d)
      if (!std::isfinite(x)) throw corrupt("non-finite star value");
    s.ra_deg = d[0];
    s.dec_deg = d[1];
    s.pmra_masyr = d[2];
    s.pmdec_masyr = d[3];
    s.epoch_jyear = d[4];
    s.vmag = d[5];
    s.hip = hip;
  }
  db.catalog_ = StarCatalog::from_stars(std::move(stars), db.epoch_);
  db.nstars_ = db.catalog_.size();
  // Patterns and table used in place (the mapping is page-aligned, the offsets 8-aligned).
  db.patterns_ = reinterpret_cast<const Pattern*>(base + patterns_at);
  db.npatterns_ = npatterns;
  db.table_ = reinterpret_cast<const Slot*>(base + table_at);
  db.table_size_ = nslots;
  db.storage_ = std::move(file);
  return db;
}

}  // namespace startrail
