// Tests that need no installed data: text readers, propagation, merging, cone search.
#include "startrail/catalog/star_catalog.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "startrail/catalog/text_readers.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

using ::testing::HasSubstr;

// hip_main.dat lines (CDS I/239, "H|" records, '|' separated, fixed byte columns). HIP 1 as
// in the published file; Vega with its Hipparcos (1997) J1991.25 astrometry. The test
// below checks the byte columns of the fields the reader uses against the ReadMe.
const std::string kHip1 =
    "H|           1| |00 00 00.22|+01 05 20.4| 9.10| |H|000.00091185|+01.08901332| |   3.54|"
    "   -5.20|   -1.88|  1.32|  0.74|  1.39|  1.36|  0.81| 0.32|-0.07|-0.11|-0.24| 0.09|-0.01|"
    " 0.10|-0.01| 0.01| 0.34|  0| 0.74|     1| 9.643|0.020| 9.130|0.019| | 0.482|0.025|T|0.55|"
    "0.03|L| | 9.2043|0.0020|0.017| 87| | 9.17| 9.06|       |0| | | |          |S| | |224700|"
    "B+00 5077 |          |          |0.66|F5          |S ";
const std::string kVega =
    "H|       91262| |18 36 56.19|+38 46 58.8| 0.03| |G|279.23410832|+38.78299311| | 128.93|"
    "  201.02|  287.46|  0.46|  0.51|  0.55|  0.51|  0.56|-0.02|-0.01| 0.00|-0.06| 0.03|-0.03|"
    " 0.03|-0.02|-0.02| 0.03|  0| 1.09| 91262| 0.004|0.003| 0.032|0.003| |-0.001|0.005|G|-0.01|"
    "0.01|A| | 0.0868|0.0011|0.015|120| |0.10|0.07|       |U|1| | |          | | | |172167|"
    "B+38 3238 |          |          |0.52|A0Vvar      |S ";

TEST(HipMain, HandMadeLinesAreInTheDocumentedByteColumns) {
  // 1-based byte columns from the I/239 ReadMe: RAdeg 52-63, Plx 80-86, pmRA 88-95,
  // B-V 246-251.
  for (const std::string* l : {&kHip1, &kVega}) {
    ASSERT_GE(l->size(), 259u);
    EXPECT_EQ((*l)[50], '|');
    EXPECT_EQ((*l)[63], '|');
    EXPECT_EQ((*l)[78], '|');
    EXPECT_EQ((*l)[86], '|');
    EXPECT_EQ((*l)[244], '|');
    EXPECT_EQ((*l)[251], '|');
  }
  EXPECT_EQ(kHip1.substr(51, 12), "000.00091185");
  EXPECT_EQ(kVega.substr(245, 6), "-0.001");
}

TEST(HipMain, ParsesFields) {
  TextCatalog t = parse_hip_main(kHip1 + "\n" + kVega + "\n", "hip_main.dat");
  ASSERT_EQ(t.stars.size(), 2u);
  const CatalogStar& a = t.stars[0];
  EXPECT_EQ(a.hip, 1);
  EXPECT_DOUBLE_EQ(a.ra_deg, 0.00091185);
  EXPECT_DOUBLE_EQ(a.dec_deg, 1.08901332);
  EXPECT_DOUBLE_EQ(a.vmag, 9.10);
  EXPECT_DOUBLE_EQ(a.parallax_mas, 3.54);
  EXPECT_DOUBLE_EQ(a.pmra_masyr, -5.20);
  EXPECT_DOUBLE_EQ(a.pmdec_masyr, -1.88);
  EXPECT_DOUBLE_EQ(a.bv, 0.482);
  EXPECT_DOUBLE_EQ(a.epoch_jyear, 1991.25);
  EXPECT_EQ(t.stars[1].hip, 91262);
  EXPECT_DOUBLE_EQ(t.stars[1].bv, -0.001);
}

TEST(HipMain, VegaPropagatedToJ2000MatchesPublishedPosition) {
  TextCatalog t = parse_hip_main(kVega, "x");
  ASSERT_EQ(t.stars.size(), 1u);
  // J2000 position of Vega (CATALOG.md): 279.234735°, +38.783692°.
  const double err =
      angle_between(propagate_unit(t.stars[0], 2000.0), radec_to_unit(279.234735, 38.783692)) *
      kRadToArcsec;
  EXPECT_LT(err, 0.1);
  // Not propagating would be ~3" off: the test can tell.
  EXPECT_GT(angle_between(t.stars[0].unit, radec_to_unit(279.234735, 38.783692)) * kRadToArcsec,
            2.5);
}

TEST(HipMain, SkipsStarsWithoutAstrometryAndNamesBadLines) {
  // HIP 1 with blank RAdeg/DEdeg and astrometry (as for the 263 stars without a solution).
  std::string no_astro = kHip1;
  no_astro.replace(51, 12, std::string(12, ' '));
  no_astro.replace(64, 12, std::string(12, ' '));
  TextCatalog t = parse_hip_main(no_astro + "\n" + kVega, "f.dat");
  EXPECT_EQ(t.stars.size(), 1u);
  EXPECT_EQ(t.skipped_no_astrometry, 1u);

  std::string bad = kVega;
  bad.replace(51, 12, "279.2341x832");
  try {
    parse_hip_main(kHip1 + "\n" + bad, "f.dat");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("f.dat:2:"));
    EXPECT_THAT(e.what(), HasSubstr("RAdeg"));
  }
  EXPECT_THROW(parse_hip_main("H|1|2|3\n", "f.dat"), Error);
  try {
    parse_hip_main(kHip1 + "\nthis is not a hip_main line\n", "g.dat");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("g.dat:2:"));
  }
}

TEST(HipMain, LoadsThroughStarCatalogWithMagnitudeFilter) {
  const auto path = std::filesystem::temp_directory_path() / "startrail_catalog_test_hip_main.dat";
  {
    std::ofstream out(path);
    out << kHip1 << "\n" << kVega << "\n";
  }
  CatalogOptions o;
  o.source = CatalogSource::hip_main;
  o.file = path;
  o.max_vmag = 10;
  StarCatalog c = StarCatalog::load(o);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].hip, 91262);  // brightest first
  EXPECT_EQ(c.summary().at_j1991, 2u);
  o.max_vmag = 5;
  EXPECT_EQ(StarCatalog::load(o).size(), 1u);
  std::filesystem::remove(path);
  try {
    StarCatalog::load(o);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
  }
  o.file.clear();
  EXPECT_THROW(StarCatalog::load(o), Error);
}

TEST(CsvCatalog, ReadsColumnsOptionalProperMotionAndEpochComment) {
  const std::string text =
      "# epoch J2016.5\n"
      "hip,ra_deg,dec_deg,vmag,pmra_mas_yr,pmdec_mas_yr\n"
      "91262,279.2347,38.7837,0.03,200.94,286.23\n"
      "7,10.5,-20.25,5.5,,\n";
  TextCatalog t = parse_catalog_csv(text, "s.csv", 2000.0);
  ASSERT_EQ(t.stars.size(), 2u);
  EXPECT_EQ(t.stars[0].hip, 91262);
  EXPECT_DOUBLE_EQ(t.stars[0].pmra_masyr, 200.94);
  EXPECT_DOUBLE_EQ(t.stars[0].epoch_jyear, 2016.5);
  EXPECT_DOUBLE_EQ(t.stars[1].pmra_masyr, 0.0);
  EXPECT_TRUE(std::isnan(t.stars[1].bv));

  TextCatalog u = parse_catalog_csv("id,ra_deg,dec_deg,vmag\n3,1,2,3\n", "t.csv", 2000.0);
  ASSERT_EQ(u.stars.size(), 1u);
  EXPECT_EQ(u.stars[0].hip, 3);
  EXPECT_DOUBLE_EQ(u.stars[0].epoch_jyear, 2000.0);
}

TEST(CsvCatalog, MalformedLinesNameFileAndLine) {
  try {
    parse_catalog_csv("hip,ra_deg,dec_deg,vmag\n1,2,3,4\n2,abc,3,4\n", "m.csv", 2000);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("m.csv:3"));
    EXPECT_THAT(e.what(), HasSubstr("ra_deg"));
  }
  try {
    parse_catalog_csv("hip,ra_deg,dec_deg,vmag\n1,2,95,4\n", "m.csv", 2000);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("m.csv:2"));
  }
  EXPECT_THROW(parse_catalog_csv("hip,ra_deg,vmag\n1,2,3\n", "m.csv", 2000), Error);
  // A repeated row would be merged with its twin (flux added: Capella from V 0.08 to -0.68).
  try {
    parse_catalog_csv(
        "hip,ra_deg,dec_deg,vmag\n24608,79.17,45.99,0.08\n1,2,3,4\n"
        "24608,79.17,45.99,0.08\n",
        "d.csv", 2000);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("d.csv:4"));
    EXPECT_THAT(e.what(), HasSubstr("repeats line 2"));
  }
  EXPECT_THROW(parse_catalog_csv("hip,ra_deg,dec_deg,vmag,epoch\n1,2,3,4,1e9\n", "e.csv", 2000),
               Error);
  EXPECT_THROW(parse_catalog_csv("# epoch J1e9\nhip,ra_deg,dec_deg,vmag\n1,2,3,4\n", "e.csv", 2000),
               Error);
}

TEST(Propagation, MovesByProperMotionTimesInterval) {
  CatalogStar s;
  s.ra_deg = 40;
  s.dec_deg = 60;
  s.pmra_masyr = 3000;
  s.pmdec_masyr = -4000;  // 5"/yr in total
  s.epoch_jyear = 1991.25;
  const Eigen::Vector3d a = propagate_unit(s, 1991.25);
  const Eigen::Vector3d b = propagate_unit(s, 2001.25);
  EXPECT_NEAR(angle_between(a, b) * kRadToArcsec, 50.0, 1e-6);
  double ra = 0, dec = 0;
  unit_to_radec(b, ra, dec);
  EXPECT_NEAR((dec - 60) * 3600, -40.0, 0.01);
  // East offset in RA·cos(Dec) at the mean declination (the path is a great circle, so the
  // first-order split is good to ~(50")²/ρ ≈ 0.01").
  EXPECT_NEAR((ra - 40) * 3600 * std::cos((60 - 20.0 / 3600) * kDegToRad), 30.0, 0.01);
}

std::vector<CatalogStar> random_stars(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> mag(-1, 8);
  std::vector<CatalogStar> v;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d u(g(rng), g(rng), g(rng));
    CatalogStar s;
    s.hip = static_cast<long long>(i + 1);
    unit_to_radec(u, s.ra_deg, s.dec_deg);
    s.vmag = mag(rng);
    s.epoch_jyear = 2000;
    v.push_back(s);
  }
  // Stars exactly on the poles and on RA 0 test the edge cases of the index.
  for (double dec : {90.0, -90.0, 0.0}) {
    CatalogStar s;
    s.hip = static_cast<long long>(v.size() + 1);
    s.ra_deg = 0;
    s.dec_deg = dec;
    s.vmag = 3;
    v.push_back(s);
  }
  return v;
}

std::vector<std::size_t> brute_force(const StarCatalog& c, const Eigen::Vector3d& dir, double r,
                                     double max_vmag) {
  std::vector<std::size_t> out;
  const Eigen::Vector3d d = dir.normalized();
  const double cr = std::cos(r);
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c[i].vmag < max_vmag && (r >= kPi || c[i].unit.dot(d) >= cr)) out.push_back(i);
  return out;
}

TEST(ConeSearch, EqualsBruteForceOnRandomQueries) {
  StarCatalog c = StarCatalog::from_stars(random_stars(20000, 1), 2000.0);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> unif(0, 1);
  std::size_t total = 0;
  for (int q = 0; q < 3000; ++q) {
    Eigen::Vector3d dir(g(rng), g(rng), g(rng));
    if (q % 10 == 0) dir = Eigen::Vector3d(1e-3 * g(rng), 1e-3 * g(rng), q % 20 ? 1 : -1);
    if (q % 10 == 1) dir = Eigen::Vector3d(1, 1e-4 * g(rng), 0.3 * g(rng));  // RA ≈ 0 seam
    const double r = (q % 7 == 0 ? 60.0 : 15.0) * kDegToRad * unif(rng) + (q == 5 ? 4.0 : 0.0);
    const double m = q % 3 == 0 ? 99.0 : 8.0 * unif(rng);
    std::vector<std::size_t> got = c.cone_search(dir * (0.5 + unif(rng)), r, m);
    ASSERT_EQ(got, brute_force(c, dir, r, m)) << "query " << q;
    total += got.size();
  }
  EXPECT_GT(total, 100000u);  // the queries are not trivially empty
  EXPECT_TRUE(c.cone_search(Eigen::Vector3d::UnitX(), -1.0).empty());
  EXPECT_EQ(c.cone_search(Eigen::Vector3d::UnitX(), kPi).size(), c.size());
  EXPECT_THROW(c.cone_search(Eigen::Vector3d::Zero(), 0.1), Error);
}

TEST(ConeSearch, FollowsPropagationAndIsBrightestFirst) {
  std::vector<CatalogStar> v(2);
  v[0].hip = 1;
  v[0].ra_deg = 10;
  v[0].dec_deg = 0;
  v[0].vmag = 5;
  v[0].epoch_jyear = 2000;
  v[0].pmra_masyr = 3.6e6;  // 1°/yr
  v[1] = v[0];
  v[1].hip = 2;
  v[1].vmag = 1;
  v[1].pmra_masyr = 0;
  StarCatalog c = StarCatalog::from_stars(v, 2000.0);
  EXPECT_EQ(c[0].hip, 2);  // sorted by magnitude
  EXPECT_EQ(c.cone_search(radec_to_unit(10, 0), 0.1 * kDegToRad).size(), 2u);
  StarCatalog later = c.propagated_to(2002.0);
  auto idx = later.cone_search(radec_to_unit(12, 0), 0.1 * kDegToRad);
  ASSERT_EQ(idx.size(), 1u);
  EXPECT_EQ(later[idx[0]].hip, 1);
  EXPECT_DOUBLE_EQ(later[idx[0]].ra_deg, 10.0);  // catalog position kept
  EXPECT_EQ(c.filtered(3.0).size(), 1u);
}

}  // namespace
}  // namespace startrail
