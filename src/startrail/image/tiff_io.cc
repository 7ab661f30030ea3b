// TIFF reading with libtiff. libtiff reports errors through handlers (no longjmp); ours are
// per-file (TIFFOpenOptions), collect the message and keep libtiff from printing.
#include <fmt/format.h>
#include <tiffio.h>

#include <cfloat>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/tiff_direct.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

struct TiffMessages {
  std::string error;
};

extern "C" int tiff_error_cb(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  auto* m = static_cast<TiffMessages*>(user);
  if (m && m->error.empty()) {
    char buf[512];
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    m->error = module && *module ? fmt::format("{}: {}", module, buf) : std::string(buf);
  }
  return 1;  // handled: do not call libtiff's global (printing) handler
}
extern "C" int tiff_warning_cb(TIFF*, void*, const char*, const char*, va_list) { return 1; }

struct TiffCloser {
  TIFF* t = nullptr;
  ~TiffCloser() {
    if (t) TIFFClose(t);
  }
};

struct OptionsFree {
  TIFFOpenOptions* o = nullptr;
  ~OptionsFree() {
    if (o) TIFFOpenOptionsFree(o);
  }
};

// The file's bytes, read with one read() and handed to libtiff as its "mapped" file:
// libtiff then copies an uncompressed strip straight out of it, instead of reading it with
// one syscall per 8 KiB (file I/O) or taking a page fault per page (mmap).
struct MemoryFile {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::size_t pos = 0;
};

extern "C" tmsize_t tiff_mem_read(thandle_t h, void* buf, tmsize_t n) {
  auto* m = static_cast<MemoryFile*>(h);
  const std::size_t size = m->size;
  const std::size_t k =
      m->pos >= size ? 0 : std::min<std::size_t>(static_cast<std::size_t>(n), size - m->pos);
  if (k > 0) std::memcpy(buf, m->data + m->pos, k);
  m->pos += k;
  return static_cast<tmsize_t>(k);
}
extern "C" tmsize_t tiff_mem_write(thandle_t, void*, tmsize_t) { return 0; }
extern "C" toff_t tiff_mem_seek(thandle_t h, toff_t off, int whence) {
  auto* m = static_cast<MemoryFile*>(h);
  const std::uint64_t size = m->size;
  std::uint64_t base = whence == SEEK_CUR ? m->pos : whence == SEEK_END ? size : 0;
  // toff_t is unsigned: a negative relative offset arrives as its two's complement.
  const std::uint64_t to = base + off;
  if (whence != SEEK_SET && whence != SEEK_CUR && whence != SEEK_END) return ~toff_t{0};
  m->pos = static_cast<std::size_t>(to);
  return to;
}
extern "C" int tiff_mem_close(thandle_t) { return 0; }
extern "C" toff_t tiff_mem_size(thandle_t h) { return static_cast<MemoryFile*>(h)->size; }
extern "C" int tiff_mem_map(thandle_t h, void** base, toff_t* size) {
  auto* m = static_cast<MemoryFile*>(h);
  *base = const_cast<std::uint8_t*>(m->data);
  *size = m->size;
  return 1;
}
extern "C" void tiff_mem_unmap(thandle_t, void*, toff_t) {}

template <typename T>
void convert_samples(const std::uint8_t* src, std::size_t stride, float* dst, std::size_t n) {
  if (stride == 1) {  // one sample per pixel: a contiguous loop the compiler vectorises
    for (std::size_t i = 0; i < n; ++i) {
      T v;
      std::memcpy(&v, src + i * sizeof(T), sizeof(T));
      dst[i] = static_cast<float>(v);
    }
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, src + i * stride * sizeof(T), sizeof(T));
    dst[i] = static_cast<float>(v);
  }
}

// The picture as it is meant to be seen (TIFF 6.0 Orientation tag): stored pixel (c, r) goes
// to visual (X, Y); orientations 5..8 swap width and height.
Image reorient(const Image& in, std::uint16_t orientation) {
  if (orientation < 2 || orientation > 8) return in;
  const int W = in.width, H = in.height;
  const bool swap = orientation >= 5;
  Image out(swap ? H : W, swap ? W : H);
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      int X = c, Y = r;
      switch (orientation) {
        case ORIENTATION_TOPRIGHT:
          X = W - 1 - c;
          break;
        case ORIENTATION_BOTRIGHT:
          X = W - 1 - c;
          Y = H - 1 - r;
          break;
        case ORIENTATION_BOTLEFT:
          Y = H - 1 - r;
          break;
        case ORIENTATION_LEFTTOP:
          X = r;
          Y = c;
          break;
        case ORIENTATION_RIGHTTOP:
          X = H - 1 - r;
          Y = c;
          break;
        case ORIENTATION_RIGHTBOT:
          X = H - 1 - r;
          Y = W - 1 - c;
          break;
        case ORIENTATION_LEFTBOT:
          X = r;
          Y = W - 1 - c;
          break;
        default:
          break;
      }
      out.at(X, Y) = in.at(c, r);
    }
  }
  return out;
}

constexpr tmsize_t kMaxChunkBytes = tmsize_t{1} << 28;  // one strip or tile

}  // namespace

namespace detail {

Image read_tiff(const fs::path& path) {
  // Reused by the thread across frames: no page faults for a fresh buffer per frame.
  thread_local std::vector<std::uint8_t> file_bytes;
  const std::size_t file_size = read_file_bytes(path, file_bytes);
  Image image;
  if (read_tiff_direct(path, file_bytes.data(), file_size, image)) return image;
  return read_tiff_libtiff(path, file_bytes.data(), file_size);
}

Image read_tiff_libtiff(const fs::path& path, const std::uint8_t* file, std::size_t size) {
  TiffMessages messages;
  OptionsFree opts{TIFFOpenOptionsAlloc()};
  if (!opts.o) throw Error(fmt::format("'{}': out of memory opening TIFF", path.string()));
  TIFFOpenOptionsSetErrorHandlerExtR(opts.o, tiff_error_cb, &messages);
  TIFFOpenOptionsSetWarningHandlerExtR(opts.o, tiff_warning_cb, nullptr);
  TIFFOpenOptionsSetMaxSingleMemAlloc(opts.o, kMaxChunkBytes);
  MemoryFile memory{file, size, 0};
  TiffCloser tif{TIFFClientOpenExt(path.c_str(), "r", &memory, tiff_mem_read, tiff_mem_write,
                                   tiff_mem_seek, tiff_mem_close, tiff_mem_size, tiff_mem_map,
                                   tiff_mem_unmap, opts.o)};
  auto fail = [&](const std::string& what) -> Error {
    return Error(fmt::format("cannot read TIFF '{}': {}{}{}", path.string(), what,
                             messages.error.empty() ? "" : ": ", messages.error));
  };
  if (!tif.t) throw fail("not a readable TIFF file");
  TIFF* t = tif.t;

  std::uint32_t w = 0, h = 0;
  if (!TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w) || !TIFFGetField(t, TIFFTAG_IMAGELENGTH, &h)) {
    throw fail("missing image width or length");
  }
  check_image_size(path, w, h);
  std::uint16_t spp = 1, bps = 1, format = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG;
  std::uint16_t photometric = 0;
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bps);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &format);
  TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &planar);
  if (!TIFFGetField(t, TIFFTAG_PHOTOMETRIC, &photometric)) {
    photometric = spp >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK;
  }
  if (spp < 1 || spp > 16) throw fail(fmt::format("unsupported samples per pixel {}", spp));
  const bool is_float = format == SAMPLEFORMAT_IEEEFP;
  const bool is_int = format == SAMPLEFORMAT_INT;
  if (!(format == SAMPLEFORMAT_UINT || is_int || is_float) ||
      !(bps == 8 || bps == 16 || bps == 32 || (bps == 64 && is_float)) || (is_float && bps < 32)) {
    throw fail(
        fmt::format("unsupported sample type ({} bits, sample format {}); expected 8/16/32-"
                    "bit integer or 32/64-bit float",
                    bps, format));
  }
  if (planar != PLANARCONFIG_CONTIG && planar != PLANARCONFIG_SEPARATE) {
    throw fail(fmt::format("unsupported planar configuration {}", planar));
  }
  int ncolour = 1;
  switch (photometric) {
    case PHOTOMETRIC_MINISBLACK:
      break;
    case PHOTOMETRIC_MINISWHITE:
      if (is_float || is_int) throw fail("min-is-white is supported for unsigned samples only");
      break;
    case PHOTOMETRIC_RGB:
      ncolour = 3;
      break;
    default:
      throw fail(fmt::format("unsupported photometric interpretation {} (expected grey or RGB)",
                             photometric));
  }
  if (spp < ncolour) throw fail(fmt::format("RGB image with {} samples per pixel", spp));

  const std::size_t W = w, H = h;
  const std::size_t bytes = bps / 8u;
  // The pixels (every one set below) are allocated once the first strip or tile has been
  // decoded: a small file may claim a huge image whose first strip then fails to decode
  // (allocating and freeing 3 × 1 GB for it took > 10 s under ASan; found by fuzzing).
  Image image;
  std::vector<std::unique_ptr<float[]>> extra_planes(static_cast<std::size_t>(ncolour - 1));
  auto allocate = [&] {
    if (!image.empty()) return;
    image = Image(static_cast<int>(w), static_cast<int>(h), kUninitialized);
    for (auto& plane : extra_planes) plane.reset(new float[W * H]);
  };
  auto plane_data = [&](int c) -> float* {
    return c == 0 ? image.data.data() : extra_planes[static_cast<std::size_t>(c - 1)].get();
  };
  // Converter for this sample type, chosen once: n samples `stride` samples apart.
  using Convert = void (*)(const std::uint8_t*, std::size_t, float*, std::size_t);
  Convert convert = nullptr;
  if (is_float) {
    convert = bps == 32 ? &convert_samples<float> : &convert_samples<double>;
  } else if (is_int) {
    convert = bps == 8    ? &convert_samples<std::int8_t>
              : bps == 16 ? &convert_samples<std::int16_t>
                          : &convert_samples<std::int32_t>;
  } else {
    convert = bps == 8    ? &convert_samples<std::uint8_t>
              : bps == 16 ? &convert_samples<std::uint16_t>
                          : &convert_samples<std::uint32_t>;
  }
  // Copies a decoded chunk (rows r0.., columns c0.., chunk_w pixels per buffer row) of plane
  // `plane` (separate planes) or of all colour samples (contiguous).
  const bool separate = planar == PLANARCONFIG_SEPARATE && spp > 1;
  const std::size_t px_samples = separate ? 1 : spp;
  auto put_chunk = [&](const std::uint8_t* buf, std::size_t r0, std::size_t nrows, std::size_t c0,
                       std::size_t ncols, std::size_t chunk_w, int plane) {
    allocate();
    if (c0 >= W) return;
    const std::size_t n = std::min(ncols, W - c0);
    for (std::size_t r = 0; r < nrows && r0 + r < H; ++r) {
      const std::uint8_t* row = buf + r * chunk_w * px_samples * bytes;
      const std::size_t idx = (r0 + r) * W + c0;
      if (separate) {
        if (plane < ncolour) convert(row, 1, plane_data(plane) + idx, n);
      } else {
        for (int k = 0; k < ncolour; ++k) {
          convert(row + static_cast<std::size_t>(k) * bytes, px_samples, plane_data(k) + idx, n);
        }
      }
    }
  };
  const int nplanes = separate ? std::min<int>(spp, ncolour) : 1;
  // Chunk buffer, reused by the thread across frames (libtiff fills it; a fresh buffer of
  // megabytes per frame costs its page faults every time).
  thread_local std::vector<std::uint8_t> chunk;
  struct ChunkBuffer {
    std::vector<std::uint8_t>& v;
    void reset_size(std::size_t n) {
      if (v.size() < n) v.resize(n);
    }
    std::uint8_t* get() { return v.data(); }
  } buf{chunk};
  if (TIFFIsTiled(t)) {
    std::uint32_t tw = 0, th = 0;
    if (!TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw) || !TIFFGetField(t, TIFFTAG_TILELENGTH, &th) ||
        tw == 0 || th == 0) {
      throw fail("tiled image without tile size");
    }
    const tmsize_t tsize = TIFFTileSize(t);
    const std::size_t need = static_cast<std::size_t>(tw) * th * px_samples * bytes;
    if (tsize <= 0 || tsize > kMaxChunkBytes || static_cast<std::size_t>(tsize) < need) {
      throw fail(fmt::format("bad tile size {} x {}", tw, th));
    }
    buf.reset_size(static_cast<std::size_t>(tsize));
    for (int p = 0; p < nplanes; ++p) {
      for (std::uint32_t ty = 0; ty < h; ty += th) {
        for (std::uint32_t tx = 0; tx < w; tx += tw) {
          const auto s = static_cast<std::uint16_t>(p);
          if (TIFFReadTile(t, buf.get(), tx, ty, 0, s) < 0) {
            throw fail(fmt::format("cannot decode tile at x={}, y={}", tx, ty));
          }
          put_chunk(buf.get(), ty, th, tx, tw, tw, p);
        }
      }
    }
  } else {
    std::uint32_t rps = 0;
    TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rps);
    if (rps == 0 || rps > h) rps = h;
    const tmsize_t ssize = TIFFStripSize(t);
    if (ssize <= 0 || ssize > kMaxChunkBytes) throw fail("bad strip size");
    buf.reset_size(static_cast<std::size_t>(ssize));
    const std::uint32_t strips_per_plane = (h + rps - 1) / rps;
    const std::size_t row_bytes = W * px_samples * bytes;
    for (int p = 0; p < nplanes; ++p) {
      for (std::uint32_t s = 0; s < strips_per_plane; ++s) {
        const std::uint32_t strip = static_cast<std::uint32_t>(p) * strips_per_plane + s;
        const std::size_t r0 = static_cast<std::size_t>(s) * rps;
        const std::size_t nrows = std::min<std::size_t>(rps, H - r0);
        const tmsize_t got = TIFFReadEncodedStrip(t, strip, buf.get(), ssize);
        if (got < 0 || static_cast<std::size_t>(got) < nrows * row_bytes) {
          throw fail(fmt::format("cannot decode strip {} (rows {}..{}){}", strip, r0,
                                 r0 + nrows - 1, got >= 0 ? " (strip is short)" : ""));
        }
        put_chunk(buf.get(), r0, nrows, 0, W, W, p);
      }
    }
  }

  allocate();  // (every image has a strip or tile: already done)
  if (ncolour == 3) {
    float* g = image.data.data();
    const float* gr = extra_planes[0].get();
    const float* b = extra_planes[1].get();
    for (std::size_t i = 0; i < W * H; ++i) g[i] = luma601(g[i], gr[i], b[i]);
  }
  double maxv = FLT_MAX;
  if (!is_float) {
    maxv = is_int ? static_cast<double>((std::uint64_t{1} << (bps - 1)) - 1)
                  : static_cast<double>((std::uint64_t{1} << bps) - 1);
  }
  if (photometric == PHOTOMETRIC_MINISWHITE) {
    const auto m = static_cast<float>(maxv);
    for (float& v : image.data) v = m - v;
  }
  std::uint16_t orientation = ORIENTATION_TOPLEFT;
  TIFFGetFieldDefaulted(t, TIFFTAG_ORIENTATION, &orientation);
  if (orientation != ORIENTATION_TOPLEFT) image = reorient(image, orientation);
  image.info.bit_depth = bps;
  image.info.saturation = maxv;
  if (is_float) check_finite(path, image);
  return image;
}

}  // namespace detail
}  // namespace startrail
