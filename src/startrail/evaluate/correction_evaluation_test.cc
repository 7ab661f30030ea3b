// Before/after statistics of corrected points, against hand-checked numbers and the paper's
// own Table 2.
#include "startrail/evaluate/correction_evaluation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {
namespace {

TEST(CorrectionEvaluation, PapersTable2FromItsDistances) {
  // Sensors 2018, 18, 4259, Table 2: per-star error distances before and after, px.
  const ErrorSummary b = summarize_distances({0.0808, 1.6426, 0.6999, 0.9581, 1.5605, 1.8992});
  const ErrorSummary a = summarize_distances({0.4054, 0.5166, 0.2601, 0.6546, 0.4388, 0.8866});
  // The paper's "mean square error of the errors": 0.4709 → 0.0479 (sample variance).
  EXPECT_NEAR(b.paper_metric_px2, 0.4709, 5e-5);
  EXPECT_NEAR(a.paper_metric_px2, 0.0479, 5e-5);
  // The plain statistics (METHOD.md): RMS 1.301 → 0.564, mean 1.140 → 0.527, MSE 1.692 → 0.318.
  EXPECT_NEAR(b.rms_px, 1.301, 5e-4);
  EXPECT_NEAR(a.rms_px, 0.564, 5e-4);
  EXPECT_NEAR(b.mean_px, 1.140, 5e-4);
  EXPECT_NEAR(a.mean_px, 0.527, 5e-4);
  EXPECT_NEAR(b.mse_px2, 1.692, 5e-4);
  EXPECT_NEAR(a.mse_px2, 0.318, 5e-4);
  EXPECT_TRUE(std::isnan(summarize_distances({1.0}).paper_metric_px2));
  EXPECT_THROW(summarize_distances({1.0, NAN}), Error);
}

TEST(CorrectionEvaluation, AlongAndAcrossTrackComponents) {
  // Motion along (0.6, 0.8); error (1, 0): along 0.6, across −0.8.
  const ErrorSummary s = summarize_errors({{1.0, 0.0, 0.6, 0.8}, {-1.0, 0.0, 0.6, 0.8}});
  EXPECT_NEAR(s.rms_along_px, 0.6, 1e-12);
  EXPECT_NEAR(s.rms_across_px, 0.8, 1e-12);
  EXPECT_NEAR(s.rms_px, 1.0, 1e-12);
  EXPECT_NEAR(s.mean_dx_px, 0.0, 1e-12);
  EXPECT_THROW(summarize_errors({{1.0, 0.0, 2.0, 0.0}}), Error);
}

TruthStar truth_at(long long hip, int frame, double x, double y) {
  TruthStar t;
  t.hip = hip;
  t.frame = frame;
  t.x_mid = t.x_avg = x;
  t.y_mid = t.y_avg = y;
  return t;
}

CorrectedPoint point(int frame, double x, double y, double xc, double yc, CorrectionStatus st) {
  CorrectedPoint p;
  p.trajectory = 1;
  p.point.frame = frame;
  p.point.x = x;
  p.point.y = y;
  p.x_corr = xc;
  p.y_corr = yc;
  p.status = st;
  return p;
}

TEST(CorrectionEvaluation, PerStatusBeforeAndAfterAgainstTheTruth) {
  // One star moving +x at 1 px/frame; a false point far away in frame 1.
  std::vector<TruthStar> truth;
  for (int f = 0; f < 4; ++f) truth.push_back(truth_at(7, f, 100.0 + f, 50.0));
  const std::vector<CorrectedPoint> pts = {
      point(0, 100.0, 50.4, 100.0, 50.1, CorrectionStatus::kCorrected),    // across 0.4 → 0.1
      point(1, 101.3, 50.0, 101.3, 50.0, CorrectionStatus::kNoCandidate),  // along 0.3 kept
      point(2, 102.0, 49.7, 102.0, 49.9, CorrectionStatus::kCorrected),    // across 0.3 → 0.1
      point(3, 103.0, 50.0, 103.2, 50.0, CorrectionStatus::kCorrected),    // 0 → along 0.2
      point(1, 300.0, 300.0, 300.0, 300.0, CorrectionStatus::kNotFitted),  // no star: unmatched
  };
  const CorrectionEvaluation e = evaluate_correction(pts, truth);
  EXPECT_EQ(e.points, 5u);
  EXPECT_EQ(e.matched, 4u);
  EXPECT_EQ(e.unmatched, 1u);
  EXPECT_NEAR(e.fraction_corrected(), 3.0 / 5.0, 1e-12);
  const CorrectionGroup* c = e.group("corrected");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->points, 3u);
  EXPECT_NEAR(c->before.rms_px, std::sqrt((0.16 + 0.09 + 0) / 3), 1e-9);
  EXPECT_NEAR(c->after.rms_px, std::sqrt((0.01 + 0.01 + 0.04) / 3), 1e-9);
  EXPECT_NEAR(c->before.rms_along_px, 0.0, 1e-9);
  EXPECT_NEAR(c->before.rms_across_px, c->before.rms_px, 1e-9);
  EXPECT_NEAR(c->after.rms_along_px, std::sqrt(0.04 / 3), 1e-9);
  const CorrectionGroup* n = e.group("no_candidate");
  ASSERT_NE(n, nullptr);
  EXPECT_NEAR(n->before.rms_along_px, 0.3, 1e-9);
  EXPECT_NEAR(n->after.rms_px, 0.3, 1e-9);
  ASSERT_NE(e.group("not_fitted"), nullptr);
  EXPECT_EQ(e.group("not_fitted")->before.n, 0u);  // its only point is unmatched
  EXPECT_EQ(e.group("all")->before.n, 4u);
  EXPECT_NE(e.to_text().find("corrected"), std::string::npos);
  EXPECT_EQ(e.to_json()["groups"]["corrected"]["before"]["n"], 3);
}

}  // namespace
}  // namespace startrail
