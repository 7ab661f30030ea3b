#include <fmt/format.h>

#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"

namespace startrail::detail {
Image read_tiff(const std::filesystem::path& path) {
  throw Error(fmt::format("'{}': TIFF reading not implemented yet", path.string()));
}
Image read_jpeg(const std::filesystem::path& path, const std::vector<std::uint8_t>&) {
  throw Error(fmt::format("'{}': JPEG reading not implemented yet", path.string()));
}
Image read_pnm(const std::filesystem::path& path, const std::vector<std::uint8_t>&) {
  throw Error(fmt::format("'{}': PNM reading not implemented yet", path.string()));
}
}  // namespace startrail::detail
