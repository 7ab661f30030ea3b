#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>

#include "startrail/core/error.h"

#include "startrail/attitude/camera_refinement.h"
#include "startrail/attitude/identification_test_util.h"
#include "startrail/attitude/pattern_database.h"
#include "startrail/attitude/star_identifier.h"

namespace startrail {
namespace {

CameraModel paper_camera() {
  CameraModel c;  // 43.3 mm, 15 µm, 1024² → 20.1° field
  return c;
}

bool have_catalog() {
  const char* env = std::getenv(kCatalogDirEnv);
  return std::filesystem::exists(std::filesystem::path(env ? env : kDefaultStellariumDir) /
                                 "stars_0_0v0_8.cat");
}

// One database for the whole suite (built once: ≈ 1 s).
const PatternDatabase& database_20deg() {
  static const PatternDatabase db = [] {
    StarCatalog cat = StarCatalog::load_default(6.5);
    PatternDatabaseOptions o;
    o.fov_min_deg = o.fov_max_deg = paper_camera().fov_x_deg();
    o.max_vmag = 6.5;
    return PatternDatabase::build(cat, o);
  }();
  return db;
}

#define REQUIRE_CATALOG()                             \
  if (!have_catalog())                                \
  GTEST_SKIP() << "Stellarium catalog not installed " \
                  "(apt-get install stellarium-data); skipping"

TEST(PatternDatabase, RatiosAreScaleFreeAndKeysFindEveryPattern) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  EXPECT_GT(db.patterns().size(), 10000u);
  // Every stored pattern is found under its own key (the table loses nothing).
  for (std::size_t p = 0; p < db.patterns().size(); p += 997) {
    bool found = false;
    db.for_each_with_key(db.patterns()[p].key, [&](std::uint32_t i) { found |= (i == p); });
    EXPECT_TRUE(found) << p;
  }
  // Ratios do not change when the pattern is scaled (tangent plane, small field).
  Eigen::Vector3d v[4] = {{0, 0, 1}, {0.05, 0, 1}, {0, 0.08, 1}, {0.06, 0.07, 1}};
  Eigen::Vector3d w[4];
  for (int i = 0; i < 4; ++i) {
    w[i] = Eigen::Vector3d(v[i].x() * 1.05, v[i].y() * 1.05, 1).normalized();
    v[i].normalize();
  }
  double r1[5], r2[5];
  pattern_ratios(v, r1);
  pattern_ratios(w, r2);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(r1[i], r2[i], 2e-4);
}

TEST(PatternDatabase, SaveLoadRoundTripAndRejectsForeignFiles) {
  REQUIRE_CATALOG();
  StarCatalog cat = StarCatalog::load_default(5.0);
  PatternDatabaseOptions o;
  o.fov_min_deg = o.fov_max_deg = 20;
  o.max_vmag = 5.0;
  PatternDatabase db = PatternDatabase::build(cat, o);
  auto path = std::filesystem::temp_directory_path() / "startrail_db_test.bin";
  db.save(path);
  PatternDatabase back = PatternDatabase::load(path);
  ASSERT_EQ(back.patterns().size(), db.patterns().size());
  ASSERT_EQ(back.catalog().size(), db.catalog().size());
  EXPECT_EQ(back.patterns()[123].key, db.patterns()[123].key);
  EXPECT_LT((back.unit(17) - db.unit(17)).norm(), 1e-12);
  {
    std::ofstream bad(path);
    bad << "not a database";
  }
  EXPECT_THROW(PatternDatabase::load(path), Error);
  std::filesystem::remove(path);
  EXPECT_THROW(PatternDatabase::load(path), Error);
}

// The accuracy requirement: 1 px centroid noise, 2 false stars per frame, random attitudes
// over the whole sky. ≥ 99 % of frames with ≥ 4 detectable stars identified, and no
// confident wrong answer (error > 10 arcmin; 1 px is 71″ and a 20° field constrains roll to ≈ 1′)
// over 1000 frames.
TEST(StarIdentifier, LostInSpaceThousandRandomFrames) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  StarIdentifier id(db, cam);
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(7);
  testing::SyntheticFrameOptions o;
  int eligible = 0, solved = 0, wrong = 0, wrong_ids = 0, matches = 0;
  double err2 = 0, pred2 = 0;
  // STARTRAIL_ATTITUDE_TRIALS=20000 for a larger run (not in CI).
  const char* env = std::getenv("STARTRAIL_ATTITUDE_TRIALS");
  const int trials = env ? std::max(1000, std::atoi(env)) : 1000;
  double ms = 0;
  std::vector<double> times;
  for (int f = 0; f < trials; ++f) {
    auto frame = testing::synthetic_frame(cat, cam, testing::random_attitude(rng), f, o, rng);
    FrameSolution s = id.lost_in_space(frame.points);
    times.push_back(s.time_ms);
    ms += s.time_ms;
    if (frame.detectable >= 4) ++eligible;
    if (!s.solved) continue;
    AttitudeError e = attitude_error(s.q, frame.q);
    if (e.total_arcsec > 600) {
      std::printf(
          "wrong: frame %d, error %.0f arcsec, matched %d of %d points (%d true), "
          "bound %.2g, residual %.1f arcsec, focal %.1f px, candidates %d\n",
          f, e.total_arcsec, s.matched, s.points, frame.detectable, s.false_match_probability,
          s.residual_arcsec, s.focal_px, s.candidates_verified);
      ++wrong;
      continue;
    }
    if (frame.detectable >= 4) ++solved;
    // A point is misidentified when its catalog star is not the one imaged (> 3 px from it;
    // close doubles within a few arcsec are the same image).
    for (const auto& m : s.matches) {
      ++matches;
      if (frame.unit[m.point].isZero() || angle_between(frame.unit[m.point], db.unit(m.star)) >
                                              3 * cam.pixel_scale_arcsec() * kArcsecToRad)
        ++wrong_ids;
    }
    err2 += e.cross_boresight_arcsec * e.cross_boresight_arcsec;
    pred2 += s.sigma_cross_arcsec * s.sigma_cross_arcsec;
  }
  std::sort(times.begin(), times.end());
  std::printf(
      "%d frames: %d of %d eligible solved, %d wrong (> 10'), %d of %d stars misidentified, "
      "RMS cross-boresight error / predicted %.3f, wall ms per frame mean %.3f median "
      "%.3f p99 %.3f\n",
      trials, solved, eligible, wrong, wrong_ids, matches, std::sqrt(err2 / pred2), ms / trials,
      times[times.size() / 2], times[times.size() * 99 / 100]);
  EXPECT_EQ(wrong, 0);
  EXPECT_GE(solved, 0.99 * eligible) << solved << " of " << eligible;
  // A false star can sit on a catalog position by chance; almost all identities are right.
  EXPECT_LT(wrong_ids, 0.002 * matches) << wrong_ids << " of " << matches;
  // The error agrees with the covariance.
  EXPECT_NEAR(std::sqrt(err2 / pred2), 1.0, 0.2);
}

TEST(StarIdentifier, ToleratesFieldOfViewKnownToFivePercent) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel truth = paper_camera();
  std::mt19937_64 rng(8);
  StarCatalog cat = db.catalog();
  for (double factor : {0.95, 1.05}) {
    CameraModel guess = truth;
    guess.focal_length_mm *= factor;
    StarIdentifier id(db, guess);
    int solved = 0;
    for (int f = 0; f < 50; ++f) {
      auto frame = testing::synthetic_frame(cat, truth, testing::random_attitude(rng), f, {}, rng);
      FrameSolution s = id.lost_in_space(frame.points);
      if (!s.solved) continue;
      EXPECT_LT(attitude_error(s.q, frame.q).total_arcsec, 600);
      EXPECT_NEAR(s.focal_px / truth.focal_px(), 1.0, 0.002);
      ++solved;
    }
    EXPECT_GE(solved, 48) << "focal factor " << factor;
  }
}

// A lens with strong barrel distortion (k1 −0.45: 2.8 %, 20 px at the corner of the 20°
// field): the patterns still match and verify, but a focal-only fit leaves residuals far
// above the centroid noise and fails its check in 6 of these 10 frames; the joint refinement
// (k1 freed) is then tried and its answer, checked the same way, is right.
TEST(StarIdentifier, StrongDistortionFailsFocalOnlyAndSolvesWithTheJointFit) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  CameraModel truth = paper_camera();
  truth.k1 = -0.45;
  const CameraModel nominal = paper_camera();
  SolveOptions joint;
  joint.camera_refinement.parameters = parse_camera_parameters("focal+center+k1");
  StarIdentifier id_joint(db, nominal, joint);
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(41);
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.2;
  o.detect_vmag = 6.5;
  o.false_stars = 1;
  int solved_joint = 0;
  double worst = 0;
  for (int f = 0; f < 10; ++f) {
    auto frame = testing::synthetic_frame(cat, truth, testing::random_attitude(rng), f, o, rng);
    FrameSolution b = id_joint.lost_in_space(frame.points);
    if (!b.solved) continue;
    ++solved_joint;
    EXPECT_TRUE(b.camera_refinement.valid && b.camera_refinement.freed.k1) << "frame " << f;
    EXPECT_NEAR(b.camera.k1, truth.k1, 4 * b.camera_refinement.sigma_k1) << "frame " << f;
    worst = std::max(worst, attitude_error(b.q, frame.q).cross_boresight_arcsec);
  }
  std::printf("k1 -0.45: solved %d of 10; worst cross-boresight %.1f″\n", solved_joint, worst);
  // Before (the joint fit ran only after a focal-only answer): 4 of 10, as focal-only.
  EXPECT_GE(solved_joint, 9);
  EXPECT_LT(worst, 60);  // the pixel is 71″
}

// A bright foreground below the sky (lit windows, lamps: 60 points, each brighter than the
// brightest star, in the bottom 30 % of the image). Flagged as on a rough background by the
// extractor, they are sorted after the stars and the frame solves; unflagged they take every
// pattern place and the verification's brightest points.
TEST(StarIdentifier, BrightForegroundPointsFlaggedRoughAreSortedLast) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  StarIdentifier id(db, cam);
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0, 1);
  int solved_flagged = 0, solved_unflagged = 0;
  for (int f = 0; f < 6; ++f) {
    auto frame = testing::synthetic_frame(cat, cam, testing::random_attitude(rng), f, {}, rng);
    double brightest = 0;
    for (const StarPoint& p : frame.points) brightest = std::max(brightest, p.flux);
    std::vector<StarPoint> unflagged = frame.points, flagged = frame.points;
    for (int k = 0; k < 60; ++k) {
      StarPoint p;
      p.x = u(rng) * (cam.width - 1);
      p.y = cam.height * (0.7 + 0.3 * u(rng)) - 1;
      p.flux = brightest * (2 + 20 * u(rng));
      p.sigma_xy = 1;
      unflagged.push_back(p);
      p.flags = kFlagRoughBackground;
      flagged.push_back(p);
    }
    FrameSolution a = id.lost_in_space(flagged), b = id.lost_in_space(unflagged);
    if (a.solved) {
      ++solved_flagged;
      EXPECT_LT(attitude_error(a.q, frame.q).cross_boresight_arcsec, 60) << "frame " << f;
    }
    if (b.solved) {
      ++solved_unflagged;
      EXPECT_LT(attitude_error(b.q, frame.q).cross_boresight_arcsec, 60) << "frame " << f;
    }
  }
  std::printf("bright foreground: solved %d of 6 flagged, %d unflagged\n", solved_flagged,
              solved_unflagged);
  EXPECT_EQ(solved_flagged, 6);
}

// Few stars (V < 5: ≈ 15 in the 20° field), all brighter than 150 false points (a noisy or
// JPEG frame's faint detections): among the brightest 100 points the stars are too few for
// the binomial bound, among the brightest 12 or 25 nearly every point hits a star, so the
// verification also counts the shorter prefixes (Bonferroni over them).
TEST(StarIdentifier, VerificationFindsTheEvidenceAmongTheBrightestPoints) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  StarIdentifier id(db, cam);
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> u(0, 1);
  testing::SyntheticFrameOptions o;
  o.detect_vmag = 5.0;
  o.false_stars = 0;
  o.centroid_sigma_px = 0.5;
  int frames = 0, solved = 0;
  for (int f = 0; f < 10; ++f) {
    auto frame = testing::synthetic_frame(cat, cam, testing::random_attitude(rng), f, o, rng);
    if (frame.detectable < 10) continue;
    ++frames;
    double faintest = 1e300;
    for (const StarPoint& p : frame.points) faintest = std::min(faintest, p.flux);
    std::vector<StarPoint> pts = frame.points;
    for (int k = 0; k < 150; ++k) {
      StarPoint p;
      p.x = u(rng) * (cam.width - 1);
      p.y = u(rng) * (cam.height - 1);
      p.flux = faintest * (0.2 + 0.7 * u(rng));
      p.sigma_xy = 0.5;
      pts.push_back(p);
    }
    FrameSolution s = id.lost_in_space(pts);
    if (!s.solved) continue;
    ++solved;
    EXPECT_LT(attitude_error(s.q, frame.q).cross_boresight_arcsec, 60) << "frame " << f;
  }
  std::printf("%d frames of >= 10 stars (V < 5) + 150 faint false points: %d solved\n", frames,
              solved);
  EXPECT_GE(frames, 6);
  EXPECT_GE(solved, frames - 1);
}

// The covariance against the attitude error over 200 frames at 0.5 px centroid noise: with
// the points' σ right, the a-priori and a-posteriori σ both predict the error's RMS; with σ
// stated 2× too small, the a-priori σ is 2× too small and the a-posteriori one (scaled by the
// fit's χ²) still right.
TEST(StarIdentifier, AposterioriSigmaPredictsTheErrorWhenThePointsSigmaIsWrong) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  StarIdentifier id(db, cam);
  for (double stated_over_true : {1.0, 0.5}) {
    std::mt19937_64 rng(21);
    testing::SyntheticFrameOptions o;
    o.centroid_sigma_px = 0.5;
    o.false_stars = 0;
    double e2 = 0, prior2 = 0, post2 = 0, chi2 = 0;
    int n = 0;
    for (int f = 0; f < 200; ++f) {
      auto frame =
          testing::synthetic_frame(db.catalog(), cam, testing::random_attitude(rng), f, o, rng);
      for (StarPoint& p : frame.points) p.sigma_xy *= stated_over_true;
      const FrameSolution s = id.lost_in_space(frame.points);
      if (!s.solved) continue;
      const double e = attitude_error(s.q, frame.q).cross_boresight_arcsec;
      e2 += e * e;
      prior2 += s.sigma_cross_arcsec * s.sigma_cross_arcsec;
      post2 += s.sigma_cross_posterior_arcsec * s.sigma_cross_posterior_arcsec;
      chi2 += s.reduced_chi2;
      ++n;
    }
    ASSERT_GE(n, 195);
    const double prior_ratio = std::sqrt(e2 / prior2), post_ratio = std::sqrt(e2 / post2);
    SCOPED_TRACE(::testing::Message()
                 << "stated σ / true σ " << stated_over_true << ": measured / a-priori "
                 << prior_ratio << ", measured / a-posteriori " << post_ratio
                 << ", mean reduced χ² " << chi2 / n);
    std::printf("stated σ / true σ %.1f: measured / a-priori %.3f, / a-posteriori %.3f, χ² %.3f\n",
                stated_over_true, prior_ratio, post_ratio, chi2 / n);
    EXPECT_NEAR(post_ratio, 1.0, 0.2);
    EXPECT_NEAR(prior_ratio, 1.0 / stated_over_true, 0.2 / stated_over_true);
    EXPECT_NEAR(chi2 / n, 1.0 / (stated_over_true * stated_over_true),
                0.25 / (stated_over_true * stated_over_true));
  }
}

TEST(StarIdentifier, NoAnswerForFalseStarsOnlyOrTooFew) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  StarIdentifier id(db, paper_camera());
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1023);
  int false_solved = 0;
  // 30 frames: each exhausts the search (1,365 patterns of the 15 brightest, up to 2,000
  // verifications), 0.1–0.3 s in Release or under ASan; 100 made this the slowest
  // unit test of both CI passes.
  for (int f = 0; f < 30; ++f) {
    std::vector<StarPoint> pts(40);
    for (auto& p : pts) p.x = u(rng), p.y = u(rng), p.flux = u(rng);
    FrameSolution s = id.lost_in_space(pts);
    if (s.solved) ++false_solved;
    EXPECT_FALSE(s.reason.empty() && !s.solved);
  }
  EXPECT_EQ(false_solved, 0);
  std::vector<StarPoint> three(3);
  FrameSolution s = id.lost_in_space(three);
  EXPECT_FALSE(s.solved);
  EXPECT_NE(s.reason.find("too few"), std::string::npos);
}

TEST(StarIdentifier, SequenceTracksAndFallsBack) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(10);
  // A slew of 0.5°/s about a tilted axis, 1 Hz, 40 frames; frame 20 holds only false stars.
  Eigen::Quaterniond q0 = testing::random_attitude(rng);
  Eigen::Vector3d w = Eigen::Vector3d(0.3, 1, 0.2).normalized() * 0.5 * kDegToRad;
  std::vector<StarPoint> all;
  std::vector<Eigen::Quaterniond> truth;
  for (int f = 0; f < 40; ++f) {
    Eigen::Quaterniond q = quaternion_from_rotation_vector(-w * f) * q0;
    truth.push_back(q);
    testing::SyntheticFrameOptions o;
    if (f == 20) o.detect_vmag = -10;  // nothing real
    auto frame = testing::synthetic_frame(cat, cam, q, f, o, rng);
    for (auto& p : frame.points) p.time_s = f, all.push_back(p);
  }
  auto sol = solve_sequence(all, cam, db);
  ASSERT_EQ(sol.size(), 40u);
  int tracked = 0;
  for (int f = 0; f < 40; ++f) {
    if (f == 20) {
      EXPECT_FALSE(sol[f].solved);
      continue;
    }
    ASSERT_TRUE(sol[f].solved) << f << ": " << sol[f].reason;
    EXPECT_LT(attitude_error(sol[f].q, truth[f]).total_arcsec, 600);
    if (sol[f].mode == SolveMode::kTracking) ++tracked;
  }
  EXPECT_EQ(sol[0].mode, SolveMode::kLostInSpace);
  EXPECT_EQ(sol[21].mode, SolveMode::kLostInSpace);  // re-acquired after the lost frame
  EXPECT_GE(tracked, 35);
}

// Step 7 (a) against truth: a near-double planted in the catalog (a companion 4 px from a
// V ≈ 4 star, 0.3 mag fainter), imaged — as the extractor sees such a pair — as ONE point at
// their photocentre (1.7 px from the brighter star) with the σ of the other points. Without
// the screening that point, matched to the brighter star at 35 σ, biases the attitude and the
// fit's χ²; with it (the unresolved check alone, no outlier rejection) the error follows the
// covariance again and χ²/ν ≈ 1.
TEST(StarIdentifier, UnresolvedNeighbourIsLeftOutOfTheFit) {
  REQUIRE_CATALOG();
  const CameraModel cam = paper_camera();
  const StarCatalog full = StarCatalog::load_default(6.5);
  // The target: the first V 3.5–4.5 star away from the poles with no catalog star within
  // 40 px; its companion 4 px away (4 × 71.3″).
  const double px_rad = 1 / cam.focal_px();
  std::size_t target = full.size();
  for (std::size_t i = 0; i < full.size() && target == full.size(); ++i) {
    double ra, dec;
    unit_to_radec(full[i].unit, ra, dec);
    if (full[i].vmag < 3.5 || full[i].vmag > 4.5 || std::abs(dec) > 40) continue;
    if (full.cone_search(full[i].unit, 40 * px_rad, 99).size() == 1) target = i;
  }
  ASSERT_LT(target, full.size());
  double ra0, dec0;
  unit_to_radec(full[target].unit, ra0, dec0);
  std::vector<CatalogStar> patch;
  for (std::size_t i : full.cone_search(full[target].unit, 26 * kDegToRad, 99)) {
    CatalogStar st = full[i];
    st.pmra_masyr = st.pmdec_masyr = 0;
    st.ra_deg = 0, st.dec_deg = 0;
    unit_to_radec(full[i].unit, st.ra_deg, st.dec_deg);  // at the catalog's epoch, no motion
    st.epoch_jyear = full.epoch();
    patch.push_back(st);
  }
  CatalogStar companion = patch.front();
  for (const CatalogStar& st : patch)
    if (st.hip == full[target].hip) companion = st;
  const long long target_hip = companion.hip, companion_hip = 9999999;
  companion.hip = companion_hip;
  companion.vmag += 0.3;
  companion.dec_deg += 4 * px_rad * kRadToDeg;
  patch.push_back(companion);
  const StarCatalog cat = StarCatalog::from_stars(patch, full.epoch());
  PatternDatabaseOptions dbo;
  dbo.fov_min_deg = dbo.fov_max_deg = cam.fov_x_deg();
  const PatternDatabase db = PatternDatabase::build(cat, dbo);

  SolveOptions unscreened;
  unscreened.unresolved_radius_px = 0;
  unscreened.excluded_flags = 0;
  unscreened.reject_sigma = 0;
  SolveOptions unresolved_only = unscreened;
  unresolved_only.unresolved_radius_px = SolveOptions{}.unresolved_radius_px;
  const StarIdentifier off(db, cam, unscreened), on(db, cam, unresolved_only), defaults(db, cam);
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-1, 1);
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.05;
  o.false_stars = 0;
  struct Sums {
    double e2 = 0, p2 = 0, chi2 = 0;
    int n = 0, dropped = 0;
  } s_off, s_on, s_def;
  int frames = 0;
  for (int f = 0; f < 40; ++f) {
    // The pair within 5° of the boresight, any roll.
    const Eigen::Quaterniond q =
        attitude_from_pointing(ra0 + 5 * u(rng), dec0 + 5 * u(rng), 180 * u(rng));
    auto frame = testing::synthetic_frame(cat, cam, q, f, o, rng);
    // The pair as one point at its photocentre.
    std::vector<StarPoint> pts;
    StarPoint merged;
    double flux = 0, fx = 0, fy = 0;
    for (std::size_t i = 0; i < frame.points.size(); ++i) {
      const StarPoint& p = frame.points[i];
      if (frame.hip[i] != target_hip && frame.hip[i] != companion_hip) {
        pts.push_back(p);
        continue;
      }
      merged = p;
      flux += p.flux, fx += p.flux * p.x, fy += p.flux * p.y;
    }
    ASSERT_GT(flux, 0);
    merged.flux = flux;
    merged.x = fx / flux, merged.y = fy / flux;
    pts.push_back(merged);
    ++frames;
    for (auto [id, sums] : {std::pair{&off, &s_off}, {&on, &s_on}, {&defaults, &s_def}}) {
      const FrameSolution sol = id->lost_in_space(pts);
      ASSERT_TRUE(sol.solved) << sol.reason;
      const double e = attitude_error(sol.q, q).cross_boresight_arcsec;
      sums->e2 += e * e;
      sums->p2 += sol.sigma_cross_arcsec * sol.sigma_cross_arcsec;
      sums->chi2 += sol.reduced_chi2;
      sums->dropped += sol.dropped_unresolved + sol.dropped_outliers;
      ++sums->n;
      if (id == &on) {
        // ≥: the real catalog has close pairs of its own.
        EXPECT_GE(sol.dropped_unresolved, 1) << "frame " << f;
        for (const StarMatch& m : sol.matches) EXPECT_NE(m.hip, target_hip);
      }
    }
  }
  auto ratio = [](const Sums& x) { return std::sqrt(x.e2 / x.p2); };
  std::printf(
      "planted 4 px double, %d frames: cross-boresight RMS %.3f″ / predicted = %.2f, χ²/ν %.2f "
      "unscreened; %.3f″, %.2f, %.2f with the unresolved check; %.3f″, %.2f, %.2f with the "
      "defaults (%d stars dropped)\n",
      frames, std::sqrt(s_off.e2 / s_off.n), ratio(s_off), s_off.chi2 / s_off.n,
      std::sqrt(s_on.e2 / s_on.n), ratio(s_on), s_on.chi2 / s_on.n, std::sqrt(s_def.e2 / s_def.n),
      ratio(s_def), s_def.chi2 / s_def.n, s_def.dropped);
  EXPECT_GT(ratio(s_off), 2.0);
  EXPECT_GT(s_off.chi2 / s_off.n, 3.0);
  EXPECT_LT(std::sqrt(s_on.e2 / s_on.n), 0.5 * std::sqrt(s_off.e2 / s_off.n));
  EXPECT_NEAR(ratio(s_on), 1.0, 0.25);
  EXPECT_NEAR(s_on.chi2 / s_on.n, 1.0, 0.15);
  EXPECT_NEAR(ratio(s_def), 1.0, 0.25);
  EXPECT_NEAR(s_def.chi2 / s_def.n, 1.0, 0.15);
}

// Step 7 (b): a point flagged blended, 1 px (20 σ) off its star, is left out of the fit even
// with the other two checks off; unflagged (and the checks off) it is used and biases χ².
TEST(StarIdentifier, BlendedPointIsLeftOutOfTheFit) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  SolveOptions flags_only;
  flags_only.unresolved_radius_px = 0;
  flags_only.reject_sigma = 0;
  SolveOptions none = flags_only;
  none.excluded_flags = 0;
  const StarIdentifier id(db, cam, flags_only), id_none(db, cam, none);
  std::mt19937_64 rng(41);
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.05;
  o.false_stars = 0;
  double chi2_flagged = 0, chi2_used = 0;
  for (int f = 0; f < 20; ++f) {
    auto frame =
        testing::synthetic_frame(db.catalog(), cam, testing::random_attitude(rng), f, o, rng);
    // The brightest true point (it is sure to be matched) is the blend.
    std::size_t b = 0;
    for (std::size_t i = 0; i < frame.points.size(); ++i)
      if (frame.points[i].flux > frame.points[b].flux) b = i;
    frame.points[b].x += 1.0;
    frame.points[b].flags |= kFlagBlended;
    const FrameSolution s = id.lost_in_space(frame.points);
    ASSERT_TRUE(s.solved) << s.reason;
    EXPECT_EQ(s.dropped_flagged, 1);
    EXPECT_EQ(s.dropped_unresolved + s.dropped_outliers, 0);
    for (const StarMatch& m : s.matches) EXPECT_NE(m.point, b);
    chi2_flagged += s.reduced_chi2;
    const FrameSolution t = id_none.lost_in_space(frame.points);
    ASSERT_TRUE(t.solved) << t.reason;
    EXPECT_EQ(t.dropped_flagged, 0);
    chi2_used += t.reduced_chi2;
  }
  EXPECT_NEAR(chi2_flagged / 20, 1.0, 0.2);
  EXPECT_GT(chi2_used / 20, 4.0);  // one 20 σ star among ≈ 45: χ²/ν ≈ 1 + 400/90
}

// Step 7 (c) against truth, 300 frames: on clean frames (σ right) no rightly identified star
// is rejected (expected: 300 × ≈ 48 stars × 3.7e-6 = 0.05; the rejections that do happen are
// misidentified stars — a close pair's two points swapped, the unresolved check being off
// here — which is what the rejection is for); a star planted 20 σ off is rejected in every
// frame and no good star with it; with every σ stated 2× too small (a common misstatement
// the robust scale absorbs) almost no good star is rejected either.
TEST(StarIdentifier, OutlierRejectionRemovesAPlanted20SigmaPointAndNoGoodOne) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  SolveOptions reject_only;
  reject_only.unresolved_radius_px = 0;  // the catalog's close pairs are not the subject
  reject_only.excluded_flags = 0;
  SolveOptions keep_all = reject_only;
  keep_all.reject_sigma = 0;
  const StarIdentifier id(db, cam, reject_only), id_all(db, cam, keep_all);
  // Good stars (identity right: the imaged star's catalog entry itself) that
  // `kept` lacks but the unrejected fit of the same points has.
  auto good_rejected = [&](const testing::SyntheticFrame& frame, const std::vector<StarPoint>& pts,
                           const FrameSolution& kept, std::size_t ignore) {
    const FrameSolution all = id_all.lost_in_space(pts);
    int n = 0;
    for (const StarMatch& m : all.matches) {
      if (m.point == ignore) continue;
      bool in = false;
      for (const StarMatch& k : kept.matches) in |= k.point == m.point;
      if (in || frame.unit[m.point].isZero()) continue;
      if (angle_between(frame.unit[m.point], db.unit(m.star)) < kArcsecToRad) ++n;  // the star
    }
    return n;
  };
  std::mt19937_64 rng(51);
  std::uniform_real_distribution<double> angle(0, 2 * kPi);
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.1;
  o.false_stars = 0;
  o.flux_scatter_mag = 0.1;
  int frames = 0, clean_rejected = 0, clean_good_rejected = 0, planted_rejected = 0,
      others_good_rejected = 0, stars = 0, understated_good_rejected = 0, understated_stars = 0;
  for (int f = 0; f < 300; ++f) {
    auto frame =
        testing::synthetic_frame(db.catalog(), cam, testing::random_attitude(rng), f, o, rng);
    if (frame.points.size() < 8) continue;
    const FrameSolution clean = id.lost_in_space(frame.points);
    if (!clean.solved) continue;
    ++frames;
    clean_rejected += clean.dropped_outliers;
    clean_good_rejected += good_rejected(frame, frame.points, clean, frame.points.size());
    stars += clean.matched + clean.dropped_outliers;
    // A matched star moved 20 σ.
    const std::size_t planted = clean.matches[clean.matches.size() / 2].point;
    std::vector<StarPoint> pts = frame.points;
    const double a = angle(rng);
    pts[planted].x += 20 * o.centroid_sigma_px * std::cos(a);
    pts[planted].y += 20 * o.centroid_sigma_px * std::sin(a);
    const FrameSolution s = id.lost_in_space(pts);
    ASSERT_TRUE(s.solved) << s.reason;
    bool kept = false;
    for (const StarMatch& m : s.matches) kept |= m.point == planted;
    planted_rejected += !kept;
    others_good_rejected += good_rejected(frame, pts, s, planted);
    // Every σ stated 2× too small.
    for (StarPoint& p : frame.points) p.sigma_xy *= 0.5;
    const FrameSolution u = id.lost_in_space(frame.points);
    ASSERT_TRUE(u.solved) << u.reason;
    understated_good_rejected += good_rejected(frame, frame.points, u, frame.points.size());
    understated_stars += u.matched + u.dropped_outliers;
  }
  std::printf(
      "%d frames, %d stars: clean frames: %d rejected, %d of them rightly identified; planted "
      "20 σ point rejected in %d, good stars with it %d; σ stated 2× too small: %d good of %d "
      "rejected\n",
      frames, stars, clean_rejected, clean_good_rejected, planted_rejected, others_good_rejected,
      understated_good_rejected, understated_stars);
  ASSERT_GE(frames, 290);
  EXPECT_EQ(clean_good_rejected, 0);
  EXPECT_LE(clean_rejected, 0.001 * stars);
  EXPECT_EQ(planted_rejected, frames);
  EXPECT_EQ(others_good_rejected, 0);
  EXPECT_LE(understated_good_rejected, 0.001 * understated_stars);
  // Bad options are refused with a message.
  SolveOptions bad;
  bad.reject_sigma = -1;
  EXPECT_THROW(StarIdentifier(db, cam, bad), Error);
  bad = SolveOptions{};
  bad.unresolved_radius_px = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(StarIdentifier(db, cam, bad), Error);
}

// Tracking's first pass matches within 15 px: a bright false point 8 px from a catalog star
// that has no point of its own is matched to it and pulls the focal length fitted in that
// pass; the second pass's radius (5 × the first's RMS residual) mostly leaves the point out
// (the frames where it does not are step 7 (c)'s business, off here, and not counted). The
// final attitude must come from the final focal length: it came from the previous pass's,
// which gave χ²/ν up to 250 at 0.03 px centroids in the paper demo.
TEST(StarIdentifier, TrackingFitsTheAttitudeAtTheFittedFocalLength) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  SolveOptions o;
  o.unresolved_radius_px = 0;
  o.excluded_flags = 0;
  o.reject_sigma = 0;
  const StarIdentifier id(db, cam, o);
  std::mt19937_64 rng(61);
  testing::SyntheticFrameOptions so;
  so.centroid_sigma_px = 0.03;
  so.false_stars = 0;
  int planted = 0, out_of_fit = 0;
  double chi2_max = 0, e2 = 0, p2 = 0;
  for (int f = 0; f < 20; ++f) {
    const Eigen::Quaterniond q = testing::random_attitude(rng);
    auto frame = testing::synthetic_frame(db.catalog(), cam, q, f, so, rng);
    // A catalog star in the image fainter than the detection limit (no point), away from the
    // centre (where the focal length matters), gets a bright false point 8 px away.
    std::vector<std::size_t> near;
    db.catalog().cone_search(q.conjugate() * Eigen::Vector3d::UnitZ(), 14 * kDegToRad, 6.5, near);
    for (std::size_t i : near) {
      if (db.catalog()[i].vmag < 6.1) continue;
      const auto px = cam.project_to_pixel(q * db.catalog()[i].unit);
      if (!px || !cam.in_image(*px, -20) ||
          (*px - Eigen::Vector2d(cam.principal_x(), cam.principal_y())).norm() < 350)
        continue;
      StarPoint p = frame.points.front();
      p.x = px->x() + 8, p.y = px->y();
      p.flux = 1e5;
      frame.points.push_back(p);
      ++planted;
      break;
    }
    const FrameSolution s = id.track(frame.points, q);
    ASSERT_TRUE(s.solved) << s.reason;
    bool in_fit = false;
    for (const StarMatch& m : s.matches) in_fit |= m.point == frame.points.size() - 1;
    if (in_fit) continue;
    ++out_of_fit;
    chi2_max = std::max(chi2_max, s.reduced_chi2);
    const double e = attitude_error(s.q, q).cross_boresight_arcsec;
    e2 += e * e;
    p2 += s.sigma_cross_arcsec * s.sigma_cross_arcsec;
  }
  std::printf(
      "%d frames with a planted false point, %d without it in the final fit: largest χ²/ν "
      "%.2f, cross measured / predicted %.2f\n",
      planted, out_of_fit, chi2_max, std::sqrt(e2 / p2));
  EXPECT_GE(planted, 18);
  EXPECT_GE(out_of_fit, 15);
  EXPECT_LT(chi2_max, 2.0);
  EXPECT_LT(std::sqrt(e2 / p2), 1.3);
}

// The attitude covariance with the focal length fitted, when the weights are lopsided: the
// case of a slewing sensor with Vega in the field (attitude/focal_attitude.h). One point per
// frame ≥ 400 px from the centre is measured 100× better (σ 0.003 px) than the others
// (0.3 px). The unweighted focal length of before, noisy from the faint stars, moved the
// bright star radially and the attitude with it, outside QUEST's covariance (conditional on
// the focal length): measured / predicted 1.72 cross-boresight here (roll 1.07). Uniform weights
// are the control (the covariance must not be inflated there either).
TEST(StarIdentifier, CovarianceIncludesTheFittedFocalLengthWithOneBrightStar) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  const StarIdentifier id(db, cam);
  for (const bool lopsided : {true, false}) {
    std::mt19937_64 rng(83);
    std::normal_distribution<double> g(0, 1);
    testing::SyntheticFrameOptions so;
    so.centroid_sigma_px = 0.3;
    so.false_stars = 0;
    double ec2 = 0, pc2 = 0, er2 = 0, pr2 = 0;
    int n = 0;
    for (int f = 0; f < 150; ++f) {
      const Eigen::Quaterniond q = testing::random_attitude(rng);
      auto frame = testing::synthetic_frame(db.catalog(), cam, q, f, so, rng);
      if (lopsided) {
        bool planted = false;
        for (std::size_t i = 0; i < frame.points.size() && !planted; ++i) {
          const auto px = cam.project_to_pixel(q * frame.unit[i]);
          if (!px || (*px - Eigen::Vector2d(cam.principal_x(), cam.principal_y())).norm() < 400)
            continue;
          StarPoint& p = frame.points[i];
          p.sigma_xy = 0.003;
          p.x = px->x() + p.sigma_xy * g(rng);
          p.y = px->y() + p.sigma_xy * g(rng);
          p.flux = 1e7;
          planted = true;
        }
        if (!planted) continue;
      }
      const FrameSolution s = id.track(frame.points, q);
      if (!s.solved) continue;
      const AttitudeError e = attitude_error(s.q, q);
      ec2 += e.cross_boresight_arcsec * e.cross_boresight_arcsec;
      er2 += e.roll_arcsec * e.roll_arcsec;
      pc2 += s.sigma_cross_arcsec * s.sigma_cross_arcsec;
      pr2 += s.sigma_roll_arcsec * s.sigma_roll_arcsec;
      ++n;
    }
    const double cross = std::sqrt(ec2 / pc2), roll = std::sqrt(er2 / pr2);
    std::printf("%s weights, %d frames: measured / predicted cross-boresight %.2f, roll %.2f\n",
                lopsided ? "one 100x better point" : "uniform", n, cross, roll);
    ASSERT_GE(n, 120);
    // 120+ frames: the ratio of an RMS over ≈ 240 (cross) or 120 (roll) squared normal
    // components has a relative σ of ≈ 5–7 %; the band is ±3 σ of that.
    EXPECT_NEAR(cross, 1.0, 0.2) << (lopsided ? "lopsided" : "uniform");
    EXPECT_NEAR(roll, 1.0, 0.2) << (lopsided ? "lopsided" : "uniform");
  }
}

// The roll convention stated in `solve --help` and the README: roll 0 puts north up (−y) and
// east left (−x); positive roll turns north counterclockwise on the displayed image.
// A lens with barrel distortion and an offset principal point, solved from a nominal camera
// (centred, undistorted): the joint refinement (step 6) must free k1 (and the principal
// point when the stars support it), bring the parameters back within their σ, lower the
// residual and not increase the attitude error; focal-only stays biased.
TEST(StarIdentifier, CameraRefinementOnADistortedOffCentreLens) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  CameraModel truth = paper_camera();
  truth.k1 = -0.1;  // ≈ 4.5 px at the corner of the 20° field
  truth.cx = 511.5 + 12;
  truth.cy = 511.5 - 8;
  const CameraModel nominal = paper_camera();
  SolveOptions joint;
  joint.camera_refinement.parameters = parse_camera_parameters("focal+center+k1");
  StarIdentifier id_focal(db, nominal), id_joint(db, nominal, joint);
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(21);
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.2;
  o.detect_vmag = 6.5;
  o.false_stars = 1;
  int frames = 0, freed_k1 = 0, freed_c = 0;
  double e_focal = 0, e_joint = 0, z2_k1 = 0, res_f = 0, res_j = 0, err2 = 0, pred2 = 0;
  for (int f = 0; f < 20; ++f) {
    auto frame = testing::synthetic_frame(cat, truth, testing::random_attitude(rng), f, o, rng);
    FrameSolution a = id_focal.lost_in_space(frame.points);
    FrameSolution b = id_joint.lost_in_space(frame.points);
    if (!a.solved) continue;
    ASSERT_TRUE(b.solved) << b.reason;
    ++frames;
    const auto& r = b.camera_refinement;
    e_focal += attitude_error(a.q, frame.q).cross_boresight_arcsec;
    e_joint += attitude_error(b.q, frame.q).cross_boresight_arcsec;
    err2 += std::pow(attitude_error(b.q, frame.q).cross_boresight_arcsec, 2);
    pred2 += b.sigma_cross_arcsec * b.sigma_cross_arcsec;
    res_f += a.residual_arcsec;
    res_j += b.residual_arcsec;
    if (!r.valid) continue;
    if (r.freed.k1) {
      ++freed_k1;
      const double z = (b.camera.k1 - truth.k1) / r.sigma_k1;
      EXPECT_LT(std::abs(z), 4) << "frame " << f;
      z2_k1 += z * z;
    }
    if (r.freed.center) {
      ++freed_c;
      EXPECT_LT(std::abs(b.camera.cx - truth.cx), 4 * r.sigma_cx_px) << "frame " << f;
      EXPECT_LT(std::abs(b.camera.cy - truth.cy), 4 * r.sigma_cy_px) << "frame " << f;
    }
  }
  std::printf(
      "%d frames: k1 freed in %d (RMS z %.2f), centre in %d; mean cross-boresight error "
      "focal-only %.1f″, joint %.1f″ (RMS / predicted %.2f); mean residual %.2f″ → %.2f″\n",
      frames, freed_k1, std::sqrt(z2_k1 / std::max(1, freed_k1)), freed_c, e_focal / frames,
      e_joint / frames, std::sqrt(err2 / pred2), res_f / frames, res_j / frames);
  EXPECT_GE(frames, 18);
  // The centre is 14.4 px off (≈ 1030″ of boresight bias at 71″/px) and detectable at 20°
  // with these stars: freed in most frames, the error falls well below the bias and agrees
  // with the marginal covariance.
  EXPECT_GE(freed_k1, frames - 1);
  EXPECT_GE(freed_c, frames / 2);
  EXPECT_LT(e_joint, 0.5 * e_focal);
  EXPECT_GT(std::sqrt(err2 / pred2), 0.6);
  EXPECT_LT(std::sqrt(err2 / pred2), 1.5);
  EXPECT_LT(res_j, 0.7 * res_f);
}

// The ordinary case — a centred, undistorted camera — with the joint refinement asked for:
// the significance guard keeps the principal point and k1 fixed in nearly every frame, and
// the attitude is no worse than focal-only.
TEST(StarIdentifier, CameraRefinementDoesNotHurtAnIdealCamera) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  SolveOptions joint;
  joint.camera_refinement.parameters = parse_camera_parameters("focal+center+k1");
  StarIdentifier id_focal(db, cam), id_joint(db, cam, joint);
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(22);
  testing::SyntheticFrameOptions o;  // 1 px noise, 2 false stars, V < 6
  int frames = 0, freed_c = 0, freed_k1 = 0;
  double e_focal = 0, e_joint = 0;
  for (int f = 0; f < 60; ++f) {
    auto frame = testing::synthetic_frame(cat, cam, testing::random_attitude(rng), f, o, rng);
    FrameSolution a = id_focal.lost_in_space(frame.points);
    FrameSolution b = id_joint.lost_in_space(frame.points);
    ASSERT_EQ(a.solved, b.solved);
    if (!a.solved) continue;
    ++frames;
    freed_c += b.camera_refinement.valid && b.camera_refinement.freed.center;
    freed_k1 += b.camera_refinement.valid && b.camera_refinement.freed.k1;
    e_focal += attitude_error(a.q, frame.q).cross_boresight_arcsec;
    e_joint += attitude_error(b.q, frame.q).cross_boresight_arcsec;
  }
  std::printf(
      "%d frames: centre freed in %d, k1 in %d; mean cross-boresight error focal-only "
      "%.2f″, joint %.2f″\n",
      frames, freed_c, freed_k1, e_focal / frames, e_joint / frames);
  EXPECT_GE(frames, 58);
  EXPECT_LE(freed_c, frames / 10);
  EXPECT_LE(freed_k1, frames / 10);
  EXPECT_LT(e_joint, 1.15 * e_focal);
}

// A sequence through the distorted, off-centre lens with the joint refinement: tracking must
// predict with the previous frame's refined camera, so frames after the first still track.
TEST(StarIdentifier, SequenceTracksWithARefinedCamera) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  CameraModel truth = paper_camera();
  truth.k1 = -0.1;
  truth.cx = 511.5 + 12;
  truth.cy = 511.5 - 8;
  StarCatalog cat = db.catalog();
  std::mt19937_64 rng(23);
  Eigen::Quaterniond q0 = testing::random_attitude(rng);
  Eigen::Vector3d w = Eigen::Vector3d(0.3, 1, 0.2).normalized() * 0.5 * kDegToRad;
  std::vector<StarPoint> all;
  std::vector<Eigen::Quaterniond> q_true;
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.2;
  o.detect_vmag = 6.5;
  for (int f = 0; f < 10; ++f) {
    q_true.push_back(quaternion_from_rotation_vector(-w * f) * q0);
    auto frame = testing::synthetic_frame(cat, truth, q_true.back(), f, o, rng);
    for (auto& p : frame.points) p.time_s = f, all.push_back(p);
  }
  SolveOptions joint;
  joint.camera_refinement.parameters = parse_camera_parameters("focal+center+k1");
  auto sol = solve_sequence(all, paper_camera(), db, joint);
  ASSERT_EQ(sol.size(), 10u);
  for (int f = 0; f < 10; ++f) {
    ASSERT_TRUE(sol[f].solved) << f << ": " << sol[f].reason;
    // Frame 1 has no rate yet (0.5° ≈ 25 px off its prediction): lost-in-space.
    if (f >= 2) {
      EXPECT_EQ(sol[f].mode, SolveMode::kTracking) << f;
    }
    EXPECT_TRUE(sol[f].camera_refinement.valid && sol[f].camera_refinement.freed.k1) << f;
    // Well below the 1030″ bias of a fixed centre (σ ≈ 2 px ≈ 150″ per axis when freed).
    EXPECT_LT(attitude_error(sol[f].q, q_true[f]).cross_boresight_arcsec, 700) << f;
  }
}

// Parity (star_identifier.h): a mirrored frame's points (x → W − 1 − x) are solved with
// mirrored = true and the un-mirrored camera's attitude — the simulated truth — and the right
// stars; the frame as simulated is solved normal without a mirrored search. Four seeds, the
// last with an off-centre principal point (the identifier's camera is the un-mirrored one).
struct ParityFrame {
  CameraModel cam;
  testing::SyntheticFrame frame;
  std::vector<StarPoint> mirrored;
};
ParityFrame make_parity_frame(const StarCatalog& cat, std::uint64_t seed, bool off_centre) {
  ParityFrame p;
  p.cam = paper_camera();
  if (off_centre) p.cam.cx = 540.0, p.cam.cy = 495.0;
  std::mt19937_64 rng(seed);
  testing::SyntheticFrameOptions o;
  o.centroid_sigma_px = 0.3;
  // A field with at least 8 true stars (an eligible frame for both parities).
  do p.frame = testing::synthetic_frame(cat, p.cam, testing::random_attitude(rng), 0, o, rng);
  while (p.frame.detectable < 8);
  p.mirrored = mirror_points_x(p.frame.points, p.cam.width);
  return p;
}

TEST(StarIdentifierParity, MirroredFrameSolvedMirroredWithTheUnmirroredAttitude) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const StarCatalog& cat = db.catalog();
  for (std::uint64_t seed : {31u, 32u, 33u, 34u}) {
    const ParityFrame p = make_parity_frame(cat, seed, seed == 34u);
    SolveOptions o;
    o.parity = Parity::kAuto;
    StarIdentifier id(db, p.cam, o);
    const FrameSolution s = id.lost_in_space(p.mirrored);
    ASSERT_TRUE(s.solved) << seed << ": " << s.reason;
    EXPECT_TRUE(s.mirrored) << seed;
    EXPECT_EQ(s.parities_tried, 2) << seed;
    EXPECT_LE(s.false_match_probability, o.false_match_threshold) << seed;
    // The attitude, roll included, within 4 σ of its covariance (σ 0.3 px = 21″ per star).
    const AttitudeError e = attitude_error(s.q, p.frame.q);
    EXPECT_LT(e.cross_boresight_arcsec, 4 * s.sigma_cross_arcsec) << seed;
    EXPECT_LT(std::abs(e.roll_arcsec), 4 * s.sigma_roll_arcsec) << seed;
    // The image centre (the centre column stays in place under the mirror) points where the
    // truth's centre does.
    const Eigen::Vector2d centre((p.cam.width - 1) / 2.0, (p.cam.height - 1) / 2.0);
    EXPECT_LT(angle_between(s.q.conjugate() * s.camera.pixel_to_direction(centre),
                            p.frame.q.conjugate() * p.cam.pixel_to_direction(centre)) *
                  kRadToArcsec,
              4 * s.sigma_cross_arcsec)
        << seed;
    // Every matched point (indices of the given points) is its true star.
    ASSERT_GE(s.matched, 8) << seed;
    for (const StarMatch& m : s.matches) EXPECT_EQ(m.hip, p.frame.hip[m.point]) << seed;

    // Only the mirrored parity: the same answer, at half the bound (one search, not two).
    o.parity = Parity::kMirrored;
    const FrameSolution only = StarIdentifier(db, p.cam, o).lost_in_space(p.mirrored);
    ASSERT_TRUE(only.solved) << seed;
    EXPECT_TRUE(only.mirrored);
    EXPECT_EQ(only.parities_tried, 1);
    EXPECT_DOUBLE_EQ(s.false_match_probability, 2 * only.false_match_probability) << seed;
    EXPECT_LT(only.q.angularDistance(s.q), 1e-9) << seed;
  }
}

TEST(StarIdentifierParity, NormalFrameIsSolvedNormalWithoutAMirroredSearch) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  for (std::uint64_t seed : {31u, 32u, 33u, 34u}) {
    const ParityFrame p = make_parity_frame(db.catalog(), seed, seed == 34u);
    SolveOptions o;
    o.parity = Parity::kAuto;
    const FrameSolution s = StarIdentifier(db, p.cam, o).lost_in_space(p.frame.points);
    ASSERT_TRUE(s.solved) << seed << ": " << s.reason;
    EXPECT_FALSE(s.mirrored);
    EXPECT_EQ(s.parities_tried, 1);  // the mirrored search never ran
    EXPECT_LT(attitude_error(s.q, p.frame.q).cross_boresight_arcsec, 4 * s.sigma_cross_arcsec)
        << seed;
    o.parity = Parity::kNormal;
    const FrameSolution n = StarIdentifier(db, p.cam, o).lost_in_space(p.frame.points);
    ASSERT_TRUE(n.solved);
    // kAuto's bound counts both searches: twice the normal-only one.
    EXPECT_DOUBLE_EQ(s.false_match_probability, 2 * n.false_match_probability) << seed;
    // Forced to the mirrored parity, an ordinary frame gets no answer.
    o.parity = Parity::kMirrored;
    const FrameSolution m = StarIdentifier(db, p.cam, o).lost_in_space(p.frame.points);
    EXPECT_FALSE(m.solved) << seed;
    EXPECT_FALSE(m.mirrored);
    EXPECT_NE(m.reason.find("mirrored: "), std::string::npos) << m.reason;
  }
}

TEST(StarIdentifierParity, NormalParityRefusesAMirroredFrameWithAReason) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  for (std::uint64_t seed : {31u, 32u, 33u}) {
    const ParityFrame p = make_parity_frame(db.catalog(), seed, false);
    const FrameSolution s = StarIdentifier(db, p.cam).lost_in_space(p.mirrored);  // kNormal
    EXPECT_FALSE(s.solved) << seed;
    EXPECT_FALSE(s.mirrored);
    EXPECT_EQ(s.parities_tried, 1);
    EXPECT_FALSE(s.reason.empty());
  }
}

TEST(StarIdentifierParity, FalseStarsOnlyGiveNoAnswerInEitherParity) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  SolveOptions o;
  o.parity = Parity::kAuto;
  StarIdentifier id(db, paper_camera(), o);
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> u(0, 1023);
  // 5 frames × 2 exhausted searches, ≈ 30 ms each in Release (NoAnswerForFalseStarsOnlyOrTooFew
  // has 30 more of the normal parity).
  for (int f = 0; f < 5; ++f) {
    std::vector<StarPoint> pts(40);
    for (auto& p : pts) p.x = u(rng), p.y = u(rng), p.flux = u(rng);
    const FrameSolution s = id.lost_in_space(pts);
    EXPECT_FALSE(s.solved) << f;
    EXPECT_FALSE(s.mirrored) << f;
    EXPECT_EQ(s.parities_tried, 2) << f;
    EXPECT_NE(s.reason.find("normal parity: "), std::string::npos) << s.reason;
    EXPECT_NE(s.reason.find("; mirrored: "), std::string::npos) << s.reason;
  }
}

// A mirrored sequence (the slew of SequenceTracksAndFallsBack, points mirrored): the first
// two frames found mirrored by lost-in-space (the rate is known from the second on), the
// others tracked in the same parity, all against the un-mirrored truth.
TEST(StarIdentifierParity, MirroredSequenceIsTrackedMirrored) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  std::mt19937_64 rng(12);
  const Eigen::Quaterniond q0 = testing::random_attitude(rng);
  const Eigen::Vector3d w = Eigen::Vector3d(0.3, 1, 0.2).normalized() * 0.5 * kDegToRad;
  std::vector<StarPoint> all;
  std::vector<Eigen::Quaterniond> truth;
  for (int f = 0; f < 8; ++f) {
    const Eigen::Quaterniond q = quaternion_from_rotation_vector(-w * f) * q0;
    truth.push_back(q);
    auto frame = testing::synthetic_frame(db.catalog(), cam, q, f, {}, rng);
    for (auto& p : mirror_points_x(frame.points, cam.width)) p.time_s = f, all.push_back(p);
  }
  SolveOptions o;
  o.parity = Parity::kAuto;
  const auto sol = solve_sequence(all, cam, db, o);
  ASSERT_EQ(sol.size(), 8u);
  for (int f = 0; f < 8; ++f) {
    ASSERT_TRUE(sol[f].solved) << f << ": " << sol[f].reason;
    EXPECT_TRUE(sol[f].mirrored) << f;
    EXPECT_LT(attitude_error(sol[f].q, truth[f]).cross_boresight_arcsec,
              4 * sol[f].sigma_cross_arcsec)
        << f;
    EXPECT_EQ(sol[f].mode, f < 2 ? SolveMode::kLostInSpace : SolveMode::kTracking) << f;
  }
}

// Random frames (1 px noise, 2 false stars) as imaged and mirrored, both with kAuto: each
// solved in its own parity with the right attitude, never in the other. A few frames in CI;
// STARTRAIL_PARITY_TRIALS=1000 for the experiment of attitude/README.md ("Parity").
TEST(StarIdentifierParity, RandomFramesAreSolvedInTheirOwnParity) {
  REQUIRE_CATALOG();
  const PatternDatabase& db = database_20deg();
  const CameraModel cam = paper_camera();
  SolveOptions o;
  o.parity = Parity::kAuto;
  StarIdentifier id(db, cam, o);
  const char* env = std::getenv("STARTRAIL_PARITY_TRIALS");
  const int trials = env ? std::max(3, std::atoi(env)) : 3;
  std::mt19937_64 rng(41);
  int eligible = 0, solved[2] = {0, 0}, wrong_parity[2] = {0, 0}, wrong = 0;
  double ms[2] = {0, 0};
  std::vector<double> ratio[2];  // cross-boresight error / σ
  for (int f = 0; f < trials; ++f) {
    const auto frame =
        testing::synthetic_frame(db.catalog(), cam, testing::random_attitude(rng), f, {}, rng);
    if (frame.detectable >= 4) ++eligible;
    for (int mirrored = 0; mirrored < 2; ++mirrored) {
      const FrameSolution s =
          id.lost_in_space(mirrored ? mirror_points_x(frame.points, cam.width) : frame.points);
      ms[mirrored] += s.time_ms;
      if (!s.solved) continue;
      if (s.mirrored != (mirrored == 1)) {
        ++wrong_parity[mirrored];
        continue;
      }
      const AttitudeError e = attitude_error(s.q, frame.q);
      if (e.total_arcsec > 600) {
        ++wrong;
        continue;
      }
      if (frame.detectable >= 4) ++solved[mirrored];
      ratio[mirrored].push_back(e.cross_boresight_arcsec / s.sigma_cross_arcsec);
    }
  }
  for (int m = 0; m < 2; ++m) {
    // RMS of error / σ (≈ 1 when the covariance is right) and the mean's SD over frames.
    const double n = static_cast<double>(ratio[m].size());
    double mean = 0, ms2 = 0;
    for (double r : ratio[m]) mean += r / n, ms2 += r * r / n;
    std::printf(
        "%s: %d of %d eligible solved, %d in the other parity, RMS error / sigma %.3f "
        "(mean %.2f, SD %.2f), %.1f ms per frame\n",
        m ? "mirrored" : "normal", solved[m], eligible, wrong_parity[m], std::sqrt(ms2), mean,
        std::sqrt(std::max(0.0, ms2 - mean * mean)), ms[m] / trials);
    EXPECT_EQ(wrong_parity[m], 0);
    EXPECT_GE(solved[m], 0.99 * eligible);
  }
  EXPECT_EQ(wrong, 0);
}

TEST(StarIdentifierParity, ParityNamesRoundTripAndMirrorIsItsOwnInverse) {
  for (Parity p : {Parity::kNormal, Parity::kMirrored, Parity::kAuto})
    EXPECT_EQ(parse_parity(to_string(p)), p);
  EXPECT_THROW(parse_parity("flipped"), Error);
  std::vector<StarPoint> pts(2);
  pts[0].x = 0, pts[0].y = 7, pts[1].x = 100.25, pts[1].y = 3;
  const auto m = mirror_points_x(pts, 1024);
  EXPECT_DOUBLE_EQ(m[0].x, 1023);
  EXPECT_DOUBLE_EQ(m[1].x, 922.75);
  EXPECT_DOUBLE_EQ(m[1].y, 3);
  EXPECT_DOUBLE_EQ(mirror_points_x(m, 1024)[1].x, 100.25);
}

TEST(Pointing, RollConventionOnTheImage) {
  CameraModel cam;
  const double ra = 80, dec = 20, roll = 30;
  Eigen::Quaterniond q = attitude_from_pointing(ra, dec, roll);
  auto offset = [&](double dra, double ddec) {
    Eigen::Vector2d p = *cam.project_to_pixel(q * radec_to_unit(ra + dra, dec + ddec));
    return Eigen::Vector2d(p.x() - cam.principal_x(), p.y() - cam.principal_y()).normalized();
  };
  const double r = roll * kDegToRad;
  EXPECT_LT((offset(0, 0.5) - Eigen::Vector2d(-std::sin(r), -std::cos(r))).norm(), 1e-3);
  Eigen::Quaterniond q0 = attitude_from_pointing(ra, dec, 0);
  Eigen::Vector2d east = (*cam.project_to_pixel(q0 * radec_to_unit(ra + 0.5, dec)) -
                          Eigen::Vector2d(cam.principal_x(), cam.principal_y()))
                             .normalized();
  EXPECT_LT((east - Eigen::Vector2d(-1, 0)).norm(), 1e-2);
}

TEST(Pointing, RoundTripsAttitudeFromPointing) {
  for (double ra : {0.0, 45.0, 200.0})
    for (double dec : {-60.0, 0.0, 30.0})
      for (double roll : {-170.0, 0.0, 10.0, 95.0}) {
        double r, d, l;
        pointing_from_attitude(attitude_from_pointing(ra, dec, roll), r, d, l);
        EXPECT_NEAR(r, ra, 1e-9);
        EXPECT_NEAR(d, dec, 1e-9);
        EXPECT_NEAR(l, roll, 1e-9);
      }
}

}  // namespace
}  // namespace startrail
