// The direct TIFF reader (see tiff_direct.h). TIFF 6.0: an 8-byte header ("II" or "MM", 42,
// the first IFD's offset), an IFD of 12-byte entries (tag, type, count, value or offset; a
// value of at most 4 bytes is stored in the entry itself, §2), the pixels in strips at
// StripOffsets (§3). Only the first IFD is read, as libtiff's reader does. Anything this file
// does not handle exactly as the libtiff path does makes the reader decline, never guess.
#include "startrail/image/tiff_direct.h"

#include <cfloat>
#include <cstring>
#include <optional>
#include <vector>

#include "startrail/image/image_io_detail.h"

namespace startrail::detail {
namespace fs = std::filesystem;

// Named (not anonymous): the unity builds put this file and tiff_io.cc in one translation unit.
namespace tiff_direct_impl {

enum Tag : std::uint16_t {
  kNewSubfileType = 254,
  kImageWidth = 256,
  kImageLength = 257,
  kBitsPerSample = 258,
  kCompression = 259,
  kPhotometric = 262,
  kFillOrder = 266,
  kDocumentName = 269,
  kImageDescription = 270,
  kMake = 271,
  kModel = 272,
  kStripOffsets = 273,
  kOrientation = 274,
  kSamplesPerPixel = 277,
  kRowsPerStrip = 278,
  kStripByteCounts = 279,
  kXResolution = 282,
  kYResolution = 283,
  kPlanarConfig = 284,
  kPageName = 285,
  kResolutionUnit = 296,
  kSoftware = 305,
  kDateTime = 306,
  kArtist = 315,
  kHostComputer = 316,
  kExtraSamples = 338,
  kSampleFormat = 339,
};
enum Type : std::uint16_t { kAscii = 2, kShort = 3, kLong = 4, kRational = 5 };

std::size_t type_size(std::uint16_t type) {
  switch (type) {
    case kAscii:
      return 1;
    case kShort:
      return 2;
    case kLong:
      return 4;
    case kRational:
      return 8;
    default:
      return 0;  // a type the reader does not read
  }
}

class Bytes {
 public:
  Bytes(const std::uint8_t* p, std::size_t n, bool big) : p_(p), n_(n), big_(big) {}
  bool has(std::uint64_t offset, std::uint64_t len) const {
    return offset <= n_ && len <= n_ - offset;
  }
  std::uint16_t u16(std::size_t at) const {
    return big_ ? static_cast<std::uint16_t>(p_[at] << 8 | p_[at + 1])
                : static_cast<std::uint16_t>(p_[at] | p_[at + 1] << 8);
  }
  std::uint32_t u32(std::size_t at) const {
    return big_ ? std::uint32_t{p_[at]} << 24 | std::uint32_t{p_[at + 1]} << 16 |
                      std::uint32_t{p_[at + 2]} << 8 | p_[at + 3]
                : std::uint32_t{p_[at + 3]} << 24 | std::uint32_t{p_[at + 2]} << 16 |
                      std::uint32_t{p_[at + 1]} << 8 | p_[at];
  }
  const std::uint8_t* data() const { return p_; }
  bool big() const { return big_; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  bool big_;
};

struct Entry {
  std::uint16_t type = 0;
  std::uint32_t count = 0;
  std::size_t values = 0;  // file offset of the first value (inline in the entry or not)
};

// Values of an entry of SHORT or LONG type; nullopt when the type is another or the values
// lie outside the file.
std::optional<std::vector<std::uint32_t>> integers(const Bytes& b, const Entry& e) {
  if (e.type != kShort && e.type != kLong) return std::nullopt;
  const std::size_t size = e.type == kShort ? 2 : 4;
  if (!b.has(e.values, std::uint64_t{e.count} * size)) return std::nullopt;
  std::vector<std::uint32_t> v(e.count);
  for (std::size_t i = 0; i < e.count; ++i) {
    const std::size_t at = e.values + i * size;
    v[i] = size == 2 ? b.u16(at) : b.u32(at);
  }
  return v;
}

// One value (count 1); nullopt otherwise.
std::optional<std::uint32_t> single(const Bytes& b, const Entry* e) {
  if (!e || e->count != 1) return std::nullopt;
  auto v = integers(b, *e);
  if (!v) return std::nullopt;
  return (*v)[0];
}

// All `count` values equal (BitsPerSample, SampleFormat); nullopt otherwise.
std::optional<std::uint32_t> uniform(const Bytes& b, const Entry& e, std::uint32_t count) {
  if (e.type != kShort || e.count != count) return std::nullopt;
  auto v = integers(b, e);
  if (!v) return std::nullopt;
  for (std::uint32_t x : *v)
    if (x != (*v)[0]) return std::nullopt;
  return (*v)[0];
}

// Sample i of a strip row (bytes of one sample type, in the file's byte order) as float, as
// the libtiff path converts it after libtiff has swapped the bytes into the host's order.
template <typename T>
void convert_row(const std::uint8_t* src, std::size_t stride, bool swap, float* dst,
                 std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t raw[sizeof(T)];
    std::memcpy(raw, src + i * stride * sizeof(T), sizeof(T));
    if (swap) {
      for (std::size_t k = 0; k < sizeof(T) / 2; ++k) std::swap(raw[k], raw[sizeof(T) - 1 - k]);
    }
    T v;
    std::memcpy(&v, raw, sizeof(T));
    dst[i] = static_cast<float>(v);
  }
}

// The common case, kept a plain loop the compiler vectorises: one sample per pixel in the
// host's byte order.
template <typename T>
void convert_contiguous(const std::uint8_t* src, float* dst, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, src + i * sizeof(T), sizeof(T));
    dst[i] = static_cast<float>(v);
  }
}

template <typename T>
void convert_samples(const std::uint8_t* src, std::size_t stride, bool swap, float* dst,
                     std::size_t n) {
  if (stride == 1 && !swap) {
    convert_contiguous<T>(src, dst, n);
  } else {
    convert_row<T>(src, stride, swap, dst, n);
  }
}

using Convert = void (*)(const std::uint8_t*, std::size_t, bool, float*, std::size_t);

Convert converter(std::uint32_t bps, std::uint32_t format) {
  switch (format) {
    case 1:
      return bps == 8    ? &convert_samples<std::uint8_t>
             : bps == 16 ? &convert_samples<std::uint16_t>
             : bps == 32 ? &convert_samples<std::uint32_t>
                         : nullptr;
    case 2:
      return bps == 8    ? &convert_samples<std::int8_t>
             : bps == 16 ? &convert_samples<std::int16_t>
             : bps == 32 ? &convert_samples<std::int32_t>
                         : nullptr;
    case 3:
      return bps == 32 ? &convert_samples<float> : bps == 64 ? &convert_samples<double> : nullptr;
    default:
      return nullptr;
  }
}

}  // namespace tiff_direct_impl

bool read_tiff_direct(const fs::path& path, const std::uint8_t* bytes, std::size_t size,
                      Image& image) {
  using namespace tiff_direct_impl;
  if (size < 8) return false;
  const bool big = bytes[0] == 'M' && bytes[1] == 'M';
  if (!big && !(bytes[0] == 'I' && bytes[1] == 'I')) return false;
  const Bytes b(bytes, size, big);
  if (b.u16(2) != 42) return false;  // 43: BigTIFF
  const std::uint32_t ifd = b.u32(4);
  if (ifd < 8 || !b.has(ifd, 2)) return false;
  const std::uint16_t n = b.u16(ifd);
  if (n == 0 || !b.has(ifd + 2, std::uint64_t{n} * 12)) return false;

  // The entries this reader uses. A tag out of ascending order (libtiff sorts, and drops a
  // repeated tag, with a warning), a tag not in the list below (tiles, a predictor, colour
  // maps, sample ranges...: they change the decoding or libtiff validates them) or a listed
  // descriptive tag with a value libtiff refuses makes the reader decline.
  if (n > 4096) return false;  // libtiff's sanity limit on a directory's entries
  std::optional<Entry> entries[kSampleFormat - kImageWidth + 1];
  auto entry = [&](std::uint16_t tag) -> const Entry* {
    if (tag < kImageWidth || tag > kSampleFormat) return nullptr;
    const auto& e = entries[tag - kImageWidth];
    return e ? &*e : nullptr;
  };
  std::uint32_t previous = 0;
  for (std::uint16_t i = 0; i < n; ++i) {
    const std::size_t at = ifd + 2 + std::size_t{i} * 12;
    const std::uint16_t tag = b.u16(at);
    if (tag <= previous && i > 0) return false;
    previous = tag;
    Entry e;
    e.type = b.u16(at + 2);
    e.count = b.u32(at + 4);
    const std::size_t unit = type_size(e.type);
    const std::uint64_t bytes_needed = std::uint64_t{e.count} * unit;
    e.values = unit == 0 || bytes_needed <= 4 ? at + 8 : b.u32(at + 8);
    if (unit != 0 && !b.has(e.values, bytes_needed)) return false;
    switch (tag) {
      case kNewSubfileType:
        if (e.type != kLong || e.count != 1) return false;
        continue;
      case kDocumentName:
      case kImageDescription:
      case kMake:
      case kModel:
      case kPageName:
      case kSoftware:
      case kDateTime:
      case kArtist:
      case kHostComputer:
        if (e.type != kAscii || e.count == 0) return false;
        continue;
      case kXResolution:
      case kYResolution:  // libtiff refuses a NaN (0/0) or negative value
        if (e.type != kRational || e.count != 1 || b.u32(e.values + 4) == 0) return false;
        continue;
      case kResolutionUnit: {
        const auto v = single(b, &e);
        if (!v || *v < 1 || *v > 3) return false;
        continue;
      }
      case kImageWidth:
      case kImageLength:
      case kBitsPerSample:
      case kCompression:
      case kPhotometric:
      case kFillOrder:
      case kStripOffsets:
      case kOrientation:
      case kSamplesPerPixel:
      case kRowsPerStrip:
      case kStripByteCounts:
      case kPlanarConfig:
      case kExtraSamples:
      case kSampleFormat:
        entries[tag - kImageWidth] = e;
        continue;
      default:
        return false;
    }
  }

  const auto w = single(b, entry(kImageWidth));
  const auto h = single(b, entry(kImageLength));
  if (!w || !h || *w == 0 || *h == 0) return false;
  // A tag the libtiff path reads with a default: absent is the default, present must be the
  // value this reader handles.
  auto value_or = [&](std::uint16_t tag, std::uint32_t fallback) -> std::optional<std::uint32_t> {
    const Entry* e = entry(tag);
    return e ? single(b, e) : std::optional<std::uint32_t>(fallback);
  };
  const auto compression = value_or(kCompression, 1);
  const auto fill_order = value_or(kFillOrder, 1);
  const auto orientation = value_or(kOrientation, 1);
  const auto spp = value_or(kSamplesPerPixel, 1);
  const auto planar = value_or(kPlanarConfig, 1);
  const auto photometric = single(b, entry(kPhotometric));  // libtiff guesses when absent
  if (compression != 1u || fill_order != 1u || orientation != 1u || !spp || *spp < 1 || *spp > 16 ||
      !planar || !photometric) {
    return false;
  }
  if (*planar != 1 && !(*planar == 2 && *spp == 1)) return false;
  const Entry* bps_entry = entry(kBitsPerSample);
  const Entry* format_entry = entry(kSampleFormat);
  if (!bps_entry) return false;
  const auto bps = uniform(b, *bps_entry, *spp);
  const auto format =
      format_entry ? uniform(b, *format_entry, *spp) : std::optional<std::uint32_t>(1);
  if (!bps || !format) return false;
  const Convert convert = converter(*bps, *format);
  if (!convert) return false;
  int ncolour = 0;
  switch (*photometric) {
    case 0:  // min-is-white
      ncolour = *format == 1 ? 1 : 0;
      break;
    case 1:  // min-is-black
      ncolour = 1;
      break;
    case 2:  // RGB
      ncolour = 3;
      break;
    default:
      break;
  }
  if (ncolour == 0 || static_cast<int>(*spp) < ncolour) return false;
  if (const Entry* extra = entry(kExtraSamples)) {  // as libtiff validates it
    const auto kinds = integers(b, *extra);
    if (extra->type != kShort || !kinds || kinds->size() > *spp) return false;
    for (std::uint32_t k : *kinds)
      if (k > 2) return false;
  }

  // Strips: each must hold exactly its rows and lie inside the file.
  const auto rows_entry = entry(kRowsPerStrip);
  std::uint32_t rps = *h;
  if (rows_entry) {
    const auto r = single(b, rows_entry);
    if (!r || *r == 0) return false;
    rps = std::min(*r, *h);
  }
  const Entry* offsets_entry = entry(kStripOffsets);
  const Entry* counts_entry = entry(kStripByteCounts);
  if (!offsets_entry || !counts_entry) return false;
  const auto offsets = integers(b, *offsets_entry);
  const auto counts = integers(b, *counts_entry);
  const std::uint32_t strips = (*h - 1) / rps + 1;
  if (!offsets || !counts || offsets->size() != strips || counts->size() != strips) return false;
  const std::size_t sample_bytes = *bps / 8;
  const std::uint64_t row_bytes = std::uint64_t{*w} * *spp * sample_bytes;
  if (row_bytes * rps > (std::uint64_t{1} << 28)) return false;  // libtiff's strip size limit
  for (std::uint32_t s = 0; s < strips; ++s) {
    const std::uint64_t rows = std::min<std::uint64_t>(rps, *h - std::uint64_t{s} * rps);
    // Exactly its rows (libtiff trims, re-estimates or rejects other counts), in the file.
    if ((*counts)[s] != rows * row_bytes || !b.has((*offsets)[s], rows * row_bytes)) return false;
  }

  check_image_size(path, *w, *h);  // the same Error as the libtiff path's
  const std::size_t W = *w, H = *h;
  Image out(static_cast<int>(W), static_cast<int>(H), kUninitialized);  // every pixel set below
  const bool swap = big;  // the host is little-endian (x86-64, AArch64 as Debian builds it)
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "a big-endian host swaps II files");
  const std::size_t stride = *spp;
  std::vector<float> green, blue;
  if (ncolour == 3) green.resize(W), blue.resize(W);
  for (std::size_t y = 0; y < H; ++y) {
    const std::size_t s = y / rps;
    const std::uint8_t* row = bytes + (*offsets)[s] + (y - s * rps) * row_bytes;
    float* dst = out.data.data() + y * W;
    convert(row, stride, swap, dst, W);
    if (ncolour == 3) {
      convert(row + sample_bytes, stride, swap, green.data(), W);
      convert(row + 2 * sample_bytes, stride, swap, blue.data(), W);
      for (std::size_t x = 0; x < W; ++x) dst[x] = luma601(dst[x], green[x], blue[x]);
    }
  }
  double maxv = FLT_MAX;
  if (*format == 1) maxv = static_cast<double>((std::uint64_t{1} << *bps) - 1);
  if (*format == 2) maxv = static_cast<double>((std::uint64_t{1} << (*bps - 1)) - 1);
  if (*photometric == 0) {
    const auto m = static_cast<float>(maxv);
    for (float& v : out.data) v = m - v;
  }
  out.info.bit_depth = static_cast<int>(*bps);
  out.info.saturation = maxv;
  if (*format == 3) check_finite(path, out);
  image = std::move(out);
  return true;
}

}  // namespace startrail::detail
