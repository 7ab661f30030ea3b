// The memory-mapped database file (version 2): round trip through the mapped table, and
// damaged files (truncated, flipped header byte, old version, corrupt table entries) give
// a clear Error or no match, never a crash. Uses a synthetic sky so it needs no catalog.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "startrail/attitude/pattern_database.h"
#include "startrail/core/error.h"

namespace startrail {
namespace {

namespace fs = std::filesystem;

PatternDatabase synthetic_database() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<CatalogStar> stars(1500);
  for (std::size_t i = 0; i < stars.size(); ++i) {
    stars[i].hip = static_cast<long long>(i + 1);
    stars[i].ra_deg = 360 * u(rng);
    stars[i].dec_deg = std::asin(2 * u(rng) - 1) * 180 / M_PI;  // uniform on the sphere
    stars[i].pmra_masyr = 100 * (u(rng) - 0.5);
    stars[i].vmag = 1 + 4.9 * u(rng);
  }
  PatternDatabaseOptions o;
  o.fov_min_deg = o.fov_max_deg = 20;
  o.max_vmag = 6;
  return PatternDatabase::build(StarCatalog::from_stars(std::move(stars)), o);
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void write_all(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string load_error(const fs::path& p) {
  try {
    PatternDatabase::load(p);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

struct TempFile {
  fs::path path =
      fs::temp_directory_path() / ("startrail_pattern_db_" + std::to_string(::getpid()) + ".bin");
  ~TempFile() { fs::remove(path); }
};

TEST(PatternDatabaseFile, MappedTableFindsEveryPatternAndMatchesTheBuiltOne) {
  const PatternDatabase db = synthetic_database();
  ASSERT_GT(db.patterns().size(), 1000u);
  TempFile f;
  db.save(f.path);
  const PatternDatabase back = PatternDatabase::load(f.path);
  ASSERT_EQ(back.patterns().size(), db.patterns().size());
  ASSERT_EQ(back.catalog().size(), db.catalog().size());
  ASSERT_EQ(back.levels().size(), db.levels().size());
  for (std::size_t p = 0; p < db.patterns().size(); p += 13) {
    const Pattern& a = db.patterns()[p];
    const Pattern& b = back.patterns()[p];
    EXPECT_EQ(a.key, b.key);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(a.star[k], b.star[k]);
    // The mapped table gives back the same range as the built one.
    std::vector<std::uint32_t> built, mapped;
    db.for_each_with_key(a.key, [&](std::uint32_t i) { built.push_back(i); });
    back.for_each_with_key(a.key, [&](std::uint32_t i) { mapped.push_back(i); });
    EXPECT_EQ(built, mapped);
    EXPECT_NE(std::find(mapped.begin(), mapped.end(), p), mapped.end()) << p;
  }
  for (std::uint32_t s = 0; s < db.catalog().size(); s += 97)
    EXPECT_LT((back.unit(s) - db.unit(s)).norm(), 1e-12);
  // A copy shares the mapping and outlives the original.
  PatternDatabase copy;
  {
    PatternDatabase tmp = PatternDatabase::load(f.path);
    copy = tmp;
  }
  EXPECT_EQ(copy.patterns()[5].key, db.patterns()[5].key);
}

TEST(PatternDatabaseFile, TruncatedFlippedOrOldFilesGiveClearErrors) {
  const PatternDatabase db = synthetic_database();
  TempFile f;
  db.save(f.path);
  const std::string good = read_all(f.path);
  ASSERT_GT(good.size(), 1000u);

  // Truncated anywhere: in the table, the patterns, the stars, the header, the prefix.
  for (std::size_t keep : {good.size() - 1, good.size() / 2, std::size_t{5000}, std::size_t{40},
                           std::size_t{12}, std::size_t{0}}) {
    write_all(f.path, good.substr(0, keep));
    const std::string msg = load_error(f.path);
    EXPECT_FALSE(msg.empty()) << keep;
    EXPECT_NE(msg.find(f.path.string()), std::string::npos) << msg;
  }
  write_all(f.path, good.substr(0, good.size() - 1));
  EXPECT_NE(load_error(f.path).find("truncated"), std::string::npos);
  write_all(f.path, good + "x");  // trailing bytes
  EXPECT_FALSE(load_error(f.path).empty());

  // Every single flipped byte of the prefix, header and the first stars is caught (the
  // checksum covers what the parser might accept, e.g. a digit of the ratio tolerance).
  const std::size_t header_len =
      static_cast<unsigned char>(good[12]) + 256u * static_cast<unsigned char>(good[13]);
  for (std::size_t at = 0; at < 24 + header_len + 200; at += 7) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    write_all(f.path, bad);
    EXPECT_FALSE(load_error(f.path).empty()) << "flipped byte " << at;
  }

  // An old version-1 file: refused with a message that says to rebuild it.
  std::string old = good;
  old[8] = 1;
  write_all(f.path, old);
  const std::string msg = load_error(f.path);
  EXPECT_NE(msg.find("version 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rebuild"), std::string::npos) << msg;

  write_all(f.path, "not a database");
  EXPECT_NE(load_error(f.path).find("not a startrail pattern database"), std::string::npos);
  fs::remove(f.path);
  EXPECT_NE(load_error(f.path).find("cannot open"), std::string::npos);
}

TEST(PatternDatabaseFile, CorruptTableAndPatternEntriesAreSkippedNotDereferenced) {
  const PatternDatabase db = synthetic_database();
  TempFile f;
  db.save(f.path);
  std::string bytes = read_all(f.path);
  const std::size_t n = db.patterns().size();
  // Table is the file's tail; patterns (24 bytes) just before it. Overwrite the whole
  // table with 0xFF (huge start/count, no empty slot) and one pattern's star index.
  std::size_t slots = 16;
  std::size_t unique = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (i == 0 || db.patterns()[i].key != db.patterns()[i - 1].key) ++unique;
  while (slots < 2 * unique + 1) slots *= 2;
  const std::size_t table_at = bytes.size() - slots * 12, patterns_at = table_at - n * 24;
  std::string damaged = bytes;
  for (std::size_t i = table_at; i < bytes.size(); ++i) damaged[i] = '\xff';
  write_all(f.path, damaged);
  const PatternDatabase bad = PatternDatabase::load(f.path);  // not scanned at load
  int calls = 0;
  for (std::size_t p = 0; p < n; p += 101)
    bad.for_each_with_key(db.patterns()[p].key, [&](std::uint32_t) { ++calls; });
  bad.for_each_with_key(0xFFFFFFFFu, [&](std::uint32_t) { ++calls; });  // terminates
  EXPECT_EQ(calls, 0);

  damaged = bytes;
  for (int k = 0; k < 4; ++k) damaged[patterns_at + 4 * static_cast<std::size_t>(k)] = '\xff';
  damaged[patterns_at + 3] = '\x7f';  // star[0] of pattern 0 = 0x7fxxxxff: out of range
  write_all(f.path, damaged);
  const PatternDatabase bad2 = PatternDatabase::load(f.path);
  bool saw0 = false, saw_other = false;
  bad2.for_each_with_key(db.patterns()[0].key, [&](std::uint32_t i) {
    saw0 |= (i == 0);
    saw_other = true;
  });
  EXPECT_FALSE(saw0);
  // Its neighbours under the same key are still served.
  std::size_t same_key = 0;
  for (std::size_t i = 0; i < n && db.patterns()[i].key == db.patterns()[0].key; ++i) ++same_key;
  EXPECT_EQ(saw_other, same_key > 1);
}

}  // namespace
}  // namespace startrail
