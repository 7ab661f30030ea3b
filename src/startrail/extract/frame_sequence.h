#pragma once
// Star points of a sequence of frame files: read each, give it its time, extract, in
// parallel. Frame index = position in `files`. Bad files do not stop the others: each
// outcome says whether its frame was read and why not, so a caller can abort or skip.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "startrail/extract/extractor.h"
#include "startrail/image/frame_times.h"

namespace startrail {

struct FrameOutcome {
  bool ok = false;
  std::string error;  // why the frame could not be used (names the file)
  int width = 0, height = 0;
  double time_s = 0;
  bool index_time = false;  // no time source had a time: time_s is the frame index
  ExtractResult result;     // points carry frame index and time_s
};

// Called for each frame that was read, from the worker thread (e.g. to draw an overlay).
using FrameCallback =
    std::function<void(std::size_t frame, const Image& image, const std::vector<StarPoint>&)>;

// Time of a frame: resolve_frame_time (image/frame_times.h: --times CSV, rate, TIME_S), or
// the frame index when no source has one.
std::vector<FrameOutcome> extract_frame_sequence(const std::vector<std::filesystem::path>& files,
                                                 const ExtractOptions& options,
                                                 const FrameTimeSources& times = {},
                                                 unsigned threads = 0,
                                                 const FrameCallback& on_frame = {});

}  // namespace startrail
