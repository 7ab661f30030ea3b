#include "startrail/attitude/star_identifier.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

#include "startrail/attitude/focal_attitude.h"
#include "startrail/attitude/match_screening.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

using Clock = std::chrono::steady_clock;
// Points sorted after all others (prepare): their centroids are unlikely a star's.
constexpr std::uint32_t kLateFlags = kFlagBlended | kFlagEdge | kFlagRoughBackground;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// log of the binomial upper tail P(X ≥ m), X ~ Binomial(n, p).
double binomial_tail(int n, int m, double p) {
  if (m <= 0) return 1.0;
  if (m > n) return 0.0;
  if (p <= 0) return 0.0;
  if (p >= 1) return 1.0;
  double sum = 0;
  const double lp = std::log(p), lq = std::log1p(-p);
  for (int k = m; k <= n; ++k) {
    const double lt = std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0) +
                      k * lp + (n - k) * lq;
    sum += std::exp(lt);
  }
  return std::min(1.0, sum);
}

// Sensor-frame direction of a pixel with the focal length replaced.
Eigen::Vector3d direction_at_focal(const CameraModel& cam, double focal_px, double x, double y) {
  CameraModel c = cam;
  c.focal_length_mm = focal_px * cam.pixel_pitch_mm;
  return c.pixel_to_direction({x, y});
}

const std::array<std::array<int, 4>, 24>& permutations() {
  static const auto perms = [] {
    std::array<std::array<int, 4>, 24> out{};
    std::array<int, 4> p = {0, 1, 2, 3};
    int k = 0;
    do out[k++] = p;
    while (std::next_permutation(p.begin(), p.end()));
    return out;
  }();
  return perms;
}

Eigen::Vector3d aberrate_first_order_local(const Eigen::Vector3d& p,
                                           const Eigen::Vector3d& v_km_s) {
  const Eigen::Vector3d V = v_km_s / 299792.458;
  return (p + V - p.dot(V) * p).normalized();
}

}  // namespace

const char* to_string(SolveMode mode) {
  switch (mode) {
    case SolveMode::kLostInSpace:
      return "lost_in_space";
    case SolveMode::kTracking:
      return "tracking";
    default:
      return "none";
  }
}

const char* to_string(Parity parity) {
  switch (parity) {
    case Parity::kMirrored:
      return "mirrored";
    case Parity::kAuto:
      return "auto";
    default:
      return "normal";
  }
}

Parity parse_parity(const std::string& text) {
  if (text == "normal") return Parity::kNormal;
  if (text == "mirrored") return Parity::kMirrored;
  if (text == "auto") return Parity::kAuto;
  throw Error(fmt::format("parity '{}': expected normal, mirrored or auto", text));
}

std::vector<StarPoint> mirror_points_x(const std::vector<StarPoint>& points, int width) {
  std::vector<StarPoint> out = points;
  for (StarPoint& p : out) p.x = (width - 1) - p.x;
  return out;
}

struct StarIdentifier::Prepared {
  std::vector<std::size_t> index;     // original point index, brightest first
  std::vector<Eigen::Vector2d> px;    // pixel positions, same order
  std::vector<double> sigma_px;       // centroid σ per point
  std::vector<std::uint32_t> flags;   // StarPoint::flags per point
  std::vector<double> unresolved_px;  // step 7 (a) radius per point, pixels (0 = off)
  double time_s = 0;
  int frame = 0;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  bool aberrate = false;
};

StarIdentifier::StarIdentifier(const PatternDatabase& database, CameraModel camera,
                               SolveOptions options)
    : db_(&database), camera_(camera), options_(std::move(options)) {
  camera_.validate();
  if (!(options_.fov_tolerance >= 0 && options_.fov_tolerance < 0.5))
    throw Error("solve: field-of-view tolerance must be in [0, 0.5)");
  if (options_.pattern_checking_stars < 4) throw Error("solve: pattern stars must be >= 4");
  if (!(options_.false_match_threshold > 0 && options_.false_match_threshold < 1))
    throw Error("solve: false-match threshold must be in (0, 1)");
  if (!(options_.unresolved_radius_px >= 0) || !std::isfinite(options_.unresolved_radius_px) ||
      !(options_.unresolved_aperture_factor >= 0) ||
      !std::isfinite(options_.unresolved_aperture_factor))
    throw Error("solve: the unresolved radius and aperture factor must be finite and >= 0");
  if (!(options_.reject_sigma >= 0) || !std::isfinite(options_.reject_sigma))
    throw Error("solve: the outlier threshold (reject sigma) must be finite and >= 0");
  if (database.levels().empty()) throw Error("solve: the pattern database is empty");
  // Cached up to 64 px (a component of 3,200 pixels), searched beyond.
  neighbours_ =
      std::make_shared<const CatalogNeighbours>(database.catalog(), 64 / camera_.focal_px());
  const double fov = camera_.fov_x_deg();
  const auto& o = database.options();
  if (fov < o.fov_min_deg / 1.5 || fov > o.fov_max_deg * 1.5)
    throw Error(fmt::format(
        "solve: the camera's field of view ({:.2f} deg) is outside the database's range "
        "[{:.2f}, {:.2f}] deg; build one with `startrail database --fov-deg {:.2f}`",
        fov, o.fov_min_deg, o.fov_max_deg, fov));
}

StarIdentifier::Prepared StarIdentifier::prepare(const std::vector<StarPoint>& points,
                                                 FrameSolution& out) const {
  Prepared p;
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& s = points[i];
    if (!std::isfinite(s.x) || !std::isfinite(s.y))
      throw Error(fmt::format("frame {}: point {} has a non-finite position", s.frame, i));
    if (!camera_.in_image({s.x, s.y}, -0.5)) continue;  // outside the picture: not a star
    order.push_back(i);
  }
  // Brightest first, but points whose centroid is unlikely a star's after all others:
  // blended (two maxima: a pair, or a lit structure's edge), touching the border (cut off),
  // on a rough background (a lit foreground). In a frame with a bright foreground these are
  // the brightest points by far (data/real Alt60 with lit buildings: 268 of 331 points, all
  // brighter than every star); first, they would take every pattern place and, by the
  // thinning, push out the stars near them, and fill the verification's brightest points.
  auto late = [&](std::size_t i) { return (points[i].flags & kLateFlags) != 0; };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (late(a) != late(b)) return late(b);
    return points[a].flux > points[b].flux;
  });
  for (std::size_t i : order) {
    p.index.push_back(i);
    p.px.emplace_back(points[i].x, points[i].y);
    p.sigma_px.push_back(points[i].sigma_xy > 0 ? points[i].sigma_xy : options_.default_sigma_px);
    p.flags.push_back(points[i].flags);
    const double aperture = std::sqrt(std::max(0, points[i].pixels) / kPi);
    p.unresolved_px.push_back(options_.unresolved_radius_px > 0
                                  ? std::max(options_.unresolved_radius_px,
                                             options_.unresolved_aperture_factor * aperture)
                                  : 0.0);
  }
  if (!points.empty()) {
    p.frame = points.front().frame;
    p.time_s = points.front().time_s;
  }
  out.frame = p.frame;
  out.time_s = p.time_s;
  out.points = static_cast<int>(p.index.size());
  if (options_.observer_velocity_km_s) {
    p.velocity = options_.observer_velocity_km_s(p.time_s);
    p.aberrate = p.velocity.squaredNorm() > 0;
  }
  return p;
}

namespace {

// Catalog stars projected into the image at an attitude, brightest first.
struct Projected {
  std::vector<std::uint32_t> star;
  std::vector<Eigen::Vector2d> px;
};

void project_catalog(const PatternDatabase& db, const CameraModel& cam, const Eigen::Quaterniond& q,
                     std::size_t max_stars, Projected& out, std::vector<std::size_t>& scratch) {
  out.star.clear();
  out.px.clear();
  const Eigen::Vector3d boresight = q.conjugate() * Eigen::Vector3d::UnitZ();
  db.catalog().cone_search(boresight, cam.fov_radius_deg() * kDegToRad * 1.02,
                           db.options().max_vmag, scratch);
  const Eigen::Matrix3d R = q.toRotationMatrix();
  for (std::size_t i : scratch) {
    const Eigen::Vector3d v = R * db.catalog()[i].unit;
    if (v.z() <= 0) continue;
    auto pix = cam.project_to_pixel(v);
    if (!pix || !cam.in_image(*pix)) continue;
    out.star.push_back(static_cast<std::uint32_t>(i));
    out.px.push_back(*pix);
    if (out.star.size() >= max_stars) break;
  }
}

// One-to-one nearest matches of points (skipping `skip` flags) to projected stars within r:
// points in brightness order take their nearest free star. Projected stars are bucketed in a
// grid of cells ≥ r, so each point looks at its 3 × 3 neighbouring cells only.
int match_points(const std::vector<Eigen::Vector2d>& pts, const std::vector<char>* skip,
                 const Projected& proj, double radius, std::vector<int>& match_of_point,
                 std::vector<char>& star_taken) {
  const double r2 = radius * radius;
  match_of_point.assign(pts.size(), -1);
  star_taken.assign(proj.px.size(), 0);
  if (proj.px.empty()) return 0;
  double x0 = proj.px[0].x(), y0 = proj.px[0].y(), x1 = x0, y1 = y0;
  for (const auto& p : proj.px) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  const double cell = std::max(radius, 32.0);  // ≤ 32² cells for a 1024² image
  const int nx = std::min(512, static_cast<int>((x1 - x0) / cell) + 1);
  const int ny = std::min(512, static_cast<int>((y1 - y0) / cell) + 1);
  const double sx = nx / std::max(x1 - x0 + 1e-9, 1e-9) * (1 - 1e-12);
  const double sy = ny / std::max(y1 - y0 + 1e-9, 1e-9) * (1 - 1e-12);
  // Cell size may exceed `cell` when clamped at 512; the neighbourhood reach is in cells.
  const int reach_x = static_cast<int>(std::ceil(radius * sx)),
            reach_y = static_cast<int>(std::ceil(radius * sy));
  thread_local std::vector<int> head, next;
  head.assign(static_cast<std::size_t>(nx) * ny, -1);
  next.assign(proj.px.size(), -1);
  auto cx_of = [&](double x) { return std::clamp(static_cast<int>((x - x0) * sx), 0, nx - 1); };
  auto cy_of = [&](double y) { return std::clamp(static_cast<int>((y - y0) * sy), 0, ny - 1); };
  for (std::size_t j = 0; j < proj.px.size(); ++j) {
    const std::size_t c =
        static_cast<std::size_t>(cy_of(proj.px[j].y())) * nx + cx_of(proj.px[j].x());
    next[j] = head[c];
    head[c] = static_cast<int>(j);
  }
  int m = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (skip && (*skip)[i]) continue;
    const Eigen::Vector2d& p = pts[i];
    if (p.x() < x0 - radius || p.x() > x1 + radius || p.y() < y0 - radius || p.y() > y1 + radius)
      continue;
    const int ci = cx_of(p.x()), cj = cy_of(p.y());
    int best = -1;
    double bd = r2;
    for (int v = std::max(0, cj - reach_y); v <= std::min(ny - 1, cj + reach_y); ++v)
      for (int u = std::max(0, ci - reach_x); u <= std::min(nx - 1, ci + reach_x); ++u)
        for (int j = head[static_cast<std::size_t>(v) * nx + u]; j >= 0; j = next[j]) {
          if (star_taken[j]) continue;
          const double d = (proj.px[j] - p).squaredNorm();
          if (d <= bd) bd = d, best = j;
        }
    if (best >= 0) {
      star_taken[best] = 1;
      match_of_point[i] = best;
      ++m;
    }
  }
  return m;
}

// Step 7 (a), (b): the matched points (match[i] ≥ 0) with a database neighbour within their
// unresolved radius or an excluded flag are unmatched (−1), unless fewer than `min_keep`
// stars would remain (then none is).
struct Screening {
  int unresolved = 0, flagged = 0, outliers = 0;
};
Screening screen_matches(const CatalogNeighbours& neighbours,
                         const std::vector<double>& unresolved_px,
                         const std::vector<std::uint32_t>& flags, std::uint32_t excluded_flags,
                         const Projected& proj, double focal_px, int min_keep,
                         std::vector<int>& match, std::vector<std::size_t>& scratch) {
  Screening sc;
  thread_local std::vector<char> drop;
  drop.assign(match.size(), 0);
  int kept = 0;
  for (std::size_t i = 0; i < match.size(); ++i) {
    if (match[i] < 0) continue;
    if (flags[i] & excluded_flags) {
      drop[i] = 1;
      ++sc.flagged;
    } else if (unresolved_px[i] > 0 &&
               neighbours.within(proj.star[static_cast<std::size_t>(match[i])],
                                 unresolved_px[i] / focal_px, scratch)) {
      drop[i] = 1;
      ++sc.unresolved;
    } else {
      ++kept;
    }
  }
  if (kept < min_keep) return {};
  for (std::size_t i = 0; i < match.size(); ++i)
    if (drop[i]) match[i] = -1;
  return sc;
}

// Step 7 (c) on the pairs of the matched points (in point order): the rejected points are
// unmatched and their pairs removed; returns the estimate of the rest.
AttitudeEstimate reject_matched_outliers(const SolveOptions& o, std::vector<int>& match,
                                         std::vector<DirectionPair>& pairs, Screening& sc) {
  OutlierRejectionOptions ro;
  ro.k_sigma = o.reject_sigma;
  ro.min_keep = static_cast<std::size_t>(std::max(3, o.min_matches));
  ro.robust_scale = o.reject_robust_scale;
  OutlierRejection r = reject_outliers(pairs, ro);
  sc.outliers += r.count;
  if (r.count == 0) return r.estimate;
  std::size_t k = 0, kept = 0;
  for (int& m : match) {
    if (m < 0) continue;
    if (r.rejected[k])
      m = -1;
    else
      pairs[kept++] = pairs[k];
    ++k;
  }
  pairs.resize(kept);
  return r.estimate;
}

}  // namespace

bool StarIdentifier::refine(const Prepared& pts, Eigen::Quaterniond q, double focal_px,
                            double radius_px, int iterations, FrameSolution& out) const {
  CameraModel cam = camera_;
  Projected proj;
  std::vector<std::size_t> scratch;
  std::vector<int> match;
  std::vector<char> taken;
  std::vector<DirectionPair> pairs;
  double radius = radius_px;
  // The matched points' direction pairs with the camera as it is (cam, focal_px).
  auto build_pairs = [&] {
    pairs.clear();
    for (std::size_t i = 0; i < pts.px.size(); ++i) {
      if (match[i] < 0) continue;
      DirectionPair d;
      d.sensor = cam.pixel_to_direction(pts.px[i]);
      Eigen::Vector3d r = db_->catalog()[proj.star[match[i]]].unit;
      d.inertial = pts.aberrate ? aberrate_first_order_local(r, pts.velocity) : r;
      d.sigma_rad = pts.sigma_px[i] / focal_px;
      pairs.push_back(d);
    }
  };
  AttitudeEstimate est;
  Screening screening;
  double rms_px = 0;
  bool focal_fitted = false;
  const int min_keep = std::max(3, options_.min_matches);
  for (int iter = 0; iter < iterations; ++iter) {
    cam.focal_length_mm = focal_px * camera_.pixel_pitch_mm;
    project_catalog(*db_, cam, q, 100000, proj, scratch);
    const int m = match_points(pts.px, nullptr, proj, radius, match, taken);
    if (m < min_keep) {
      out.reason =
          fmt::format("only {} stars matched after refinement (need {})", m, options_.min_matches);
      return false;
    }
    screening = screen_matches(*neighbours_, pts.unresolved_px, pts.flags, options_.excluded_flags,
                               proj, focal_px, min_keep, match, scratch);
    build_pairs();
    // Outliers out before the focal length is fitted (a wrong match within the first, wide
    // radius would pull it, and every residual with it).
    est = reject_matched_outliers(options_, match, pairs, screening);
    if (!est.valid) {
      out.reason = "degenerate star geometry (matched stars nearly collinear)";
      return false;
    }
    q = est.q;
    double ss = 0;
    const double cx = cam.principal_x(), cy = cam.principal_y();
    for (std::size_t i = 0, k = 0; i < pts.px.size(); ++i) {
      if (match[i] < 0) continue;
      const Eigen::Vector3d v = q * pairs[k++].inertial;
      Eigen::Vector2d uv = cam.distort({v.x() / v.z(), v.y() / v.z()});
      const Eigen::Vector2d d(pts.px[i].x() - cx, pts.px[i].y() - cy);
      ss += (d - focal_px * uv).squaredNorm();
    }
    rms_px = std::sqrt(ss / static_cast<double>(pairs.size()));
    // Focal length: the joint weighted least squares with the attitude (focal_attitude.h).
    // An unweighted fit (as before) let a bright star far from the centre pin the attitude to
    // its radial position at a noisy focal length: 2.2× the predicted error in a slew.
    focal_fitted = false;
    if (options_.refine_focal_length && pairs.size() >= 6) {
      const FocalAttitudeStep step = focal_attitude_step(pairs, q, cam);
      if (step.valid) {
        focal_px += step.delta_focal_px;
        focal_fitted = true;
      }
    }
    radius = std::max(options_.final_radius_px, std::min(radius, 5 * rms_px));
  }
  (void)rms_px;
  // The final fit: the last pass's stars at the focal length fitted from them (the attitude
  // and the reported focal length belong together), outliers rejected once more.
  cam.focal_length_mm = focal_px * camera_.pixel_pitch_mm;
  build_pairs();
  est = reject_matched_outliers(options_, match, pairs, screening);
  if (!est.valid) {
    out.reason = "degenerate star geometry (matched stars nearly collinear)";
    return false;
  }
  // The focal length came from these stars: the attitude's uncertainty includes its error.
  if (focal_fitted) {
    const FocalAttitudeStep step = focal_attitude_step(pairs, est.q, cam);
    if (step.valid) est.covariance_rad2 = step.covariance_rad2;
  }
  // Final statistics of a fit (camera, attitude, matches) into `sol`, with the residual
  // check: a right attitude leaves residuals of the centroid noise (RMS √2·σ per star); a
  // fit that locked onto a wrong neighbour solution leaves far more (seen once in 20,000
  // frames: 5.7 px RMS at 1 px noise). Reject above 3·√2·σ_rms + 1 px.
  auto finish = [&](const CameraModel& c, const AttitudeEstimate& e, const std::vector<int>& mt,
                    const Projected& pj, const std::vector<DirectionPair>& pr, const Screening& sc,
                    FrameSolution& sol) {
    sol.dropped_unresolved = sc.unresolved;
    sol.dropped_flagged = sc.flagged;
    sol.dropped_outliers = sc.outliers;
    sol.q = e.q;
    sol.covariance_rad2 = e.covariance_rad2;
    sol.sigma_cross_arcsec = e.sigma_cross_arcsec();
    sol.sigma_roll_arcsec = e.sigma_roll_arcsec();
    sol.reduced_chi2 = e.reduced_chi2();
    sol.sigma_cross_posterior_arcsec = e.sigma_cross_posterior_arcsec();
    sol.sigma_roll_posterior_arcsec = e.sigma_roll_posterior_arcsec();
    sol.focal_px = c.focal_px();
    sol.camera = c;
    sol.matches.clear();
    double sum2 = 0, s2 = 0;
    for (std::size_t i = 0, k = 0; i < pts.px.size(); ++i) {
      if (mt[i] < 0) continue;
      const auto& d = pr[k++];
      StarMatch sm;
      sm.point = pts.index[i];
      sm.star = pj.star[mt[i]];
      sm.hip = db_->catalog()[sm.star].hip;
      sm.residual_arcsec = angle_between(d.sensor, e.q * d.inertial) * kRadToArcsec;
      sum2 += sm.residual_arcsec * sm.residual_arcsec;
      s2 += pts.sigma_px[i] * pts.sigma_px[i];
      sol.matches.push_back(sm);
    }
    std::sort(sol.matches.begin(), sol.matches.end(),
              [](const StarMatch& a, const StarMatch& b) { return a.point < b.point; });
    sol.matched = static_cast<int>(sol.matches.size());
    sol.residual_arcsec = std::sqrt(sum2 / std::max(1, sol.matched));
    const double sigma_rms = std::sqrt(s2 / std::max(1, sol.matched));
    const double residual_px = sol.residual_arcsec * kArcsecToRad * c.focal_px();
    if (residual_px > 3 * std::sqrt(2.0) * sigma_rms + 1.0) {
      sol.reason =
          fmt::format("fit residual {:.2f} px RMS is far above the centroid noise ({:.2f} px)",
                      residual_px, sigma_rms);
      return false;
    }
    return true;
  };
  const bool joint = options_.camera_refinement.parameters.beyond_focal();
  if (!finish(cam, est, match, proj, pairs, screening, out)) {
    // A lens with distortion (or an off-centre principal point) leaves residuals far above
    // the centroid noise in a focal-only fit even when the identification is right (data/real
    // Alt40 resampled with 3 % barrel distortion at the corner: verified at a false-match
    // bound of 1e-64, then 2–5 px RMS). The joint fit may free what the stars support; its
    // answer must pass the same residual check (and the joint step's own), else no answer.
    if (!joint) return false;
    const std::string focal_only = out.reason;
    out.camera_refined = CameraParameters{.focal = focal_fitted};
    refine_camera_jointly(pts, radius_px, radius, finish, out);
    if (!out.camera_refinement.valid) {
      out.reason = focal_only;
      if (!out.camera_refinement.notes.empty())
        out.reason += "; camera refinement: " + out.camera_refinement.notes.back();
      return false;
    }
    return true;
  }
  out.camera_refined = CameraParameters{.focal = focal_fitted};
  if (joint) refine_camera_jointly(pts, radius_px, radius, finish, out);
  return true;
}

template <class Finish>
void StarIdentifier::refine_camera_jointly(const Prepared& pts, double verify_radius_px,
                                           double radius, Finish& finish,
                                           FrameSolution& out) const {
  auto observations = [&](const std::vector<int>& mt, const Projected& pj) {
    std::vector<CameraObservation> obs;
    for (std::size_t i = 0; i < pts.px.size(); ++i) {
      if (mt[i] < 0) continue;
      CameraObservation o;
      o.pixel = pts.px[i];
      const Eigen::Vector3d r = db_->catalog()[pj.star[mt[i]]].unit;
      o.inertial = pts.aberrate ? aberrate_first_order_local(r, pts.velocity) : r;
      o.sigma_px = pts.sigma_px[i];
      obs.push_back(o);
    }
    return obs;
  };
  // The focal-only answer's matches, re-derived (same camera, attitude and radius).
  Projected proj;
  std::vector<std::size_t> scratch;
  std::vector<int> match;
  std::vector<char> taken;
  const int min_keep = std::max(3, options_.min_matches);
  auto match_screened = [&](const CameraModel& c) {
    match_points(pts.px, nullptr, proj, radius, match, taken);
    return screen_matches(*neighbours_, pts.unresolved_px, pts.flags, options_.excluded_flags, proj,
                          c.focal_px(), min_keep, match, scratch);
  };
  project_catalog(*db_, out.camera, out.q, 100000, proj, scratch);
  match_screened(out.camera);
  CameraRefinementOptions ro = options_.camera_refinement;
  CameraRefinementSummary summary = refine_camera(observations(match, proj), out.camera, out.q, ro);
  if (!summary.valid || !summary.freed.beyond_focal()) {
    summary.valid = false;  // nothing beyond the focal length freed: step 5 stands
    out.camera_refinement = std::move(summary);
    return;
  }
  // Re-match with the refined camera and fit again with the parameters freed, twice.
  ro.parameters = summary.freed;
  CameraModel cam = summary.camera;
  Eigen::Quaterniond q = summary.q;
  std::vector<DirectionPair> pairs;
  AttitudeEstimate est;
  FrameSolution alt = out;
  std::string why;
  Screening screening;
  for (int pass = 0; pass < 2 && why.empty(); ++pass) {
    project_catalog(*db_, cam, q, 100000, proj, scratch);
    screening = match_screened(cam);
    if (pass == 0) {
      CameraRefinementSummary again =
          refine_camera(observations(match, proj), out.camera, out.q, ro);
      if (!again.valid || !(again.freed == summary.freed)) {
        why = "the re-matched stars do not support the same parameters";
        break;
      }
      again.requested = summary.requested;
      again.notes.insert(again.notes.begin(), summary.notes.begin(), summary.notes.end());
      summary = std::move(again);
      cam = summary.camera;
      q = summary.q;
      continue;
    }
    pairs.clear();
    for (std::size_t i = 0; i < pts.px.size(); ++i) {
      if (match[i] < 0) continue;
      DirectionPair d;
      d.sensor = cam.pixel_to_direction(pts.px[i]);
      const Eigen::Vector3d r = db_->catalog()[proj.star[match[i]]].unit;
      d.inertial = pts.aberrate ? aberrate_first_order_local(r, pts.velocity) : r;
      d.sigma_rad = pts.sigma_px[i] / cam.focal_px();
      pairs.push_back(d);
    }
    est = reject_matched_outliers(options_, match, pairs, screening);
    if (!est.valid) why = "degenerate attitude with the refined camera";
  }
  if (why.empty() && !finish(cam, est, match, proj, pairs, screening, alt))
    why = "residual check failed: " + alt.reason;
  if (why.empty() && alt.matched < out.matched - std::max(2, out.matched / 10))
    why = fmt::format("{} stars matched with the refined camera, {} without", alt.matched,
                      out.matched);
  if (why.empty()) {
    const Eigen::Vector2d centre((camera_.width - 1) / 2.0, (camera_.height - 1) / 2.0);
    const double moved = angle_between(out.q.conjugate() * out.camera.pixel_to_direction(centre),
                                       alt.q.conjugate() * cam.pixel_to_direction(centre));
    if (moved * cam.focal_px() > verify_radius_px)
      why = fmt::format("the image centre moved {:.1f} px (more than the {:.1f} px match radius)",
                        moved * cam.focal_px(), verify_radius_px);
  }
  if (!why.empty()) {
    summary.valid = false;
    summary.notes.push_back("refined camera not used: " + why);
    out.camera_refinement = std::move(summary);
    return;
  }
  // The attitude's covariance marginal over the freed camera parameters (the principal
  // point's correlation with the attitude makes the conditional QUEST one far too small), in
  // QUEST's convention: from the stated centroid σ, not scaled by the fit's χ².
  const Eigen::Matrix3d P =
      summary.attitude_covariance_rad2 / (summary.sigma_scale * summary.sigma_scale);
  if (P.allFinite() && P.trace() > 0) {
    alt.covariance_rad2 = P;
    alt.sigma_cross_arcsec = std::sqrt(P(0, 0) + P(1, 1)) * kRadToArcsec;
    alt.sigma_roll_arcsec = std::sqrt(P(2, 2)) * kRadToArcsec;
    // The joint fit's own χ² scaling (summary.sigma_scale) gives the a-posteriori σ.
    alt.sigma_cross_posterior_arcsec = alt.sigma_cross_arcsec * summary.sigma_scale;
    alt.sigma_roll_posterior_arcsec = alt.sigma_roll_arcsec * summary.sigma_scale;
    alt.reduced_chi2 = summary.sigma_scale * summary.sigma_scale;
  }
  alt.camera_refined = summary.freed;
  alt.camera_refinement = std::move(summary);
  alt.reason.clear();
  out = std::move(alt);
}

FrameSolution StarIdentifier::lost_in_space(const std::vector<StarPoint>& points) const {
  const auto t0 = Clock::now();
  const Parity parity = options_.parity;
  // kAuto runs up to two searches, each a family of hypotheses with its own Bonferroni
  // count: P(false answer) ≤ P(normal false) + P(mirrored false), so each gets half the
  // threshold — the bound of each is doubled, whichever parity answers.
  const double factor = parity == Parity::kAuto ? 2.0 : 1.0;
  FrameSolution normal;
  if (parity != Parity::kMirrored) {
    normal = lost_in_space_one_parity(points, factor);
    normal.parities_tried = 1;
    if (normal.solved || parity == Parity::kNormal) return normal;
  }
  FrameSolution m = lost_in_space_one_parity(mirror_points_x(points, camera_.width), factor);
  m.mirrored = m.solved;
  m.parities_tried = parity == Parity::kAuto ? 2 : 1;
  if (parity == Parity::kAuto) {
    m.patterns_tried += normal.patterns_tried;
    m.candidates_verified += normal.candidates_verified;
    if (!m.solved) m.reason = "normal parity: " + normal.reason + "; mirrored: " + m.reason;
  } else if (!m.solved) {
    m.reason = "mirrored: " + m.reason;
  }
  m.time_ms = ms_since(t0);
  return m;
}

FrameSolution StarIdentifier::lost_in_space_one_parity(const std::vector<StarPoint>& points,
                                                       double hypothesis_factor) const {
  const auto t0 = Clock::now();
  FrameSolution out;
  out.mode = SolveMode::kNone;
  Prepared pts = prepare(points, out);
  const std::size_t n = pts.px.size();
  auto fail = [&](std::string reason) {
    out.solved = false;
    out.reason = std::move(reason);
    out.time_ms = ms_since(t0);
    return out;
  };
  if (n < 4) return fail(fmt::format("too few stars ({} in the image, need >= 4)", n));

  const double f0 = camera_.focal_px();
  const double tol = options_.fov_tolerance;
  const double eps = db_->options().ratio_tolerance;
  const double bin = db_->ratio_bin();
  const std::size_t level = db_->nearest_level(camera_.fov_x_deg());
  const PatternLevel& lv = db_->levels()[level];
  const double radius_px =
      options_.match_radius_px > 0 ? options_.match_radius_px : std::max(4.0, 0.01 * camera_.width);
  const double area = static_cast<double>(camera_.width) * camera_.height;

  // Directions at the nominal focal length, and the thinned pattern candidates.
  std::vector<Eigen::Vector3d> dir(n);
  for (std::size_t i = 0; i < n; ++i) dir[i] = camera_.pixel_to_direction(pts.px[i]);
  const double cos_sep = std::cos(lv.separation_deg * kDegToRad * (1 - tol));
  std::vector<std::size_t> cand;
  for (std::size_t i = 0; i < n && static_cast<int>(cand.size()) < options_.pattern_checking_stars;
       ++i) {
    bool crowded = false;
    for (std::size_t j : cand)
      if (dir[i].dot(dir[j]) > cos_sep) crowded = true;
    if (!crowded) cand.push_back(i);
  }
  // Points used in the verification: the brightest up to 100.
  const std::size_t n_verify = std::min<std::size_t>(n, 100);
  std::vector<Eigen::Vector2d> verify_px(pts.px.begin(), pts.px.begin() + n_verify);
  std::vector<char> skip(n_verify, 0);
  // The verification's evidence is counted over the brightest 12, 25, 50 and all n_verify
  // points (those below n_verify only): where false points (lit windows, a skyline's edge,
  // street lamps) outnumber the stars, the stars are among the brightest and a short prefix
  // holds nearly only hits, which the binomial tail of all n_verify dilutes below the
  // threshold (15 stars, V < 5, brighter than 150 false points: 4 of 8 such frames solved,
  // with the prefixes 8 of 8; identification_test.cc).
  std::vector<std::size_t> prefixes;
  for (std::size_t L : {std::size_t{12}, std::size_t{25}, std::size_t{50}})
    if (L < n_verify) prefixes.push_back(L);
  prefixes.push_back(n_verify);

  const double max_edge = lv.fov_deg * kDegToRad * (1 + tol);
  Projected proj;
  std::vector<std::size_t> scratch;
  std::vector<int> match;
  std::vector<char> taken;
  int k_tested = 0;
  double best_p = 1;
  const auto& perms = permutations();

  const std::size_t nc = cand.size();
  for (std::size_t d = 3; d < nc; ++d)
    for (std::size_t c = 2; c < d; ++c)
      for (std::size_t b = 1; b < c; ++b)
        for (std::size_t a = 0; a < b; ++a) {
          if (k_tested >= options_.max_candidates || ms_since(t0) > options_.max_time_ms)
            return fail(fmt::format(
                "no verified match within the search limits ({} candidates, {:.0f} ms; best "
                "false-match bound {:.2g})",
                k_tested, ms_since(t0), best_p));
          const std::size_t idx[4] = {cand[a], cand[b], cand[c], cand[d]};
          Eigen::Vector3d v[4] = {dir[idx[0]], dir[idx[1]], dir[idx[2]], dir[idx[3]]};
          double img_edge[4][4];
          double emax = 0;
          for (int i = 0; i < 4; ++i)
            for (int j = i + 1; j < 4; ++j) {
              img_edge[i][j] = img_edge[j][i] = std::acos(std::clamp(v[i].dot(v[j]), -1.0, 1.0));
              emax = std::max(emax, img_edge[i][j]);
            }
          if (emax > max_edge || emax <= 0) continue;
          ++out.patterns_tried;
          double r[5];
          pattern_ratios(v, r);
          int lo[5], hi[5];
          for (int i = 0; i < 5; ++i) {
            lo[i] = static_cast<int>(std::floor((r[i] - eps) / bin));
            hi[i] = static_cast<int>(std::floor((r[i] + eps) / bin));
            lo[i] = std::max(lo[i], 0);
          }
          int bins[5];
          // Enumerate the ≤ 32 key cells around the ratios.
          for (int mask = 0; mask < 32; ++mask) {
            bool valid = true;
            for (int i = 0; i < 5; ++i) {
              bins[i] = (mask >> i & 1) ? hi[i] : lo[i];
              if ((mask >> i & 1) && hi[i] == lo[i]) valid = false;
            }
            if (!valid) continue;
            const std::uint32_t key = PatternDatabase::pack_key(bins);
            std::optional<FrameSolution> accepted;
            db_->for_each_with_key(key, [&](std::uint32_t pi) {
              if (accepted) return;
              const Pattern& pat = db_->patterns()[pi];
              if (pat.level != level) return;
              Eigen::Vector3d u[4];
              for (int i = 0; i < 4; ++i) u[i] = db_->unit(pat.star[i]);
              double cat_edge[4][4];
              double cmax = 0;
              for (int i = 0; i < 4; ++i)
                for (int j = i + 1; j < 4; ++j) {
                  cat_edge[i][j] = cat_edge[j][i] =
                      std::acos(std::clamp(u[i].dot(u[j]), -1.0, 1.0));
                  cmax = std::max(cmax, cat_edge[i][j]);
                }
              // Scale: image angles at the nominal focal length over catalog angles.
              const double scale = emax / cmax;
              if (scale > 1 + tol || scale < 1 / (1 + tol)) return;
              int best_perm = -1;
              double best_err = eps;
              for (int pi2 = 0; pi2 < 24; ++pi2) {
                const auto& pm = perms[pi2];
                double err = 0;
                for (int i = 0; i < 4 && err <= best_err; ++i)
                  for (int j = i + 1; j < 4; ++j)
                    err = std::max(err,
                                   std::abs(img_edge[i][j] / emax - cat_edge[pm[i]][pm[j]] / cmax));
                if (err <= best_err) best_err = err, best_perm = pi2;
              }
              if (best_perm < 0) return;
              const auto& pm = perms[best_perm];
              double se = 0, sc = 0;
              for (int i = 0; i < 4; ++i)
                for (int j = i + 1; j < 4; ++j) se += img_edge[i][j], sc += cat_edge[pm[i]][pm[j]];
              const double focal = f0 * se / sc;
              DirectionPair pr[4];
              for (int i = 0; i < 4; ++i) {
                pr[i].sensor =
                    direction_at_focal(camera_, focal, pts.px[idx[i]].x(), pts.px[idx[i]].y());
                pr[i].inertial = u[pm[i]];
                pr[i].sigma_rad = pts.sigma_px[idx[i]] / focal;
              }
              AttitudeEstimate est = quest(pr, 4);
              if (!est.valid) return;
              bool close = true;
              for (const auto& p4 : pr)
                if (angle_between(p4.sensor, est.q * p4.inertial) * focal > radius_px)
                  close = false;
              if (!close) return;
              // Verification against the other points.
              ++k_tested;
              ++out.candidates_verified;
              CameraModel cam = camera_;
              cam.focal_length_mm = focal * camera_.pixel_pitch_mm;
              project_catalog(*db_, cam, est.q, 2 * n_verify + 10, proj, scratch);
              std::fill(skip.begin(), skip.end(), 0);
              for (std::size_t i : idx)
                if (i < n_verify) skip[i] = 1;
              const int m = match_points(verify_px, &skip, proj, radius_px, match, taken);
              const double p_hit = std::min(
                  1.0, static_cast<double>(proj.px.size()) * kPi * radius_px * radius_px / area);
              // The tail over the brightest L points for each L of the prefixes (the matches
              // of a prefix are the first ones of the whole: points take their nearest free
              // star in brightness order), the smallest times their number (Bonferroni).
              double tail = 1;
              for (std::size_t L : prefixes) {
                int trials = 0, hits = 0;
                for (std::size_t i = 0; i < L; ++i) {
                  if (skip[i]) continue;
                  ++trials;
                  hits += match[i] >= 0;
                }
                tail = std::min(tail, binomial_tail(trials, hits, p_hit));
              }
              const double bound =
                  hypothesis_factor * k_tested * static_cast<double>(prefixes.size()) * tail;
              best_p = std::min(best_p, bound);
              if (bound > options_.false_match_threshold || m + 4 < options_.min_matches) return;
              FrameSolution sol = out;
              sol.false_match_probability = bound;
              // The pattern's 4-star focal length only starts the fit when the focal length
              // is refined; otherwise the camera's is trusted (refine() keeps what it gets).
              const double f_start = options_.refine_focal_length ? focal : f0;
              if (!refine(pts, est.q, f_start, radius_px, 3, sol)) return;
              sol.solved = true;
              sol.mode = SolveMode::kLostInSpace;
              sol.reason.clear();
              accepted = std::move(sol);
            });
            if (accepted) {
              accepted->time_ms = ms_since(t0);
              return *accepted;
            }
          }
        }
  if (out.candidates_verified == 0)
    return fail(fmt::format("no catalog pattern matched ({} image patterns of {} stars tried)",
                            out.patterns_tried, nc));
  return fail(
      fmt::format("no candidate passed verification ({} tested; best false-match "
                  "bound {:.2g} > {:.2g})",
                  out.candidates_verified, best_p, options_.false_match_threshold));
}

FrameSolution StarIdentifier::track(const std::vector<StarPoint>& points,
                                    const Eigen::Quaterniond& predicted, double focal_px,
                                    const CameraModel* previous_camera, bool mirrored) const {
  const auto t0 = Clock::now();
  FrameSolution out;
  Prepared pts = prepare(mirrored ? mirror_points_x(points, camera_.width) : points, out);
  const double f = focal_px > 0 ? focal_px : camera_.focal_px();
  const std::size_t n = std::min<std::size_t>(pts.px.size(), 100);
  if (n < 4) {
    out.reason = fmt::format("too few stars ({} in the image, need >= 4)", pts.px.size());
    out.time_ms = ms_since(t0);
    return out;
  }
  CameraModel cam = camera_;
  cam.focal_length_mm = f * camera_.pixel_pitch_mm;
  Projected proj;
  std::vector<std::size_t> scratch;
  std::vector<int> match;
  std::vector<char> taken;
  // Predictions with the previous frame's refined camera when given (its attitude refers to
  // that camera's principal point); the pairs below use this identifier's camera, as the
  // refinement that follows does.
  project_catalog(*db_, previous_camera ? *previous_camera : cam, predicted, 2 * n + 10, proj,
                  scratch);
  std::vector<Eigen::Vector2d> px(pts.px.begin(), pts.px.begin() + n);
  const double radius = options_.track_radius_px;
  const int m = match_points(px, nullptr, proj, radius, match, taken);
  const double area = static_cast<double>(camera_.width) * camera_.height;
  const double p_hit =
      std::min(1.0, static_cast<double>(proj.px.size()) * kPi * radius * radius / area);
  const double bound = binomial_tail(static_cast<int>(n), m, p_hit);
  out.candidates_verified = 1;
  if (m < options_.min_matches || bound > options_.false_match_threshold) {
    out.reason =
        fmt::format("tracking: {} stars near the predictions (false-match bound {:.2g})", m, bound);
    out.time_ms = ms_since(t0);
    return out;
  }
  // Attitude from the tracked matches, then the common refinement.
  std::vector<DirectionPair> pairs;
  for (std::size_t i = 0; i < n; ++i) {
    if (match[i] < 0) continue;
    DirectionPair d;
    d.sensor = cam.pixel_to_direction(px[i]);
    d.inertial = db_->catalog()[proj.star[match[i]]].unit;
    d.sigma_rad = pts.sigma_px[i] / f;
    pairs.push_back(d);
  }
  AttitudeEstimate est = quest(pairs);
  out.false_match_probability = bound;
  // The focal length comes refined from the previous frame: two passes suffice.
  if (!est.valid || !refine(pts, est.q, f, radius, 2, out)) {
    if (out.reason.empty()) out.reason = "tracking: degenerate geometry";
    out.time_ms = ms_since(t0);
    return out;
  }
  out.solved = true;
  out.mirrored = mirrored;
  out.mode = SolveMode::kTracking;
  out.reason.clear();
  out.time_ms = ms_since(t0);
  return out;
}

std::vector<FrameSolution> solve_sequence(const std::vector<StarPoint>& points,
                                          const CameraModel& camera,
                                          const PatternDatabase& database,
                                          const SolveOptions& options) {
  StarIdentifier id(database, camera, options);
  std::map<int, std::vector<StarPoint>> frames;
  for (const auto& p : points) frames[p.frame].push_back(p);
  std::vector<FrameSolution> out;
  out.reserve(frames.size());
  bool have_prev = false, have_rate = false, mirrored_prev = false;
  Eigen::Quaterniond q_prev = Eigen::Quaterniond::Identity();
  Eigen::Vector3d rate_vec = Eigen::Vector3d::Zero();  // rotation vector per second
  double t_prev = 0, f_prev = 0;
  CameraModel cam_prev = camera;
  for (auto& [frame, pts] : frames) {
    const double t = pts.front().time_s;
    FrameSolution s;
    if (have_prev && options.tracking) {
      Eigen::Quaterniond pred = q_prev;
      if (have_rate) pred = quaternion_from_rotation_vector(rate_vec * (t - t_prev)) * q_prev;
      s = id.track(pts, pred.normalized(), f_prev, &cam_prev, mirrored_prev);
    }
    if (!s.solved) {
      const std::string track_reason = s.reason;
      s = id.lost_in_space(pts);
      if (!s.solved && !track_reason.empty()) s.reason = track_reason + "; " + s.reason;
    }
    s.frame = frame;
    s.time_s = t;
    if (s.solved) {
      if (have_prev && t > t_prev) {
        rate_vec = rotation_vector_from_quaternion(s.q * q_prev.conjugate()) / (t - t_prev);
        have_rate = true;
      } else {
        have_rate = false;
      }
      q_prev = s.q;
      t_prev = t;
      f_prev = s.focal_px;
      cam_prev = s.camera;
      mirrored_prev = s.mirrored;
      have_prev = true;
    } else {
      have_prev = have_rate = false;
    }
    out.push_back(std::move(s));
  }
  return out;
}

void pointing_from_attitude(const Eigen::Quaterniond& q, double& ra_deg, double& dec_deg,
                            double& roll_deg) {
  unit_to_radec(boresight_inertial(q), ra_deg, dec_deg);
  const Eigen::Quaterniond q0 = attitude_from_pointing(ra_deg, dec_deg, 0);
  // attitude_from_pointing: q = (q_s2i0 ⊗ roll)*, so roll = q0 ⊗ q* … about +z.
  const Eigen::Quaterniond roll = (q0 * q.conjugate()).normalized();
  roll_deg = 2 * std::atan2(roll.z(), roll.w()) * kRadToDeg;
  // Wrap to (−180, 180].
  while (roll_deg <= -180) roll_deg += 360;
  while (roll_deg > 180) roll_deg -= 360;
}

}  // namespace startrail
