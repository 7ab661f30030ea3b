#include "startrail/extract/overlay.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace startrail {

IndexedImage render_extraction_overlay(const Image& image, const std::vector<StarPoint>& points) {
  IndexedImage pic;
  render_extraction_overlay(image, points, pic);
  return pic;
}

void render_extraction_overlay(const Image& image, const std::vector<StarPoint>& points,
                               IndexedImage& pic) {
  render_grey_indexed(image, pic);
  const std::uint8_t green = pic.colour_index(kGreen);
  const std::uint8_t yellow = pic.colour_index(kYellow);
  const std::uint8_t magenta = pic.colour_index(kMagenta);
  const std::uint8_t cyan = pic.colour_index(kCyan);
  for (const auto& p : points) {
    const double r = std::max(4.0, 2.0 * std::sqrt(p.pixels / std::numbers::pi) + 2.0);
    std::uint8_t colour = green;
    if (p.flags & kFlagSaturated) colour = yellow;
    if (p.flags & kFlagBlended) colour = magenta;
    draw_circle(pic, p.x, p.y, r, colour);
    draw_circle(pic, p.x, p.y, r + 1.0, colour);
    if (p.flags & kFlagStreak) {
      const double dx = 0.5 * p.streak_length * std::cos(p.streak_angle);
      const double dy = 0.5 * p.streak_length * std::sin(p.streak_angle);
      draw_line(pic, p.x - dx, p.y - dy, p.x + dx, p.y + dy, cyan);
    }
  }
}

}  // namespace startrail
