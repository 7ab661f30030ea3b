#include "startrail/extract/frame_sequence.h"

#include "startrail/core/error.h"
#include "startrail/core/parallel.h"
#include "startrail/image/image_io.h"

namespace startrail {

std::vector<FrameOutcome> extract_frame_sequence(const std::vector<std::filesystem::path>& files,
                                                 const ExtractOptions& options,
                                                 const FrameTimeSources& times, unsigned threads,
                                                 const FrameCallback& on_frame) {
  std::vector<FrameOutcome> frames(files.size());
  parallel_for(
      files.size(),
      [&](std::size_t i) {
        FrameOutcome& f = frames[i];
        try {
          const Image image = read_image(files[i]);
          f.width = image.width;
          f.height = image.height;
          if (times.csv_times || times.rate_hz || image.info.time_s) {
            f.time_s = resolve_frame_time(times, files[i], i, image.info);
          } else {
            f.time_s = static_cast<double>(i);
            f.index_time = true;
          }
          f.result = extract_star_points(image, options);
          for (auto& p : f.result.points) {
            p.frame = static_cast<int>(i);
            p.time_s = f.time_s;
          }
          if (on_frame) on_frame(i, image, f.result.points);
          f.ok = true;
        } catch (const Error& e) {
          std::string msg = e.what();
          const std::string name = files[i].string();
          if (msg.find(name) == std::string::npos) msg = name + ": " + msg;
          f.error = msg;
        }
      },
      threads);
  return frames;
}

}  // namespace startrail
