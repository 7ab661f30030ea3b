// The direct PNG decoder: chunks walked here, CRCs and the zlib stream checked by libdeflate,
// the rows unfiltered here. Anything it is not sure to decode as libpng would is declined.
#include "startrail/image/png_direct.h"

#include <libdeflate.h>

#include <cstring>
#include <memory>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"

namespace startrail::detail {

namespace {

std::uint32_t read_u32_be(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

bool is_type(const std::uint8_t* t, const char* name) { return std::memcmp(t, name, 4) == 0; }

bool letters(const std::uint8_t* t) {
  for (int i = 0; i < 4; ++i)
    if (!((t[i] >= 'A' && t[i] <= 'Z') || (t[i] >= 'a' && t[i] <= 'z'))) return false;
  return true;
}

struct Chunk {
  const std::uint8_t* type = nullptr;
  const std::uint8_t* data = nullptr;
  std::uint32_t length = 0;
};

// The chunks of a PNG in file order; next() is false at the end of the data or at a chunk
// that is truncated, has a bad CRC or a bad type.
class ChunkReader {
 public:
  explicit ChunkReader(const std::vector<std::uint8_t>& bytes)
      : b_(bytes.data()), n_(bytes.size()) {}
  bool next(Chunk& c) {
    if (n_ - pos_ < 12) return false;
    const std::uint32_t len = read_u32_be(b_ + pos_);
    if (len > 0x7fffffffu || len > n_ - pos_ - 12) return false;
    const std::uint8_t* type = b_ + pos_ + 4;
    if (!letters(type)) return false;
    const std::uint32_t crc = read_u32_be(type + 4 + len);
    if (libdeflate_crc32(0, type, std::size_t{len} + 4) != crc) return false;
    c = {type, type + 4, len};
    pos_ += std::size_t{len} + 12;
    return true;
  }
  std::size_t position() const { return pos_; }
  void set_position(std::size_t pos) { pos_ = pos; }
  void skip_signature() { pos_ = 8; }

 private:
  const std::uint8_t* b_;
  std::size_t n_;
  std::size_t pos_ = 0;
};

// The Paeth predictor's choice made without branches: on a noisy sky the branches of the
// textbook form are mispredicted about half the time, which made it 3x slower than this
// (1024² RGB, noisy residuals). `pa` does not depend on the left byte, so it is off the
// pixel-to-pixel chain of dependencies.
inline int abs_int(int v) {
  const int m = v >> 31;
  return (v ^ m) - m;
}

template <std::size_t BPP>
void unpaeth_row_scalar(std::uint8_t* cur, const std::uint8_t* prev, std::size_t n) {
  int left[BPP] = {}, upper_left[BPP] = {};
  for (std::size_t i = 0; i < n; i += BPP)
    for (std::size_t k = 0; k < BPP; ++k) {
      const int a = left[k], b = prev[i + k], c = upper_left[k];
      const int b_c = b - c, a_c = a - c;
      const int pa = abs_int(b_c), pb = abs_int(a_c), pc = abs_int(b_c + a_c);
      const int not_a = -static_cast<int>((pa > pb) | (pa > pc));  // all ones: b or c
      const int use_c = -static_cast<int>(pb > pc);
      const int b_or_c = b ^ ((b ^ c) & use_c);
      const int pred = a ^ ((a ^ b_or_c) & not_a);
      left[k] = (cur[i + k] + pred) & 0xff;
      cur[i + k] = static_cast<std::uint8_t>(left[k]);
      upper_left[k] = b;
    }
}

#if defined(__SSE2__)
// The same, one pixel's bytes in the 16-bit lanes of one SSE2 register: one chain per pixel
// instead of one per byte (3–8x faster than the scalar form for 3–8 bytes a pixel). Each
// step moves W bytes; the lanes past BPP carry the next pixel's bytes through unchanged.
template <std::size_t BPP>
void unpaeth_row_sse2(std::uint8_t* cur, const std::uint8_t* prev, std::size_t n) {
  static_assert(BPP >= 3 && BPP <= 8);
  constexpr std::size_t W = BPP <= 4 ? 4 : 8;
  const __m128i zero = _mm_setzero_si128();
  alignas(16) std::uint16_t lanes[8] = {};
  for (std::size_t k = 0; k < BPP; ++k) lanes[k] = 0xff;
  const __m128i pixel = _mm_load_si128(reinterpret_cast<const __m128i*>(lanes));
  const __m128i low_byte = _mm_set1_epi16(0xff);
  auto load = [&](const std::uint8_t* p) {
    std::uint64_t v = 0;
    std::memcpy(&v, p, W);
    return _mm_unpacklo_epi8(_mm_cvtsi64_si128(static_cast<long long>(v)), zero);
  };
  auto abs16 = [&](__m128i v) { return _mm_max_epi16(v, _mm_sub_epi16(zero, v)); };
  auto select = [](__m128i mask, __m128i if_set, __m128i if_clear) {
    return _mm_or_si128(_mm_and_si128(mask, if_set), _mm_andnot_si128(mask, if_clear));
  };
  __m128i a = zero, c = zero;
  auto step = [&](std::uint8_t* cp, const std::uint8_t* pp) {
    const __m128i b = load(pp), x = load(cp);
    const __m128i b_c = _mm_sub_epi16(b, c), a_c = _mm_sub_epi16(a, c);
    const __m128i pa = abs16(b_c), pb = abs16(a_c), pc = abs16(_mm_add_epi16(b_c, a_c));
    const __m128i not_a = _mm_or_si128(_mm_cmpgt_epi16(pa, pb), _mm_cmpgt_epi16(pa, pc));
    const __m128i b_or_c = select(_mm_cmpgt_epi16(pb, pc), c, b);
    const __m128i pred = _mm_and_si128(select(not_a, b_or_c, a), pixel);
    const __m128i sum = _mm_and_si128(_mm_add_epi16(x, pred), low_byte);
    a = _mm_and_si128(sum, pixel);
    c = _mm_and_si128(b, pixel);
    const auto out = static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_packus_epi16(sum, zero)));
    std::memcpy(cp, &out, W);
  };
  std::size_t i = 0;
  for (; i + W <= n; i += BPP) step(cur + i, prev + i);
  for (; i < n; i += BPP) {  // the last pixel, through a copy: W bytes would pass the row's end
    std::uint8_t c8[8] = {}, p8[8] = {};
    std::memcpy(c8, cur + i, BPP);
    std::memcpy(p8, prev + i, BPP);
    step(c8, p8);
    std::memcpy(cur + i, c8, BPP);
  }
}
#endif

template <std::size_t BPP>
void unpaeth_row(std::uint8_t* cur, const std::uint8_t* prev, std::size_t n) {
#if defined(__SSE2__)
  if constexpr (BPP >= 3) {
    unpaeth_row_sse2<BPP>(cur, prev, n);
    return;
  }
#endif
  unpaeth_row_scalar<BPP>(cur, prev, n);
}

// PNG's five filters undone in place; `prev` is the previous unfiltered row (nullptr for the
// first: a row of zeros). BPP is the distance to the left neighbour in bytes. The left bytes
// are carried in registers, pixel to pixel: the filters' chain of dependencies then costs no
// store-to-load round trip per byte.
template <std::size_t BPP>
bool unfilter_row(int type, std::uint8_t* cur, const std::uint8_t* prev, std::size_t n) {
  std::uint8_t left[BPP] = {};
  switch (type) {
    case 0:
      return true;
    case 1:
      for (std::size_t i = 0; i < n; i += BPP)
        for (std::size_t k = 0; k < BPP; ++k)
          cur[i + k] = left[k] = static_cast<std::uint8_t>(cur[i + k] + left[k]);
      return true;
    case 2:
      if (prev)
        for (std::size_t i = 0; i < n; ++i) cur[i] = static_cast<std::uint8_t>(cur[i] + prev[i]);
      return true;
    case 3:
      for (std::size_t i = 0; i < n; i += BPP)
        for (std::size_t k = 0; k < BPP; ++k) {
          const int up = prev ? prev[i + k] : 0;
          cur[i + k] = left[k] = static_cast<std::uint8_t>(cur[i + k] + ((left[k] + up) >> 1));
        }
      return true;
    case 4:
      if (!prev) {  // up and upper-left are 0: the Paeth predictor is the left byte
        for (std::size_t i = 0; i < n; i += BPP)
          for (std::size_t k = 0; k < BPP; ++k)
            cur[i + k] = left[k] = static_cast<std::uint8_t>(cur[i + k] + left[k]);
        return true;
      }
      unpaeth_row<BPP>(cur, prev, n);
      return true;
    default:
      return false;
  }
}

bool unfilter_row(std::size_t bpp, int type, std::uint8_t* cur, const std::uint8_t* prev,
                  std::size_t n) {
  switch (bpp) {
    case 1:
      return unfilter_row<1>(type, cur, prev, n);
    case 2:
      return unfilter_row<2>(type, cur, prev, n);
    case 3:
      return unfilter_row<3>(type, cur, prev, n);
    case 4:
      return unfilter_row<4>(type, cur, prev, n);
    case 6:
      return unfilter_row<6>(type, cur, prev, n);
    case 8:
      return unfilter_row<8>(type, cur, prev, n);
    default:
      return false;
  }
}

struct Luma601Tables {
  float r[256], g[256], b[256];
  Luma601Tables() {
    for (int v = 0; v < 256; ++v) {
      r[v] = luma601(static_cast<float>(v), 0.0f, 0.0f);
      g[v] = luma601(0.0f, static_cast<float>(v), 0.0f);
      b[v] = luma601(0.0f, 0.0f, static_cast<float>(v));
    }
  }
};

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

}  // namespace

void convert_png_row(const std::uint8_t* row, int channels, bool colour, int bit_depth,
                     bool big_endian, std::uint32_t width, float* dst) {
  const std::size_t step = static_cast<std::size_t>(channels);
  if (bit_depth == 8) {
    if (!colour) {
      for (std::uint32_t x = 0; x < width; ++x) dst[x] = row[x * step];
    } else {
      // The three products of luma601 looked up: the same floats (the table holds each
      // product as luma601 rounds it, summed in its order), 1.8x faster than converting
      // and multiplying every sample.
      static const Luma601Tables t;
      for (std::uint32_t x = 0; x < width; ++x) {
        const std::uint8_t* p = row + x * step;
        dst[x] = (t.r[p[0]] + t.g[p[1]]) + t.b[p[2]];
      }
    }
    return;
  }
  auto sample = [&](std::size_t i) {
    std::uint16_t v;
    if (big_endian) {
      v = static_cast<std::uint16_t>((row[2 * i] << 8) | row[2 * i + 1]);
    } else {
      std::memcpy(&v, row + 2 * i, 2);
    }
    return static_cast<float>(v);
  };
  for (std::uint32_t x = 0; x < width; ++x) {
    const std::size_t i = x * step;
    dst[x] = colour ? luma601(sample(i), sample(i + 1), sample(i + 2)) : sample(i);
  }
}

bool read_png_direct(const std::vector<std::uint8_t>& bytes, Image& image) {
  static constexpr std::uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kSignature, 8) != 0) return false;
  ChunkReader chunks(bytes);
  chunks.skip_signature();
  Chunk c;
  if (!chunks.next(c) || !is_type(c.type, "IHDR") || c.length != 13) return false;
  const std::uint32_t width = read_u32_be(c.data), height = read_u32_be(c.data + 4);
  const int bit_depth = c.data[8], colour_type = c.data[9];
  if (c.data[10] != 0 || c.data[11] != 0 || c.data[12] != 0) return false;  // not interlaced
  if (bit_depth != 8 && bit_depth != 16) return false;
  int channels = 0;
  switch (colour_type) {
    case 0:
      channels = 1;
      break;  // grey
    case 2:
      channels = 3;
      break;  // RGB
    case 4:
      channels = 2;
      break;  // grey + alpha
    case 6:
      channels = 4;
      break;  // RGBA
    default:
      return false;  // palette, or invalid
  }
  if (width < 1 || height < 1 || width > static_cast<std::uint32_t>(kMaxImageSide) ||
      height > static_cast<std::uint32_t>(kMaxImageSide) ||
      std::uint64_t{width} * height > static_cast<std::uint64_t>(kMaxImagePixels)) {
    return false;
  }

  // The IDAT chunks must be consecutive; the file must reach IEND. First a pass that checks
  // the chunks and sizes the compressed stream.
  const std::size_t chunks_start = chunks.position();
  std::size_t idat_chunks = 0, idat_bytes = 0;
  const std::uint8_t* first_idat = nullptr;
  int idat_state = 0;  // 0 none yet, 1 in the IDAT run, 2 after it
  bool ended = false;
  while (chunks.next(c)) {
    if (is_type(c.type, "IDAT")) {
      if (idat_state == 2) return false;
      idat_state = 1;
      if (c.length == 0) continue;
      if (!first_idat) first_idat = c.data;
      ++idat_chunks;
      idat_bytes += c.length;
      continue;
    }
    if (idat_state == 1) idat_state = 2;
    if (is_type(c.type, "IEND")) {
      if (c.length != 0) return false;
      ended = true;
      break;
    }
    if (!(c.type[0] & 0x20)) return false;  // IHDR again, PLTE, or an unknown critical chunk
  }
  if (!ended || !first_idat) return false;
  // A stream split over several chunks (libpng writes 8 KB ones) is joined in a buffer that
  // this thread keeps: no allocation and no page faults after the first frame.
  static thread_local std::vector<std::uint8_t> joined;
  const std::uint8_t* in = first_idat;
  if (idat_chunks > 1) {
    if (joined.size() < idat_bytes) joined.resize(idat_bytes);
    std::uint8_t* dst = joined.data();
    ChunkReader again(bytes);
    again.set_position(chunks_start);
    while (again.next(c) && !is_type(c.type, "IEND"))
      if (is_type(c.type, "IDAT") && c.length > 0) {
        std::memcpy(dst, c.data, c.length);
        dst += c.length;
      }
    in = joined.data();
  }

  const std::size_t bytes_per_sample = static_cast<std::size_t>(bit_depth / 8);
  const std::size_t bpp = static_cast<std::size_t>(channels) * bytes_per_sample;
  const std::size_t rowbytes = std::size_t{width} * bpp;
  const std::size_t stride = rowbytes + 1;
  const std::size_t expected = stride * height;
  const std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> inflater(
      libdeflate_alloc_decompressor());
  if (!inflater) return false;
  // The filtered rows are inflated into the end of the image's own float buffer when they fit
  // (up to 3 bytes a pixel: 8-bit grey and RGB, 16-bit grey): each row is copied out before
  // its floats are written, and float row y ends before filtered row y + 1 begins.
  Image out(static_cast<int>(width), static_cast<int>(height), kUninitialized);
  const std::size_t image_bytes = out.data.size() * sizeof(float);
  std::unique_ptr<std::uint8_t[]> separate;
  std::uint8_t* raw = nullptr;
  if (stride <= 4 * std::size_t{width}) {
    raw = reinterpret_cast<std::uint8_t*>(out.data.data()) + (image_bytes - expected);
  } else {
    separate = std::make_unique_for_overwrite<std::uint8_t[]>(expected);
    raw = separate.get();
  }
  std::size_t consumed = 0;
  // Exactly `expected` bytes out and the whole stream in, its Adler-32 checked: otherwise
  // libpng's answer (an error, or a warning and an image) is the one to give.
  if (libdeflate_zlib_decompress_ex(inflater.get(), in, idat_bytes, raw, expected, &consumed,
                                    nullptr) != LIBDEFLATE_SUCCESS ||
      consumed != idat_bytes) {
    return false;
  }
  const auto rows = std::make_unique_for_overwrite<std::uint8_t[]>(2 * rowbytes);
  std::uint8_t* cur = rows.get();
  std::uint8_t* prev = rows.get() + rowbytes;
  for (std::uint32_t y = 0; y < height; ++y) {
    const std::uint8_t* filtered = raw + y * stride;
    std::memcpy(cur, filtered + 1, rowbytes);
    if (!unfilter_row(bpp, filtered[0], cur, y ? prev : nullptr, rowbytes)) return false;
    convert_png_row(cur, channels, channels >= 3, bit_depth, true, width,
                    out.data.data() + std::size_t{y} * width);
    std::swap(cur, prev);
  }
  out.info.bit_depth = bit_depth;
  out.info.saturation = bit_depth == 16 ? 65535.0 : 255.0;
  image = std::move(out);
  return true;
}

}  // namespace startrail::detail
