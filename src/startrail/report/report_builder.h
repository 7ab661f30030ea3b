#pragma once
// The report of a results folder: each section appears when its input files are there and
// says which are missing otherwise, so the same command serves a demo folder today and grows
// as more stages write their outputs. Inputs, relative to the folder (all optional):
//   metrics.json                 run summary (demo)
//   simulated/frame_*.fits …     frames (the star map shows the frame with most detections)
//   simulated/truth_stars.csv    per-star truth (errors are against the mid-exposure truth)
//   simulated/truth_frames.csv   per-frame truth attitude and angular rate
//   simulated/scenario.json      image size
//   points.csv                   detections (extract)
//   tracks.csv                   trajectories (track)
//   model.json                   ellipsoid model: six coefficient surfaces, per-trajectory fits
//   corrected.csv, corrected_<method>.csv   corrected points (correct), one file per method
//   attitude.csv                 attitude from the measured points (attitude)
//   attitude_<method>.csv        attitude from corrected points
//   rates.csv                    angular rate (kinematic model), rad/s, sensor frame
//   summary.json                 experiments over seeds (experiment)
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/report/html_page.h"

namespace startrail::report {

struct ReportOptions {
  // How the report names the folder in its commands (default: the folder as given).
  std::string dir_label;
  // Star map: shrink the frame picture by this factor (block means) to keep the file
  // small; 0 = automatic (longest side at most 640 px).
  int star_map_shrink = 0;
};

struct ReportResult {
  Page page;
  std::string html;
  std::vector<std::string> shown;    // titles of sections with plots
  std::vector<std::string> missing;  // "title: what is missing"
};

// Builds the report of `dir`. Throws Error if dir is not a folder; a present but malformed
// input file does not fail the report: its section says what is wrong.
ReportResult build_report(const std::filesystem::path& dir, const ReportOptions& options = {});

// build_report, then writes the HTML to `out` atomically (default: dir/report.html).
ReportResult write_report(const std::filesystem::path& dir, const std::filesystem::path& out = {},
                          const ReportOptions& options = {});
// The same with default options and the folder named `dir_label` in the report (e.g. a
// command's --out while it writes into a temporary folder).
ReportResult write_report(const std::filesystem::path& dir, const std::filesystem::path& out,
                          const std::string& dir_label);

}  // namespace startrail::report
