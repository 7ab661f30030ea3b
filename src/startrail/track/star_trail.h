#pragma once
// The "star trail" picture: all frames superimposed, for a person to look at.
// - From images: the pixel-wise maximum over the frames (every star leaves its trail),
//   display-stretched to grey; trajectories may be drawn on top.
// - From trajectories alone: each trajectory as a coloured polyline on black, a dot at
//   each point, colours by id (golden-ratio hues, so neighbours differ).
// Pixel convention: x right, y down, (0, 0) the centre of the top-left pixel.
#include <filesystem>
#include <vector>

#include "startrail/image/image.h"
#include "startrail/image/render_png.h"
#include "startrail/track/trajectory.h"

namespace startrail {

struct StarTrailOptions {
  // Picture size, px; 0 = the background image's size, else from the points
  // (largest coordinate + 1, at least 16, at most 8192).
  int width = 0;
  int height = 0;
  // Draw the trajectories over a background (with a background they are off by default).
  bool draw_trajectories = true;
  // Mark each point with a 3 × 3 dot.
  bool draw_points = true;
  StretchOptions stretch;  // display stretch of the background
};

// Regular files of `dir` whose content is a recognised image format, sorted by file name.
// Throws Error if dir is not a folder or holds no image.
std::vector<std::filesystem::path> list_image_files(const std::filesystem::path& dir);

// Pixel-wise maximum of the images (all of the same size; Error naming the first file that
// differs). Throws Error for an empty list.
Image max_stack(const std::vector<std::filesystem::path>& frames);

// Colour of a trajectory id.
Rgb trajectory_colour(int id);

// The picture. With `background` (e.g. max_stack), it is stretched to grey and the
// trajectories drawn only if options.draw_trajectories.
RgbImage render_star_trail(const std::vector<Trajectory>& trajectories,
                           const StarTrailOptions& options = {}, const Image* background = nullptr);

}  // namespace startrail
