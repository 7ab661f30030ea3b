#pragma once
// When each frame was taken (seconds from the data set's start, mid-exposure). Three sources:
//   1. a sidecar CSV listing file,time_s (read_frame_times),
//   2. a frame rate (frame i at t0 + i / rate),
//   3. the frame's own header (FrameInfo::time_s, FITS card TIME_S).
// resolve_frame_time uses them in that order: what the user gives explicitly (CSV, rate)
// overrides what the files say. This is the project's one rule (the CLI's `extract` uses it);
// a caller with none of the three falls back to the frame index and warns.
#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "startrail/image/image.h"

namespace startrail {

// Reads a CSV with columns `file` and `time_s` (other columns ignored, '#' comments allowed).
// Keys are the `file` texts as written. Throws Error naming the file and line for a missing
// column, a non-number or non-finite time, an empty file name or a duplicate file.
std::map<std::string, double> read_frame_times(const std::filesystem::path& csv_path);

// Time of frame `index` (0-based) at `rate_hz` frames per second: t0_s + index / rate_hz.
// Throws Error unless rate_hz is finite and > 0.
double frame_time_from_rate(std::size_t index, double rate_hz, double t0_s = 0.0);

// Looks `frame` up in a read_frame_times map: first as given (path text), then normalised,
// then by its file name alone (so a CSV may list bare names). nullopt if absent.
std::optional<double> lookup_frame_time(const std::map<std::string, double>& times,
                                        const std::filesystem::path& frame);

struct FrameTimeSources {
  std::optional<std::map<std::string, double>> csv_times;  // from read_frame_times
  std::optional<double> rate_hz;                           // frames per second
  double t0_s = 0.0;                                       // time of frame 0 with rate_hz
};

// The time of frame number `index`, file `frame`, header `info`, from the first source that
// has it (CSV, rate, header). Throws Error naming the file if none does, or if a CSV is given
// but does not list the file.
double resolve_frame_time(const FrameTimeSources& sources, const std::filesystem::path& frame,
                          std::size_t index, const FrameInfo& info);

}  // namespace startrail
