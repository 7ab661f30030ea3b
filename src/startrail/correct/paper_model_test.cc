// The paper's published real-data model (Appendix A53–A54) evaluated on its published
// trajectory coefficients (A1–A52): does it reproduce? (src/startrail/correct/README.md)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "startrail/correct/conic.h"
#include "startrail/correct/ellipsoid_model.h"

namespace startrail {
namespace {

// A1–A26: x = a y² + b y + c.
constexpr double kXofY[26][3] = {
    {6.064125277003e-4, 1.6689667394e-1, 796.3594906760},
    {5.603967862245e-4, 1.5129755955e-1, 777.4138421293},
    {6.942292495556e-4, 3.8773941718e-2, 782.2673326060},
    {6.9866696267418e-4, 7.3468440479e-2, 636.9685887266},
    {6.92550589668876e-4, -1.108955567e-1, 675.5242865971},
    {5.32516700176634e-4, 9.79781524e-2, 598.1488366720},
    {5.26405122100068e-4, 7.032782218e-2, 567.6751982558},
    {4.94957822979376e-4, 7.706918615e-2, 522.9766827270},
    {4.54097927642127e-4, 9.896728706e-2, 460.0217822490},
    {5.15730007995388e-4, 2.69593363783739e-3, 486.5398225760},
    {6.53122667389336e-4, -2.50385151027044e-1, 572.6263772800},
    {5.85490588013185e-4, -1.42415989149641e-1, 505.8106528400},
    {4.74126270204956e-4, 3.83482088667469e-2, 392.2837162508},
    {4.71203052395599e-4, -3.31811303106649e-2, 354.4012201753},
    {3.79915059769796e-4, 8.98617759975948e-2, 244.3665492481},
    {3.24462995469601e-4, 1.52415000053149e-1, 218.4113406868},
    {5.55508684171826e-4, -2.41104822702083e-1, 358.3023588778},
    {4.64037170393650e-4, -1.48369917015442e-1, 208.5281832245},
    {3.33949002276114e-4, 9.38688532562692e-2, 95.7945289242},
    {3.15382117297735e-4, 1.13261214115208e-1, 56.4667047992},
    {3.49587932089585e-4, 3.76491335780276e-3, 8.7743658633},
    {3.41376891070825e-4, 2.62880465034960e-2, -56.0527664244},
    {3.47137228707709e-4, -2.81198687797805e-2, -49.2361978412},
    {3.44292642962884e-4, -1.95088525902766e-2, -149.6236465132},
    {8.19803700326146e-4, -2.48594132359937e-1, 794.5774447065},
    {3.75154707466548e-4, -1.52832756066449e-1, -138.7228401308},
};
// A27–A52: y = a' x² + b' x + c'.
constexpr double kYofX[26][3] = {
    {-8.4500892281e-3, 16.94088086027, -8104.997895661},
    {-6.393867991146e-3, 13.43513064487, -6553.51591621},
    {-4.549512564531e-3, 10.01200304615, -4939.881501419},
    {-4.518244577148e-3, 8.952093236062, -3787.984622645},
    {-2.402507498491e-3, 5.610200779061, -2443.306507477},
    {-6.010233278600e-3, 10.81873853981, -4274.291994271},
    {-3.614497708002e-3, 7.073360866266, -2742.174871950},
    {-4.237069994487e-3, 7.706747363717, -2785.062200705},
    {-6.170966371196e-3, 9.576347661311, -3056.347455449},
    {-1.116740793190e-3, 3.066114266387, -960.5426709476},
    {-2.010675564919e-3, 4.401470832127, -1422.943998352},
    {-1.906314455616e-3, 4.171902190955, -1275.861001848},
    {-3.181035477800e-3, 5.601531485740, -1586.192408171},
    {-2.524957329257e-3, 4.507537314563, -1033.583612067},
    {-4.886967737468e-3, 6.244881334510, -1175.412397577},
    {-1.170515468933e-2, 9.873356558673, -1585.748185160},
    {-1.669077240334e-3, 3.310608186704, -472.8322687479},
    {-1.796822656313e-3, 3.093110472883, -128.5098829008},
    {-4.613783247914e-3, 4.820927360987, -358.8531962554},
    {-5.789077643825e-3, 4.845118755650, -210.6715800810},
    {-2.482603076529e-3, 3.016689538945, 229.2187895223},
    {-2.581428566220e-3, 2.762645788154, 383.7869915917},
    {-2.060238721019e-3, 2.530532601516, 465.5466135950},
    {-1.850361178625e-3, 2.093337244263, 689.6723894220},
    {-3.355245643787e-3, 7.611874637896, -3591.097656766},
    {-2.237616175281e-3, 2.035706833294, 845.4270033110},
};
// A53–A54: κ = k x̄² + m ȳ² + n x̄ȳ + p x̄ + q ȳ + l for κ = a, b, c, a', b', c'.
constexpr std::array<std::array<double, 6>, 6> kSurfaces{{
    {3.055e-10, -7.183e-11, 2.223e-10, 1.069e-7, 1.097e-7, 2.965e-4},
    {5.749e-9, -2.552e-7, -7.113e-7, 1.209e-4, 1.588e-5, 9.857e-2},
    {-4.636e-5, 3.324e-5, 4.137e-5, 1.023, -0.247, 9.633},
    {-5.034e-9, -1.285e-8, -5.001e-11, 4.153e-6, 1.839e-5, -8.775e-3},
    {8.300e-6, 1.222e-5, -1.277e-5, 4.970e-3, -1.503e-2, 6.963},
    {-5.794e-3, -3.412e-3, 8.521e-3, -4.190, 3.772, -469.338},
}};

// Distance from (x0, y0) to the curve x = a y² + b y + c (dense search within ±60 px of y0, 0.02 px
// steps).
double distance_to_x_of_y(const double* X, double x0, double y0) {
  double best = 1e300;
  for (double y = y0 - 60; y <= y0 + 60; y += 0.02) {
    const double x = (X[0] * y + X[1]) * y + X[2];
    best = std::min(best, std::hypot(x - x0, y - y0));
  }
  return best;
}

// In-image points where the two published fits of trajectory j meet, sorted by y: where both
// fits agree, i.e. on the trajectory.
std::vector<Vec2> fits_meet(int j) {
  const auto& X = kXofY[j];
  const auto& Y = kYofX[j];
  const Conic cx{0, 0, X[0], -1, X[1], X[2]};  // a y² + b y + c − x = 0
  const Conic cy{Y[0], 0, 0, Y[1], -1, Y[2]};  // a' x² + b' x + c' − y = 0
  const ConicIntersection r = intersect_conics(cx, cy, ConicFrame{511.5, 511.5, 512});
  std::vector<Vec2> in;
  for (int k = 0; k < r.count; ++k) {
    const Vec2 p = r.points[static_cast<std::size_t>(k)];
    if (p.x >= 0 && p.y >= 0 && p.x <= 1023 && p.y <= 1023) in.push_back(p);
  }
  std::sort(in.begin(), in.end(), [](const Vec2& a, const Vec2& b) { return a.y < b.y; });
  return in;
}

TrajectoryCoefficients kappa_of(int j) {
  return {kXofY[j][0], kXofY[j][1], kXofY[j][2], kYofX[j][0], kYofX[j][1], kYofX[j][2]};
}

// What reproduces and what does not, recorded as counts (README.md quotes them). The inputs
// are the published numbers, so the results are fixed; a change means the code changed.
TEST(PaperModel, PublishedRealDataModelOnPublishedTrajectories) {
  const EllipsoidModel m = EllipsoidModel::from_surfaces(kSurfaces, 1024, 1024);
  int located = 0, with_intersections = 0, middle_corrected = 0, arcs_with_candidates = 0;
  int arc_points = 0, arc_corrected = 0, a_within_20 = 0, c_within_10px = 0;
  double shift_sum = 0, off_sum = 0;
  for (int j = 0; j < 26; ++j) {
    const std::vector<Vec2> meet = fits_meet(j);
    ASSERT_FALSE(meet.empty()) << "trajectory " << j + 1;
    located += meet.size() == 3;
    const TrajectoryCoefficients kappa = kappa_of(j);
    // Level-set intersections anywhere in the image (ε = the whole image).
    with_intersections += m.correct_point(511.5, 511.5, kappa, 512).candidates > 0;
    // The trajectory's middle (middle meeting point of its two fits) with the paper's ε.
    const Vec2 mid = meet[meet.size() / 2];
    middle_corrected +=
        m.correct_point(mid.x, mid.y, kappa, 15).status == CorrectionStatus::kCorrected;
    // The model's coefficients there against the published ones.
    const TrajectoryCoefficients pred = m.predict(mid.x, mid.y);
    a_within_20 += std::abs(pred[0] - kappa[0]) <= 0.2 * std::abs(kappa[0]);
    c_within_10px += std::abs(pred[2] - kappa[2]) <= 10;
    // Every 2 px along the arc between the outer meeting points, ε = 15 px.
    int here = 0;
    for (double y = meet.front().y; y <= meet.back().y; y += 2) {
      const double x = (kXofY[j][0] * y + kXofY[j][1]) * y + kXofY[j][2];
      const PointCorrection c = m.correct_point(x, y, kappa, 15);
      ++arc_points;
      if (c.status != CorrectionStatus::kCorrected) continue;
      ++here;
      shift_sum += std::hypot(c.x - x, c.y - y);
      off_sum += distance_to_x_of_y(kXofY[j], c.x, c.y);
    }
    arc_corrected += here;
    arcs_with_candidates += here > 0;
  }
  const double mean_shift = shift_sum / arc_corrected, mean_off = off_sum / arc_corrected;
  std::printf(
      "published model: fits located (3 meeting points) %d/26; level sets meet in the image "
      "for %d/26; middle points corrected (eps 15 px) %d/26; arcs with a candidate %d/26, arc "
      "points corrected %d/%d, mean shift %.2f px, corrected points %.2f px off the x(y) "
      "curve on average; model a within 20 %% at the middle: %d/26, c within 10 px: %d/26\n",
      located, with_intersections, middle_corrected, arcs_with_candidates, arc_corrected,
      arc_points, mean_shift, mean_off, a_within_20, c_within_10px);
  EXPECT_EQ(located, 24);             // trajectories 4 and 25: the fits meet once in the image
  EXPECT_EQ(with_intersections, 25);  // trajectory 16: no level-set intersection in the image
  EXPECT_EQ(middle_corrected, 0);     // not one trajectory middle gets a candidate
  EXPECT_EQ(arcs_with_candidates, 19);
  EXPECT_NEAR(static_cast<double>(arc_corrected) / arc_points, 0.12, 0.02);
  EXPECT_GT(mean_shift, 5);     // candidates are far from the point ...
  EXPECT_GT(mean_off, 2);       // ... and off the trajectory
  EXPECT_GE(a_within_20, 20);   // the a surface roughly matches the published a ...
  EXPECT_LE(c_within_10px, 3);  // ... the c surface does not (1 of 26 within 10 px)
}

// The simulation model (Eq. 5–6) cannot belong to the simulation's trajectories (Eq. 3–4):
// its a' surface has the constant −3.5370, so f_a' ≈ −3.53 over the whole image while every
// published a' is between −8.1e-4 and −7.4e-5: the level set f_a' = a' misses the image.
TEST(PaperModel, SimulationModelEq6DoesNotMatchEq4) {
  const double a_prime[6] = {-7.10384860e-4, -7.71334248e-4, -8.05331580e-4,
                             -6.81424112e-4, -7.35369538e-5, -6.46955865e-4};
  double lo = 1e300, hi = -1e300;
  for (double x = 0; x <= 1023; x += 31)
    for (double y = 0; y <= 1023; y += 31) {
      const double v = 1.3153e-9 * x * x + 4.6631e-9 * y * y + 5.4640e-9 * x * y - 1.5831e-6 * x -
                       2.9625e-6 * y - 3.5370;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  EXPECT_LT(hi, -3.5);
  for (double a : a_prime) EXPECT_GT(a, hi + 3);
  EXPECT_GT(lo, -3.6);
}

}  // namespace
}  // namespace startrail
