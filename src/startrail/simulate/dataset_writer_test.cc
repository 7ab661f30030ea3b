// Data set output: identical bytes for the same seed, atomic failure, star points.
#include "startrail/simulate/dataset_writer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/star_points.h"

namespace startrail {
namespace {

namespace fs = std::filesystem;

std::string bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// A small fast scenario: 160 × 160 px, inertial, slewing, a synthetic sky of 3000 stars.
struct Small {
  ScenarioConfig config;
  StarCatalog catalog;
};
Small small(std::uint64_t seed, NoiseMode mode = NoiseMode::kPhysical) {
  Small s;
  ScenarioConfig& c = s.config;
  c = scenario_preset("paper-flat");  // sensor x = body x, mean-peak SNR
  c.seed = seed;
  c.camera.width = c.camera.height = 160;
  c.camera.focal_length_mm = 10.0;  // 4.7° field: ≈ 5 stars of 3000 per frame
  c.attitude.pointing = AttitudeProfileOptions::Pointing::kInertial;
  c.attitude.inertial_attitude = attitude_from_pointing(10, 20, 0);
  c.attitude.slew_rate_body = Eigen::Vector3d(0.5, 0.2, 0) * kDegToRad;
  c.imaging.frames = 3;
  c.noise.mode = mode;
  std::vector<CatalogStar> stars;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> mag(2, 5.9);
  for (int i = 0; i < 3000; ++i) {
    CatalogStar st;
    st.hip = i + 1;
    unit_to_radec(Eigen::Vector3d(n01(rng), n01(rng), n01(rng)), st.ra_deg, st.dec_deg);
    st.vmag = mag(rng);
    stars.push_back(st);
  }
  s.catalog = StarCatalog::from_stars(stars);
  return s;
}

class DatasetWriter : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("startrail_dataset_test_" +
             std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

TEST_F(DatasetWriter, SameSeedGivesIdenticalFilesOtherSeedDiffers) {
  const Small a = small(5), b = small(6);
  const FrameRenderer ra(a.config, a.catalog), rb(b.config, b.catalog);
  DatasetOptions opt;
  opt.threads = 2;
  write_dataset(ra, root_ / "one", opt);
  opt.threads = 1;
  write_dataset(ra, root_ / "two", opt);
  write_dataset(rb, root_ / "other", opt);
  for (const char* f : {"frame_000000.fits", "frame_000002.fits", "truth_stars.csv",
                        "truth_frames.csv", "scenario.json"})
    EXPECT_EQ(bytes(root_ / "one" / f), bytes(root_ / "two" / f)) << f;
  EXPECT_NE(bytes(root_ / "one" / "frame_000001.fits"),
            bytes(root_ / "other" / "frame_000001.fits"));
  EXPECT_FALSE(fs::exists(root_ / "one" / "points.csv"));
  // The truth tables read back with the documented columns.
  const CsvTable stars = CsvTable::read(root_ / "one" / "truth_stars.csv");
  for (const char* col : {"frame", "hip", "vmag", "x_mid", "y_mid", "x_avg", "y_avg", "photons"})
    EXPECT_TRUE(stars.has_column(col)) << col;
  const CsvTable frames = CsvTable::read(root_ / "one" / "truth_frames.csv");
  EXPECT_EQ(frames.rows(), 3u);
  for (const char* col : {"frame", "time_s", "date_utc", "q0", "q1", "q2", "q3", "wx", "wy", "wz"})
    EXPECT_TRUE(frames.has_column(col)) << col;
  EXPECT_NEAR(frames.number(2, frames.column("time_s")), 2.0, 1e-12);
  EXPECT_NEAR(frames.number(0, frames.column("wx")), 0.5 * kDegToRad, 1e-9);
  // The scenario written is the scenario used.
  EXPECT_EQ(scenario_to_json(load_scenario(root_ / "one" / "scenario.json")).dump(),
            scenario_to_json(a.config).dump());
}

TEST_F(DatasetWriter, FailureLeavesNoOutput) {
  const Small a = small(5);
  const FrameRenderer r(a.config, a.catalog);
  std::ofstream(root_ / "file") << "x";
  EXPECT_THROW(write_dataset(r, root_ / "file" / "sub"), Error);
  EXPECT_FALSE(fs::exists(root_ / "file" / "sub"));
  std::size_t entries = 0;
  for (const auto& e : fs::directory_iterator(root_)) entries += e.exists();
  EXPECT_EQ(entries, 1u);
}

TEST_F(DatasetWriter, PointsOnlyNoiseMatchesTheStatedSigma) {
  Small a = small(9);
  a.config.imaging.frames = 40;
  a.config.sensor.read_noise_e = 60;  // a noticeable background term
  const FrameRenderer r(a.config, a.catalog);
  DatasetOptions opt;
  opt.points_only = true;
  const DatasetSummary s = write_dataset(r, root_ / "p", opt);
  EXPECT_FALSE(fs::exists(root_ / "p" / "frame_000000.fits"));
  const auto truth = read_star_points(root_ / "p" / "points_true.csv");
  const auto noisy = read_star_points(root_ / "p" / "points.csv");
  EXPECT_EQ(truth.size(), s.points_true);
  EXPECT_EQ(noisy.size(), s.points_noisy);
  ASSERT_GT(noisy.size(), 100u);
  // Normalised residuals against the exposure-averaged truth are standard normal.
  const CsvTable st = CsvTable::read(root_ / "p" / "truth_stars.csv");
  std::map<std::pair<int, long long>, std::pair<double, double>> avg;
  for (std::size_t i = 0; i < st.rows(); ++i)
    avg[{static_cast<int>(st.integer(i, st.column("frame"))), st.integer(i, st.column("hip"))}] = {
        st.number(i, st.column("x_avg")), st.number(i, st.column("y_avg"))};
  double s2 = 0;
  for (const StarPoint& p : noisy) {
    const auto& m = avg.at({p.frame, p.hip});
    ASSERT_GT(p.sigma_xy, 0.0);
    s2 +=
        (std::pow(p.x - m.first, 2) + std::pow(p.y - m.second, 2)) / (2 * p.sigma_xy * p.sigma_xy);
  }
  const double n = static_cast<double>(noisy.size());
  // Each point's (Δx² + Δy²)/(2σ_xy²) has mean 1 (σ_xy is the RMS of the two axis σ).
  EXPECT_NEAR(s2 / n, 1.0, 4 * std::sqrt(2.0 / n) + 0.05);
  // True points are the positions at the frame time.
  for (const StarPoint& p : truth) EXPECT_EQ(p.sigma_xy, 0.0);
}

TEST(StarPoints, CrbSigmaScalesWithSignalAndBackground) {
  // Photon-limited: σ² = s²/N with s² = σ_psf² + 1/12.
  const CentroidSigma a = centroid_sigma_crb(1e4, 1.0, 0.0, 0.0, true);
  EXPECT_NEAR(a.along, std::sqrt((1.0 + 1.0 / 12) / 1e4), 1e-12);
  EXPECT_NEAR(a.across, a.along, 1e-15);
  // Background-limited: σ ∝ 1/N.
  const CentroidSigma b1 = centroid_sigma_crb(1e3, 1.0, 0.0, 400.0, false);
  const CentroidSigma b2 = centroid_sigma_crb(2e3, 1.0, 0.0, 400.0, false);
  EXPECT_NEAR(b1.along / b2.along, 2.0, 1e-12);
  // A smear widens the along-track error only (mostly).
  const CentroidSigma c = centroid_sigma_crb(1e4, 1.0, 10.0, 100.0, true);
  EXPECT_GT(c.along, 2 * c.across);
  EXPECT_EQ(centroid_sigma_crb(0, 1, 0, 1, true).along, 0.0);
}

}  // namespace
}  // namespace startrail
