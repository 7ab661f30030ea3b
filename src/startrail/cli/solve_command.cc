// `startrail solve IMAGE --fov-deg F [--json]`: plate solving of one image — read, extract
// star points, identify (lost-in-space), estimate the attitude.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "startrail/attitude/camera_refinement.h"
#include "startrail/attitude/star_identifier.h"
#include "startrail/cli/attitude_cli_common.h"
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"
#include "startrail/extract/extractor.h"
#include "startrail/geometry/rotation.h"
#include "startrail/image/image_io.h"

namespace startrail::cli {

void add_solve_command(CLI::App& app) {
  struct Args {
    std::string image, database;
    // ±12 % (the library's default is 7 %): a photographer's field from a focal length and a
    // sensor size is often 10 % off (crop factor, a zoom's marking); on data/real and LOST's
    // frames stated 10 % low or high: none of 8 solved at 7 %, all 8 at 12 %, and the solve
    // of the right field is no slower (Alt40/60 median 10–11 vs 13–15 ms, interleaved).
    double fov = 0, mag = 6.5, epoch = 2000.0, fov_tolerance = 0.12;
    std::string refine = "focal+center+k1";
    std::string parity = "auto";
    bool json = false;
    int holdout = 0, holdout_folds = 2;
  };
  auto a = std::make_shared<Args>();
  auto screening = std::make_shared<ScreeningArgs>();
  auto* cmd = app.add_subcommand(
      "solve",
      "Solve one image (FITS/PNG/TIFF/JPEG/PGM): RA, Dec and roll of the image centre and the "
      "attitude quaternion, given an approximate horizontal field of view.\n"
      "Roll convention: roll 0 = north (towards the celestial pole) is image up (-y, towards "
      "row 0) and east is image left (-x); positive roll = north turned counterclockwise on the "
      "displayed image (x right, y down) by roll degrees, i.e. the camera rolled "
      "right-handedly about its boresight +z (into the scene). Range (-180, 180].\n"
      "Quaternion: Hamilton, scalar first, ICRS → camera (v_cam = q v_icrs q*); camera x = "
      "image right, y = image down, z = boresight through the principal point. RA, Dec and "
      "roll are those of the image centre pixel; when --refine moves the principal point off "
      "the centre, the boresight's RA/Dec are printed too (JSON boresight_ra_deg, "
      "boresight_dec_deg).\n"
      "Mirrored images (--parity): a left-right mirrored image is solved by mirroring its "
      "star points back (x -> width - 1 - x) and reported with mirrored: true. RA/Dec of the "
      "image centre are those of the image as given (the centre column stays in place); roll, "
      "q and the camera (principal point, distortion) are those of the un-mirrored image "
      "(the image flipped back left-right): q's camera x axis is the given image's left. On "
      "the mirrored image as displayed, north at the centre is turned clockwise by roll from "
      "image up, and east is image right at roll 0. A vertical flip (FITS shown bottom row "
      "first) is a mirror and a 180 deg turn: mirrored, roll + 180 of the upright image. "
      "Exit 0 also when unsolved (solved: false).");
  cmd->add_option("image", a->image, "image file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--fov-deg", a->fov, "approximate horizontal field of view, degrees")->required();
  cmd->add_option("--fov-tolerance", a->fov_tolerance,
                  "relative uncertainty of --fov-deg (0.07 = ±7 %)")
      ->capture_default_str();
  cmd->add_option("--database", a->database,
                  "pattern database from `startrail database` covering the field (default: "
                  "built in memory, ≈ 1–5 s)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--mag", a->mag, "catalog limit of an in-memory database")->capture_default_str();
  cmd->add_option("--epoch", a->epoch,
                  "Julian epoch of the observation (star proper motions), e.g. 2019.57")
      ->capture_default_str();
  cmd->add_option("--refine", a->refine,
                  "camera parameters refined with the attitude from the matched stars: none, "
                  "focal, or focal joined by '+' with center, k1, k2, k3, tangential (e.g. "
                  "focal+center+k1); "
                  "parameters the stars cannot support (too few, too clustered, σ too large, "
                  "not significant) stay fixed, and the refined camera is used only if it "
                  "passes the same checks as the answer")
      ->check(check_camera_refinement)
      ->capture_default_str();
  cmd->add_option("--holdout", a->holdout,
                  "held-out check of the camera refinement: split the matched stars at random "
                  "into groups N times, refine without each group from the nominal camera and "
                  "report the RMS residual of the group's stars (0 = off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_option("--holdout-folds", a->holdout_folds,
                  "groups of the held-out check (2: halves; more: each group predicted from "
                  "the others; at most the number of matched stars: leave-one-out)")
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  cmd->add_option("--parity", a->parity,
                  "image parities searched: normal, mirrored (left-right flipped), or auto "
                  "(normal, then mirrored when the normal search gives no answer; each search "
                  "at half the false-match threshold, so the bound over both stays 1e-6)")
      ->check(check_parity)
      ->capture_default_str();
  add_screening_options(cmd, screening);
  cmd->add_flag("--json", a->json, "print one JSON object on the last line of stdout");
  cmd->callback([a, screening] {
    if (!(a->fov > 0 && a->fov < 120)) throw Error("--fov-deg must be in (0, 120)");
    const CameraParameters refine = parse_camera_parameters(a->refine);
    const auto t0 = std::chrono::steady_clock::now();
    Image image = read_image(a->image);
    if (image.width < 16 || image.height < 16)
      throw Error(fmt::format("{}: image too small ({}×{})", a->image, image.width, image.height));
    CameraModel cam;
    cam.width = image.width;
    cam.height = image.height;
    cam.pixel_pitch_mm = 0.01;
    cam.focal_length_mm =
        (image.width / 2.0) / std::tan(a->fov * kDegToRad / 2) * cam.pixel_pitch_mm;
    PatternDatabase db = database_for(a->database, cam, a->mag, a->epoch, a->json);
    const auto t_db = std::chrono::steady_clock::now();
    ExtractResult ex = extract_star_points(image);
    SolveOptions o;
    o.fov_tolerance = a->fov_tolerance;
    o.refine_focal_length = refine.focal;
    o.camera_refinement.parameters = refine;
    o.parity = parse_parity(a->parity);
    screening->apply(o);
    StarIdentifier id(db, cam, o);
    FrameSolution s = id.lost_in_space(ex.points);
    const auto t1 = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    const double ms_solve = std::chrono::duration<double, std::milli>(t1 - t_db).count();
    nlohmann::json j;
    j["solved"] = s.solved;
    j["stars_extracted"] = ex.points.size();
    // > 1: the pixel noise is correlated (JPEG, demosaiced, resampled) and the detection
    // threshold was raised by up to this factor (less in the ramp from 1.15 to 1.3, and for
    // skewed noise whose median is below the level: extract/detection.h).
    j["noise_correlation"] = ex.diagnostics.correlated_noise_ratio;
    j["time_ms"] = ms;
    j["solve_ms"] = ms_solve;
    // mirrored: the answer is that of the image flipped back left-right (see --help).
    j["parity"] = a->parity;
    j["parities_tried"] = s.parities_tried;
    j["mirrored"] = s.mirrored;
    if (s.solved) {
      // RA/Dec of the image centre pixel (the boresight's differ when the principal point
      // is refined off the centre); roll of the camera frame.
      double ra, dec, roll, bra, bdec;
      pointing_from_attitude(s.q, bra, bdec, roll);
      const Eigen::Vector2d centre((image.width - 1) / 2.0, (image.height - 1) / 2.0);
      unit_to_radec(s.q.conjugate() * s.camera.pixel_to_direction(centre), ra, dec);
      if (!std::isnan(s.camera.cx) || !std::isnan(s.camera.cy)) {
        // Roll at the image centre (the boresight's differs by the meridian convergence):
        // the image direction of north there, (−sin roll, −cos roll).
        const auto p0 = s.camera.project_to_pixel(s.q * radec_to_unit(ra, dec));
        const auto p1 = s.camera.project_to_pixel(s.q * radec_to_unit(ra, dec + 0.01));
        if (p0 && p1) roll = std::atan2(-(p1->x() - p0->x()), -(p1->y() - p0->y())) * kRadToDeg;
      }
      const double fov = 2 * std::atan(image.width / 2.0 / s.focal_px) * kRadToDeg;
      j["ra_deg"] = ra;
      j["dec_deg"] = dec;
      j["boresight_ra_deg"] = bra;
      j["boresight_dec_deg"] = bdec;
      j["roll_deg"] = roll;
      j["fov_deg"] = fov;
      j["q0"] = s.q.w();
      j["q1"] = s.q.x();
      j["q2"] = s.q.y();
      j["q3"] = s.q.z();
      j["matched"] = s.matched;
      j["residual_arcsec"] = s.residual_arcsec;
      j["sigma_cross_arcsec"] = s.sigma_cross_arcsec;
      j["sigma_roll_arcsec"] = s.sigma_roll_arcsec;
      // nlohmann writes NaN as null (fewer than 2 stars: no χ²).
      j["sigma_cross_posterior_arcsec"] = s.sigma_cross_posterior_arcsec;
      j["sigma_roll_posterior_arcsec"] = s.sigma_roll_posterior_arcsec;
      j["reduced_chi2"] = s.reduced_chi2;
      j["false_match_bound"] = s.false_match_probability;
      j["dropped_unresolved"] = s.dropped_unresolved;
      j["dropped_flagged"] = s.dropped_flagged;
      j["dropped_outliers"] = s.dropped_outliers;
      const auto& cr = s.camera_refinement;
      nlohmann::json jc;
      jc["requested"] = to_string(refine);
      jc["refined"] = cr.valid ? to_string(cr.freed) : (refine.focal ? "focal" : "none");
      jc["focal_px"] = s.camera.focal_px();
      jc["cx_px"] = s.camera.principal_x();
      jc["cy_px"] = s.camera.principal_y();
      jc["k1"] = s.camera.k1;
      jc["k2"] = s.camera.k2;
      jc["k3"] = s.camera.k3;
      jc["p1"] = s.camera.p1;
      jc["p2"] = s.camera.p2;
      if (cr.valid) {
        jc["sigma_focal_px"] = cr.sigma_focal_px;
        jc["sigma_cx_px"] = cr.sigma_cx_px;
        jc["sigma_cy_px"] = cr.sigma_cy_px;
        jc["sigma_k1"] = cr.sigma_k1;
        jc["sigma_k2"] = cr.sigma_k2;
        jc["sigma_k3"] = cr.sigma_k3;
        jc["sigma_p1"] = cr.sigma_p1;
        jc["sigma_p2"] = cr.sigma_p2;
        jc["rms_before_px"] = cr.rms_before_px;
        jc["rms_after_px"] = cr.rms_after_px;
        jc["center_attitude_correlation"] = cr.center_attitude_correlation;
      }
      jc["notes"] = cr.notes;
      CameraHoldoutSummary hold;
      if (a->holdout > 0) {
        // The final fit's stars, from the nominal camera (as the identifier's refinement).
        std::vector<CameraObservation> obs;
        for (const StarMatch& m : s.matches) {
          const StarPoint& p = ex.points[m.point];
          CameraObservation ob;
          // The answer's camera and attitude are the un-mirrored image's.
          ob.pixel = Eigen::Vector2d(s.mirrored ? (image.width - 1) - p.x : p.x, p.y);
          ob.inertial = db.catalog()[m.star].unit;
          ob.sigma_px = p.sigma_xy > 0 ? p.sigma_xy : o.default_sigma_px;
          obs.push_back(ob);
        }
        hold = holdout_camera_refinement(obs, cam, s.q, o.camera_refinement, a->holdout,
                                         std::min<int>(a->holdout_folds, int(obs.size())));
        nlohmann::json freed = nlohmann::json::object();
        for (const auto& [set, count] : hold.freed) freed[set] = count;
        jc["holdout"] = {{"repeats", hold.repeats}, {"folds", hold.folds},
                         {"fits", hold.fits},       {"freed", freed},
                         {"rms_px", hold.rms_px},   {"rms_sd_px", hold.rms_sd_px}};
      }
      j["camera"] = jc;
      std::printf(
          "solved: %d of %zu stars matched, residual %.2f arcsec RMS, false-match bound %.1e\n"
          "image centre RA %.6f deg, Dec %.6f deg, roll %.4f deg (see --help for the "
          "convention)\n"
          "field %.4f deg horizontal (focal length %.2f px)\n"
          "q (Hamilton, scalar first, ICRS -> camera) %.9f %.9f %.9f %.9f\n"
          "sigma cross-boresight %.2f arcsec, roll %.2f arcsec (a-posteriori, scaled by the "
          "fit's reduced chi2 %.2f: %.2f, %.2f); %.1f ms (%.1f ms extract + solve)\n",
          s.matched, ex.points.size(), s.residual_arcsec, s.false_match_probability, ra, dec, roll,
          fov, s.focal_px, s.q.w(), s.q.x(), s.q.y(), s.q.z(), s.sigma_cross_arcsec,
          s.sigma_roll_arcsec, s.reduced_chi2, s.sigma_cross_posterior_arcsec,
          s.sigma_roll_posterior_arcsec, ms, ms_solve);
      if (s.mirrored)
        std::printf(
            "parity: MIRRORED (the image is flipped left-right; solved with its points "
            "mirrored back, x -> %d - x: RA/Dec are the image centre's, roll, q and the camera "
            "the un-mirrored image's, see --help)\n",
            image.width - 1);
      auto pm = [](double v, double sig) {
        return std::isfinite(sig) ? fmt::format("{:.6g} ± {:.2g}", v, sig)
                                  : fmt::format("{:.6g}", v);
      };
      const bool on = cr.valid;
      std::printf(
          "camera (--refine %s; refined %s): focal %s px, principal point (%s, %s) px, "
          "k1 %s, k2 %s, k3 %s, p1 %s, p2 %s\n",
          to_string(refine).c_str(), jc["refined"].get<std::string>().c_str(),
          pm(s.camera.focal_px(), on ? cr.sigma_focal_px : NAN).c_str(),
          pm(s.camera.principal_x(), on ? cr.sigma_cx_px : NAN).c_str(),
          pm(s.camera.principal_y(), on ? cr.sigma_cy_px : NAN).c_str(),
          pm(s.camera.k1, on ? cr.sigma_k1 : NAN).c_str(),
          pm(s.camera.k2, on ? cr.sigma_k2 : NAN).c_str(),
          pm(s.camera.k3, on ? cr.sigma_k3 : NAN).c_str(),
          pm(s.camera.p1, on ? cr.sigma_p1 : NAN).c_str(),
          pm(s.camera.p2, on ? cr.sigma_p2 : NAN).c_str());
      if (on)
        std::printf(
            "camera fit residual %.3f px RMS focal-only -> %.3f px; boresight RA %.6f, "
            "Dec %.6f deg\n",
            cr.rms_before_px, cr.rms_after_px, bra, bdec);
      for (const auto& note : cr.notes) std::printf("camera: %s\n", note.c_str());
      if (a->holdout > 0) {
        std::string freed;
        for (const auto& [set, count] : hold.freed)
          freed += fmt::format("{}{} {}", freed.empty() ? "" : ", ", set, count);
        std::printf(
            "held-out check (%d × %d-fold, %zu stars): RMS %.3f px (SD over repeats %.3f); "
            "freed: %s\n",
            hold.repeats, hold.folds, s.matches.size(), hold.rms_px, hold.rms_sd_px, freed.c_str());
      }
      if (s.dropped_unresolved + s.dropped_flagged + s.dropped_outliers > 0)
        std::printf(
            "left out of the fit: %d with an unresolved catalog neighbour, %d flagged blended, "
            "%d outliers\n",
            s.dropped_unresolved, s.dropped_flagged, s.dropped_outliers);
    } else {
      j["reason"] = s.reason;
      j["fov_deg"] = a->fov;
      j["matched"] = 0;
      std::printf("not solved: %s (%zu stars extracted; %.1f ms)\n", s.reason.c_str(),
                  ex.points.size(), ms);
    }
    if (a->json) std::printf("%s\n", j.dump().c_str());
  });
}

}  // namespace startrail::cli
