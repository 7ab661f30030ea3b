// Tests against the real Stellarium catalog of the Debian package stellarium-data, checked
// against the facts in shared/docs/CATALOG.md. Skipped when the package is not installed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "startrail/catalog/star_catalog.h"
#include "startrail/catalog/stellarium_reader.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kDir = kDefaultStellariumDir;

#define REQUIRE_STELLARIUM()                                                                \
  do {                                                                                      \
    if (!fs::exists(kDir / "stars_0_0v0_8.cat") || !fs::exists(kDir / "stars_1_0v0_8.cat")) \
      GTEST_SKIP() << "stellarium-data not installed (" << kDir.string()                    \
                   << "): apt-get install --no-install-recommends stellarium-data";         \
  } while (0)

CatalogOptions options(double max_vmag) {
  CatalogOptions o;
  o.dir = kDir;
  o.max_vmag = max_vmag;
  return o;
}

const StarCatalog& catalog75() {
  static const StarCatalog c = StarCatalog::load(options(7.5));
  return c;
}

const CatalogStar* find(const StarCatalog& c, long long hip) {
  for (const auto& s : c.stars())
    if (s.hip == hip) return &s;
  return nullptr;
}

TEST(Stellarium, HeadersAndRecordCounts) {
  REQUIRE_STELLARIUM();
  StellariumFile f0 = read_stellarium_file(kDir / "stars_0_0v0_8.cat");
  StellariumFile f1 = read_stellarium_file(kDir / "stars_1_0v0_8.cat");
  EXPECT_EQ(f0.header.level, 0);
  EXPECT_EQ(f1.header.level, 1);
  EXPECT_EQ(f0.header.mag_min_millimag, -2000);
  EXPECT_EQ(f1.header.mag_min_millimag, 6000);
  EXPECT_EQ(f0.zone_counts.size(), 20u);
  EXPECT_EQ(f1.zone_counts.size(), 80u);
  EXPECT_EQ(f0.stars.size(), 4979u);
  EXPECT_EQ(f1.stars.size(), 21806u);
  // Scale S (CATALOG.md): ≈3.557e-10 rad at level 0, 1.779e-10 at level 1.
  EXPECT_NEAR(stellarium_position_scale(0), 3.557e-10, 0.001e-10);
  EXPECT_NEAR(stellarium_position_scale(1), 1.779e-10, 0.001e-10);
  // Every decoded star lies inside (or on the edge of) its zone's triangle: a check of the
  // zone order and the position decoding independent of any reference star.
  for (const StellariumFile* f : {&f0, &f1}) {
    auto zones = icosahedron_zones(f->header.level);
    std::size_t k = 0;
    for (std::size_t z = 0; z < zones.size(); ++z) {
      const auto& c = zones[z].corner;
      for (std::uint32_t j = 0; j < f->zone_counts[z]; ++j, ++k) {
        const Eigen::Vector3d& u = f->stars[k].unit;
        for (int e = 0; e < 3; ++e) {
          const double side = c[e].cross(c[(e + 1) % 3]).normalized().dot(u);
          ASSERT_GT(side, -2e-6) << "record " << k << " outside zone " << z;
        }
      }
    }
  }
}

// CATALOG.md counts for files 0+1, "true V below" the limit. The decoded V sits on a 0.05
// grid and the true V lies in [V, V + 0.05): with the +0.025 midpoint the stored V is
// grid + 0.025, so "V + 0.025 < limit" and "decoded grid value < limit" select the same
// records for limits on the 0.05 grid. The documented numbers are record counts BEFORE
// merging duplicates (6 → 4,979 is exactly the number of records in file 0); after merging
// the catalog holds fewer stars, and the test checks that bookkeeping adds up.
TEST(Stellarium, CountsBelowMagnitudeLimits) {
  REQUIRE_STELLARIUM();
  const std::map<double, std::size_t> expected{
      {5.0, 1604}, {6.0, 4979}, {6.5, 8785}, {7.0, 15532}, {7.5, 26785}};
  for (const auto& [limit, count] : expected) {
    StarCatalog c = StarCatalog::load(options(limit));
    const CatalogSummary& s = c.summary();
    EXPECT_EQ(s.below_mag_limit, count) << "V < " << limit;
    EXPECT_EQ(s.stars + s.duplicates_merged + s.spurious_dropped, count) << "V < " << limit;
    EXPECT_LT(s.max_vmag, limit);
    EXPECT_EQ(s.files_read.size(), limit > 6.0 ? 2u : 1u);
  }
  const CatalogSummary& s = catalog75().summary();
  EXPECT_GT(s.duplicates_merged, 300u);  // 439 same-HIP pairs closer than 5" in files 0+1
  EXPECT_LT(s.duplicates_merged, 600u);
  EXPECT_EQ(s.spurious_dropped, 1u);
}

TEST(Stellarium, KnownStarsAtJ2000) {
  REQUIRE_STELLARIUM();
  struct Known {
    long long hip;
    double ra, dec, vmag;
  };
  // CATALOG.md (J2000 positions; V where given).
  const Known known[] = {{32349, 101.287155, -16.716116, -1.46},
                         {91262, 279.234735, 38.783692, 0.03},
                         {11767, 37.9546, 89.2641, 1.97},
                         {27989, 88.792939, 7.407063, NAN}};
  const StarCatalog& c = catalog75();  // unit vectors at J2000
  for (const auto& k : known) {
    const CatalogStar* s = find(c, k.hip);
    ASSERT_NE(s, nullptr) << k.hip;
    const double err = angle_between(s->unit, radec_to_unit(k.ra, k.dec)) * kRadToArcsec;
    EXPECT_LT(err, 1.0) << "HIP " << k.hip;
    if (!std::isnan(k.vmag)) {
      EXPECT_NEAR(s->vmag, k.vmag, 0.05) << "HIP " << k.hip;
    }
  }
  // Polaris is stored at J1991.25 (it is off the 1e-6° grid); Sirius at J2000.
  EXPECT_EQ(find(c, 11767)->epoch_jyear, 1991.25);
  EXPECT_EQ(find(c, 32349)->epoch_jyear, 2000.0);
  // The rule: a few percent of the stars at J2000, the rest J1991.25.
  const auto& sum = c.summary();
  EXPECT_GT(sum.at_j2000, sum.stars / 100);
  EXPECT_LT(sum.at_j2000, sum.stars / 10);
  EXPECT_EQ(sum.at_j2000 + sum.at_j1991, sum.stars);
  // Arcturus once (the spurious V 3.45 record dropped), at V ≈ −0.05.
  int arcturus = 0;
  for (const auto& s : c.stars()) arcturus += s.hip == 69673;
  EXPECT_EQ(arcturus, 1);
  EXPECT_LT(find(c, 69673)->vmag, 0.3);
}

// File 2 (read only above V 7.5): star counts go on growing smoothly past file 1's limit,
// ×1.4–2.0 per half magnitude as the Galaxy's counts do at these magnitudes (files 0+1:
// 7.0–7.5 holds 1.65× the 6.5–7.0 bin), up to V 9, where it stops being complete; and its
// fastest stars land on their published J2000 positions (SIMBAD, ICRS): Barnard's (HIP
// 87937, V 9.5, 10.3″/yr; 17h57m48.4997s +04°41′36.113″) and Kapteyn's (HIP 24186, V 8.9,
// 8.7″/yr; 05h11m40.59s −45°01′06.4″), which only holds with file 2 taken at J2000 (at
// J1991.25 they would be 90″ and 76″ off) and its proper motions decoded as files 0 and 1's.
TEST(Stellarium, FileTwoContinuesTheCountsToVNineAndHoldsBarnardsStar) {
  REQUIRE_STELLARIUM();
  if (!fs::exists(kDir / "stars_2_0v0_8.cat")) GTEST_SKIP() << "no stars_2_0v0_8.cat in " << kDir;
  const StarCatalog c = StarCatalog::load(options(9.6));
  EXPECT_EQ(c.summary().files_read.size(), 3u);
  EXPECT_THAT(c.summary().epoch_assumption, HasSubstr("complete to V 9"));
  std::map<int, int> half_mag_bins;  // bin b: V in [b/2, b/2 + 0.5)
  for (const auto& s : c.stars()) ++half_mag_bins[static_cast<int>(std::floor(2 * s.vmag))];
  for (int b = 13; b < 17; ++b) {  // 7.0–7.5 over 6.5–7.0, …, 8.5–9.0 over 8.0–8.5
    const double growth = static_cast<double>(half_mag_bins[b + 1]) / half_mag_bins[b];
    EXPECT_GT(growth, 1.4) << "V " << (b + 1) / 2.0 << "–" << (b + 2) / 2.0;
    EXPECT_LT(growth, 2.0) << "V " << (b + 1) / 2.0 << "–" << (b + 2) / 2.0;
  }
  EXPECT_LT(half_mag_bins[18], half_mag_bins[17] / 2);  // past V 9: Hipparcos stars only
  struct Known {
    long long hip;
    double ra, dec, vmag;
  };
  for (const Known& k :
       {Known{87937, 269.4520821, 4.6933647, 9.5}, Known{24186, 77.9191204, -45.0184339, 8.85}}) {
    const CatalogStar* s = find(c, k.hip);
    ASSERT_NE(s, nullptr) << "HIP " << k.hip;
    EXPECT_NEAR(s->vmag, k.vmag, 0.1) << "HIP " << k.hip;
    EXPECT_EQ(s->epoch_jyear, 2000.0) << "HIP " << k.hip;
    EXPECT_LT(angle_between(s->unit, radec_to_unit(k.ra, k.dec)) * kRadToArcsec, 1.0)
        << "HIP " << k.hip;
  }
}

// Published J2000 positions (SIMBAD, Hipparcos new reduction) of stars whose proper motion
// makes the epoch matter: the first group is stored at J2000 (on the 1e-6° grid), the second
// at J1991.25 although as bright as the first (so no magnitude rule can be right).
TEST(Stellarium, EpochRuleOnHighProperMotionStars) {
  REQUIRE_STELLARIUM();
  struct Ref {
    long long hip;
    int rh, rm;
    double rs;
    int sign, dd, dm;
    double ds;
    double epoch;
  };
  const Ref refs[] = {
      {37826, 7, 45, 18.94987, 1, 28, 1, 34.3160, 2000.0},    // Pollux 627 mas/yr
      {113368, 22, 57, 39.0465, -1, 29, 37, 20.050, 2000.0},  // Fomalhaut
      {37279, 7, 39, 18.11950, 1, 5, 13, 29.9552, 2000.0},    // Procyon 1.26"/yr
      {71683, 14, 39, 36.49400, -1, 60, 50, 2.3737, 2000.0},  // α Cen A 3.7"/yr
      {69673, 14, 15, 39.67207, 1, 19, 10, 56.6730, 2000.0},  // Arcturus 2.3"/yr
      {97649, 19, 50, 46.99855, 1, 8, 52, 5.9563, 2000.0},    // Altair
      {9884, 2, 7, 10.40570, 1, 23, 27, 44.7032, 1991.25},    // Hamal V 2.0
      {3419, 0, 43, 35.37090, -1, 17, 59, 11.7827, 1991.25},  // Diphda V 2.0
      {72607, 14, 50, 42.32580, 1, 74, 9, 19.8142, 1991.25},  // Kochab V 2.1
      {746, 0, 9, 10.68518, 1, 59, 8, 59.2120, 1991.25},      // Caph 0.55"/yr
  };
  const StarCatalog& c = catalog75();
  for (const auto& r : refs) {
    const double ra = (r.rh + r.rm / 60.0 + r.rs / 3600.0) * 15.0;
    const double dec = r.sign * (r.dd + r.dm / 60.0 + r.ds / 3600.0);
    const CatalogStar* s = find(c, r.hip);
    ASSERT_NE(s, nullptr) << r.hip;
    EXPECT_EQ(s->epoch_jyear, r.epoch) << "HIP " << r.hip;
    EXPECT_LT(angle_between(s->unit, radec_to_unit(ra, dec)) * kRadToArcsec, 0.3)
        << "HIP " << r.hip;
  }
}

TEST(Stellarium, EpochRuleBeatsTheAlternativesOnKnownStars) {
  REQUIRE_STELLARIUM();
  // With all positions taken as J1991.25, Sirius (1.3"/yr) would be 11" off at J2000;
  // with all at J2000 the grid rule's J1991.25 stars such as Polaris move.
  CatalogOptions o = options(2.5);
  o.stellarium_epoch_rule = StellariumEpochRule::all_j1991;
  StarCatalog wrong = StarCatalog::load(o);
  const double sirius_wrong =
      angle_between(find(wrong, 32349)->unit, radec_to_unit(101.287155, -16.716116)) * kRadToArcsec;
  EXPECT_GT(sirius_wrong, 10.0);
}

TEST(Stellarium, PropagationToAnotherEpoch) {
  REQUIRE_STELLARIUM();
  StarCatalog c = StarCatalog::load(options(1.0));
  StarCatalog later = c.propagated_to(2016.5);
  const CatalogStar* s0 = find(c, 32349);
  const CatalogStar* s1 = find(later, 32349);
  ASSERT_TRUE(s0 && s1);
  const double pm = std::hypot(s0->pmra_masyr, s0->pmdec_masyr) / 1000;  // "/yr
  EXPECT_NEAR(angle_between(s0->unit, s1->unit) * kRadToArcsec, pm * 16.5, 1e-3);
  EXPECT_NEAR(pm, 1.339, 0.01);  // Sirius: 1.34"/yr
}

TEST(Stellarium, ProperMotionMatchesHipPmDat) {
  REQUIRE_STELLARIUM();
  std::ifstream in(kDir / "hip_pm.dat");
  if (!in) GTEST_SKIP() << "hip_pm.dat not installed";
  std::map<long long, std::pair<double, double>> pm;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    long long h;
    double a, b;
    if (ss >> h >> a >> b) pm[h] = {a, b};
  }
  std::vector<double> err;
  for (const char* name : {"stars_0_0v0_8.cat", "stars_1_0v0_8.cat"}) {
    for (const auto& s : read_stellarium_file(kDir / name).stars) {
      auto it = pm.find(s.hip);
      if (s.hip == 0 || it == pm.end()) continue;
      err.push_back(std::hypot(s.pmra_masyr - it->second.first, s.pmdec_masyr - it->second.second));
    }
  }
  ASSERT_GT(err.size(), 25000u);
  std::nth_element(err.begin(), err.begin() + static_cast<long>(err.size() / 2), err.end());
  EXPECT_LT(err[err.size() / 2], 0.1);
}

TEST(Stellarium, ConeSearchEqualsBruteForceOnRealCatalog) {
  REQUIRE_STELLARIUM();
  StarCatalog c = StarCatalog::load(options(6.5)).propagated_to(2026.0);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0, 1);
  for (int q = 0; q < 500; ++q) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    const double r = 20 * kDegToRad * u(rng);
    const double m = 3 + 4 * u(rng);
    std::vector<std::size_t> want;
    for (std::size_t i = 0; i < c.size(); ++i)
      if (c[i].vmag < m && c[i].unit.dot(d.normalized()) >= std::cos(r)) want.push_back(i);
    ASSERT_EQ(c.cone_search(d, r, m), want) << q;
  }
  // Around Vega, 1°: Vega first (brightest).
  auto idx = c.cone_search(radec_to_unit(279.234735, 38.783692), kDegToRad);
  ASSERT_FALSE(idx.empty());
  EXPECT_EQ(c[idx.front()].hip, 91262);
}

class ScratchDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("startrail_catalog_test_" +
            std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::vector<char> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<char>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void write_bytes(const fs::path& p, const std::vector<char>& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(b.data(), static_cast<std::streamsize>(b.size()));
}

TEST_F(ScratchDir, MissingFolderNamesPathAndInstallCommand) {
  CatalogOptions o = options(6);
  o.dir = dir_ / "nope";
  try {
    StarCatalog::load(o);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir_ / "nope").string()));
    EXPECT_THAT(e.what(), HasSubstr("apt-get install --no-install-recommends stellarium-data"));
  }
  // Empty folder: names the missing file.
  o.dir = dir_;
  try {
    StarCatalog::load(o);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("stars_0_0v0_8.cat"));
    EXPECT_THAT(e.what(), HasSubstr("apt-get"));
  }
}

TEST_F(ScratchDir, EnvironmentVariableOverridesFolder) {
  const fs::path d = dir_ / "from_env";
  ::setenv(kCatalogDirEnv, d.c_str(), 1);
  try {
    StarCatalog::load_default(6.0);
    ::unsetenv(kCatalogDirEnv);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    ::unsetenv(kCatalogDirEnv);
    EXPECT_THAT(e.what(), HasSubstr(d.string()));
  }
}

TEST_F(ScratchDir, TruncatedAndBadMagicFilesAreErrors) {
  REQUIRE_STELLARIUM();
  std::vector<char> bytes = read_bytes(kDir / "stars_0_0v0_8.cat");
  ASSERT_EQ(bytes.size(), 32u + 80u + 28u * 4979u);
  std::vector<char> cut(bytes.begin(), bytes.end() - 10);
  write_bytes(dir_ / "stars_0_0v0_8.cat", cut);
  CatalogOptions o = options(6);
  o.dir = dir_;
  try {
    StarCatalog::load(o);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir_ / "stars_0_0v0_8.cat").string()));
    EXPECT_THAT(e.what(), HasSubstr("truncated"));
  }
  std::vector<char> tiny(bytes.begin(), bytes.begin() + 20);
  write_bytes(dir_ / "stars_0_0v0_8.cat", tiny);
  EXPECT_THROW(StarCatalog::load(o), Error);
  std::vector<char> bad = bytes;
  bad[0] = 0x11;
  write_bytes(dir_ / "stars_0_0v0_8.cat", bad);
  try {
    StarCatalog::load(o);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("magic"));
  }
  // Intact copy loads the same stars.
  write_bytes(dir_ / "stars_0_0v0_8.cat", bytes);
  EXPECT_EQ(StarCatalog::load(o).summary().below_mag_limit, 4979u);
  // File 1 missing when V ≥ 6 is asked for: named.
  o.max_vmag = 7;
  try {
    StarCatalog::load(o);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("stars_1_0v0_8.cat"));
  }
}

}  // namespace
}  // namespace startrail
