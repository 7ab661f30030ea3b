// JPEG reading with libjpeg(-turbo). libjpeg's default error_exit calls exit(); ours
// longjmps back to decode_jpeg, whose state (including the decompressor) lives in the
// caller's JpegState, so no C++ object is skipped by the jump. Warnings (e.g. corrupt or
// truncated data, which libjpeg would silently pad with grey) are recorded and turned into
// an Error after decoding.
#include <fmt/format.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

struct JpegState {
  jpeg_error_mgr err{};
  std::jmp_buf jump{};
  jpeg_decompress_struct cinfo{};
  char message[JMSG_LENGTH_MAX] = {0};
  char warning[JMSG_LENGTH_MAX] = {0};
  bool warned = false;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::uint32_t width = 0, height = 0;
  bool too_large = false;
  bool bad_colour = false;
  int colour_space = 0;
  std::vector<std::uint8_t> pixels;
};

extern "C" void jpeg_error_exit_cb(j_common_ptr cinfo) {
  // err is the first member of JpegState, so this cast recovers the state.
  auto* st = reinterpret_cast<JpegState*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, st->message);
  std::longjmp(st->jump, 1);
}

extern "C" void jpeg_emit_message_cb(j_common_ptr cinfo, int level) {
  if (level >= 0) return;  // trace messages
  auto* st = reinterpret_cast<JpegState*>(cinfo->err);
  if (!st->warned) (*cinfo->err->format_message)(cinfo, st->warning);
  st->warned = true;
}

extern "C" void jpeg_output_message_cb(j_common_ptr) {}

bool decode_jpeg(JpegState* st) {
  jpeg_decompress_struct* cinfo = &st->cinfo;
  cinfo->err = jpeg_std_error(&st->err);
  st->err.error_exit = jpeg_error_exit_cb;
  st->err.emit_message = jpeg_emit_message_cb;
  st->err.output_message = jpeg_output_message_cb;
  if (setjmp(st->jump)) {
    jpeg_destroy_decompress(cinfo);
    return false;
  }
  jpeg_create_decompress(cinfo);
  cinfo->mem->max_memory_to_use = 1L << 30;
  jpeg_mem_src(cinfo, st->data, static_cast<unsigned long>(st->size));
  jpeg_read_header(cinfo, TRUE);
  st->width = cinfo->image_width;
  st->height = cinfo->image_height;
  if (st->width < 1 || st->height < 1 || st->width > static_cast<unsigned>(kMaxImageSide) ||
      st->height > static_cast<unsigned>(kMaxImageSide) ||
      static_cast<unsigned long long>(st->width) * st->height > kMaxImagePixels) {
    st->too_large = true;
    jpeg_destroy_decompress(cinfo);
    return true;
  }
  st->colour_space = cinfo->jpeg_color_space;
  if (cinfo->jpeg_color_space != JCS_GRAYSCALE && cinfo->jpeg_color_space != JCS_YCbCr &&
      cinfo->jpeg_color_space != JCS_RGB) {
    st->bad_colour = true;
    jpeg_destroy_decompress(cinfo);
    return true;
  }
  cinfo->out_color_space = JCS_GRAYSCALE;  // luma: BT.601 Y (YCbCr's Y channel)
  jpeg_start_decompress(cinfo);
  if (cinfo->output_components != 1) {
    st->bad_colour = true;
    jpeg_destroy_decompress(cinfo);
    return true;
  }
  st->pixels.resize(static_cast<std::size_t>(st->width) * st->height);
  while (cinfo->output_scanline < cinfo->output_height) {
    JSAMPROW row = st->pixels.data() + static_cast<std::size_t>(cinfo->output_scanline) * st->width;
    jpeg_read_scanlines(cinfo, &row, 1);
  }
  jpeg_finish_decompress(cinfo);
  jpeg_destroy_decompress(cinfo);
  return true;
}

}  // namespace

namespace detail {

Image read_jpeg(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  auto st = std::make_unique<JpegState>();
  st->data = bytes.data();
  st->size = bytes.size();
  if (!decode_jpeg(st.get())) {
    throw Error(fmt::format("cannot read JPEG '{}': {}", path.string(), st->message));
  }
  if (st->too_large) check_image_size(path, st->width, st->height);
  if (st->bad_colour) {
    throw Error(
        fmt::format("cannot read JPEG '{}': unsupported colour space {} (expected grey, "
                    "YCbCr or RGB)",
                    path.string(), st->colour_space));
  }
  if (st->warned) {
    throw Error(fmt::format("cannot read JPEG '{}': corrupt or truncated data: {}", path.string(),
                            st->warning));
  }
  Image image(static_cast<int>(st->width), static_cast<int>(st->height), kUninitialized);
  std::copy(st->pixels.begin(), st->pixels.end(), image.data.begin());
  image.info.bit_depth = 8;
  image.info.saturation = 255.0;
  return image;
}

}  // namespace detail
}  // namespace startrail
