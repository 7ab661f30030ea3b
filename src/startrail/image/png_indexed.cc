// PNG files of 8-bit palette pictures, encoded here rather than through libpng + zlib, for
// speed: a 1024² picture of a star frame is about a million bytes of sky noise, which zlib
// compresses at 12–17 ms whatever its strategy (level 1, Z_RLE or Z_HUFFMAN_ONLY), twenty
// times the extraction of the frame. The noise has no repeated strings worth finding; what
// compresses it is the skewed distribution of its grey levels. So the stream is one deflate
// block (RFC 1951, dynamic Huffman codes) of literals only, coded two pixels per table
// look-up, in a zlib wrapper (RFC 1950), in PNG chunks (PNG spec, ISO/IEC 15948).
#include <fmt/format.h>
#include <libdeflate.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <numeric>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/image/render_png.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

// Longest literal code. Deflate allows 15; 12 lets a pair of codes and its length share one
// 32-bit table entry (24 + 5 bits) and costs nothing measurable on pictures.
constexpr int kMaxCodeBits = 12;
constexpr int kSymbols = 257;  // literals 0..255 and end-of-block (256)
constexpr int kEndOfBlock = 256;

// Huffman code lengths (≤ max_bits) of the symbols with a non-zero frequency; zero for the
// others. Optimal codes from the usual two-queue construction; when the deepest leaf is too
// deep, the frequencies are halved (keeping each ≥ 1) and the codes rebuilt, which flattens
// the tree until it fits (all-equal frequencies give a balanced tree of depth ≤ 9 here).
std::array<std::uint8_t, kSymbols> huffman_lengths(std::array<std::uint64_t, kSymbols> freq,
                                                   int max_bits) {
  std::array<std::uint8_t, kSymbols> len{};
  std::vector<int> used;
  for (int s = 0; s < kSymbols; ++s)
    if (freq[static_cast<std::size_t>(s)] > 0) used.push_back(s);
  if (used.size() == 1) {  // one symbol still needs a one-bit code
    len[static_cast<std::size_t>(used[0])] = 1;
    return len;
  }
  const std::size_t n = used.size();
  std::vector<std::uint64_t> weight(2 * n);
  std::vector<int> parent(2 * n, -1);
  for (;;) {
    std::sort(used.begin(), used.end(), [&](int a, int b) {
      const auto fa = freq[static_cast<std::size_t>(a)], fb = freq[static_cast<std::size_t>(b)];
      return fa != fb ? fa < fb : a < b;
    });
    for (std::size_t i = 0; i < n; ++i) weight[i] = freq[static_cast<std::size_t>(used[i])];
    // Leaves 0..n-1 in ascending weight; internal nodes n.. are made in ascending weight too,
    // so the two lightest nodes are always at the fronts of the two queues.
    std::size_t leaf = 0, inner = n, made = n;
    auto take = [&] {
      if (leaf < n && (inner == made || weight[leaf] <= weight[inner])) return leaf++;
      return inner++;
    };
    while (made < 2 * n - 1) {
      const std::size_t a = take(), b = take();
      weight[made] = weight[a] + weight[b];
      parent[a] = parent[b] = static_cast<int>(made);
      ++made;
    }
    std::vector<int> depth(2 * n - 1, 0);
    int deepest = 0;
    for (std::size_t i = 2 * n - 1; i-- > 0;) {
      if (parent[i] >= 0) depth[i] = depth[static_cast<std::size_t>(parent[i])] + 1;
      deepest = std::max(deepest, depth[i]);
    }
    if (deepest <= max_bits) {
      for (std::size_t i = 0; i < n; ++i)
        len[static_cast<std::size_t>(used[i])] = static_cast<std::uint8_t>(depth[i]);
      return len;
    }
    for (int s : used) {
      auto& f = freq[static_cast<std::size_t>(s)];
      f = std::max<std::uint64_t>(1, f >> 1);
    }
  }
}

// Canonical codes (RFC 1951 §3.2.2) for the lengths, bit-reversed: deflate sends a Huffman
// code most significant bit first into a stream filled from the least significant bit.
template <std::size_t N>
std::array<std::uint32_t, N> canonical_codes(const std::array<std::uint8_t, N>& len) {
  std::array<int, 16> count{};
  for (auto l : len) ++count[l];
  count[0] = 0;
  std::array<std::uint32_t, 16> next{};
  std::uint32_t code = 0;
  for (int bits = 1; bits < 16; ++bits) {
    code = (code + static_cast<std::uint32_t>(count[static_cast<std::size_t>(bits - 1)])) << 1;
    next[static_cast<std::size_t>(bits)] = code;
  }
  std::array<std::uint32_t, N> out{};
  for (std::size_t s = 0; s < N; ++s) {
    const int l = len[s];
    if (l == 0) continue;
    const std::uint32_t c = next[static_cast<std::size_t>(l)]++;
    std::uint32_t r = 0;
    for (int b = 0; b < l; ++b) r |= ((c >> b) & 1u) << (l - 1 - b);
    out[s] = r;
  }
  return out;
}

// Bits into bytes, least significant bit first. `put` takes at most 56 − (bits held) bits;
// `flush` writes 8 bytes (the buffer has that much slack) and keeps the partial byte.
struct BitWriter {
  std::uint8_t* out;
  std::uint64_t bits = 0;
  int count = 0;
  void put(std::uint64_t code, int n) {
    bits |= code << count;
    count += n;
  }
  void flush() {
    std::memcpy(out, &bits, 8);  // little-endian hosts (x86-64, AArch64)
    out += count >> 3;
    bits >>= count & ~7;  // < 64: at most 56 bits are held
    count &= 7;
  }
  void put_flush(std::uint64_t code, int n) {
    put(code, n);
    flush();
  }
};

void put_be32(std::uint8_t*& out, std::uint32_t v) {
  out[0] = static_cast<std::uint8_t>(v >> 24);
  out[1] = static_cast<std::uint8_t>(v >> 16);
  out[2] = static_cast<std::uint8_t>(v >> 8);
  out[3] = static_cast<std::uint8_t>(v);
  out += 4;
}

// A PNG chunk around data already written at `begin` + 8: length, type, data, CRC.
std::uint8_t* close_chunk(std::uint8_t* begin, const char* type, std::uint8_t* data_end) {
  const auto length = static_cast<std::uint32_t>(data_end - (begin + 8));
  std::uint8_t* p = begin;
  put_be32(p, length);
  std::memcpy(p, type, 4);
  const std::uint32_t crc = libdeflate_crc32(0, begin + 4, std::size_t{length} + 4);
  p = data_end;
  put_be32(p, crc);
  return p;
}

// Two literals per look-up: entry = (code of a | code of b << length of a) << 5 | total
// length, indexed by a | b << 8 (two bytes read as a little-endian uint16).
__attribute__((target_clones("avx2", "default"))) void build_pair_table(
    const std::uint32_t* __restrict code, const std::uint32_t* __restrict len,
    std::uint32_t* __restrict pair) {
  for (std::size_t b = 0; b < 256; ++b) {
    const std::uint32_t cb = code[b], lb = len[b];
    std::uint32_t* dst = pair + (b << 8);
    for (std::size_t a = 0; a < 256; ++a)  // vectorised with AVX2 (variable shifts)
      dst[a] = ((code[a] | (cb << len[a])) << 5) | (len[a] + lb);
  }
}

// The zlib stream of the picture's rows, each behind its filter byte 0 (none), as one final
// dynamic-Huffman block of literals. Returns the end of what was written.
std::uint8_t* deflate_rows(const IndexedImage& img, std::uint8_t* out) {
  const std::size_t w = static_cast<std::size_t>(img.width);
  const std::size_t h = static_cast<std::size_t>(img.height);
  const std::uint8_t* pixels = img.index.data();
  // Symbol frequencies from every `step`-th row (a picture's rows are alike; 1/16 of a
  // 1024-row picture is 65k samples), then every literal given a count of at least one:
  // any byte may occur in the rows not sampled, and each needs a code.
  const std::size_t step = h * w > (1u << 18) ? 16 : 1;
  std::array<std::array<std::uint64_t, 256>, 4> part{};
  std::size_t sampled_rows = 0;
  for (std::size_t y = 0; y < h; y += step, ++sampled_rows) {
    const std::uint8_t* row = pixels + y * w;
    std::size_t x = 0;
    for (; x + 4 <= w; x += 4) {
      ++part[0][row[x]];
      ++part[1][row[x + 1]];
      ++part[2][row[x + 2]];
      ++part[3][row[x + 3]];
    }
    for (; x < w; ++x) ++part[0][row[x]];
  }
  std::array<std::uint64_t, kSymbols> freq{};
  for (std::size_t s = 0; s < 256; ++s)
    freq[s] = 2 * step * (part[0][s] + part[1][s] + part[2][s] + part[3][s]) + 1;
  freq[0] += 2 * h;  // the filter bytes
  freq[kEndOfBlock] = 1;
  const auto len = huffman_lengths(freq, kMaxCodeBits);
  const auto code = canonical_codes(len);

  std::array<std::uint32_t, 256> code32{}, len32{};
  for (std::size_t a = 0; a < 256; ++a) {
    code32[a] = code[a];
    len32[a] = len[a];
  }
  // Scratch kept per thread between pictures (as are the side buffer and the file's bytes
  // below): a frame's picture needs ~3 MB of them, and fresh pages cost a fault each (on
  // this VM ~20 % of the encoding when they were allocated per picture).
  thread_local std::vector<std::uint32_t, DefaultInitAllocator<std::uint32_t>> pair;
  pair.resize(65536);
  build_pair_table(code32.data(), len32.data(), pair.data());

  // Block header: dynamic codes; 257 literal/length codes, 2 distance codes (never used;
  // two one-bit codes make a complete code, as zlib writes them), 19 code length codes. The
  // code lengths are sent as symbols 0..15 of the code length alphabet, each with a 4-bit
  // code (16 × 4 bits: a complete code); the repeat symbols 16–18 are not used.
  std::array<std::uint8_t, 16> cl_len{};
  cl_len.fill(4);
  const auto cl_code = canonical_codes(cl_len);
  auto block_header = [&](BitWriter& bw, bool final) {
    bw.put((final ? 1 : 0) | (2 << 1), 3);
    bw.put(257 - 257, 5);
    bw.put(2 - 1, 5);
    bw.put(19 - 4, 4);
    static constexpr int kOrder[19] = {16, 17, 18, 0, 8,  7, 9,  6, 10, 5,
                                       11, 4,  12, 3, 13, 2, 14, 1, 15};
    for (int s : kOrder) bw.put_flush(s <= 15 ? 4 : 0, 3);
    for (int s = 0; s < kSymbols; ++s) bw.put_flush(cl_code[len[static_cast<std::size_t>(s)]], 4);
    bw.put(cl_code[1], 4);  // distance code lengths: 1, 1
    bw.put_flush(cl_code[1], 4);
  };
  const std::uint32_t filter_code = code[0];
  const int filter_len = len[0];
  auto encode_row = [&](BitWriter& bw, const std::uint8_t* row) {
    bw.put_flush(filter_code, filter_len);
    std::size_t x = 0;
    for (; x + 4 <= w; x += 4) {  // ≤ 48 bits + 7 held: one flush per four pixels
      std::uint16_t ab, cd;
      std::memcpy(&ab, row + x, 2);
      std::memcpy(&cd, row + x + 2, 2);
      const std::uint32_t e0 = pair[ab], e1 = pair[cd];
      bw.put(e0 >> 5, static_cast<int>(e0 & 31u));
      bw.put(e1 >> 5, static_cast<int>(e1 & 31u));
      bw.flush();
    }
    for (; x < w; ++x) bw.put_flush(code[row[x]], len[row[x]]);
  };
  // Two rows at once into two independent bit streams: each stream's next position depends
  // on the one before (a chain of shifts and adds), so two chains run twice as fast.
  auto encode_two_rows = [&](BitWriter& b0, const std::uint8_t* r0, BitWriter& b1,
                             const std::uint8_t* r1) {
    b0.put_flush(filter_code, filter_len);
    b1.put_flush(filter_code, filter_len);
    std::size_t x = 0;
    for (; x + 4 <= w; x += 4) {
      std::uint16_t p0, q0, p1, q1;
      std::memcpy(&p0, r0 + x, 2);
      std::memcpy(&q0, r0 + x + 2, 2);
      std::memcpy(&p1, r1 + x, 2);
      std::memcpy(&q1, r1 + x + 2, 2);
      const std::uint32_t e0 = pair[p0], f0 = pair[q0], e1 = pair[p1], f1 = pair[q1];
      b0.put(e0 >> 5, static_cast<int>(e0 & 31u));
      b1.put(e1 >> 5, static_cast<int>(e1 & 31u));
      b0.put(f0 >> 5, static_cast<int>(f0 & 31u));
      b1.put(f1 >> 5, static_cast<int>(f1 & 31u));
      b0.flush();
      b1.flush();
    }
    for (; x < w; ++x) {
      b0.put_flush(code[r0[x]], len[r0[x]]);
      b1.put_flush(code[r1[x]], len[r1[x]]);
    }
  };
  auto end_of_block = [&](BitWriter& bw) {
    bw.put_flush(code[kEndOfBlock], len[kEndOfBlock]);
    return bw.out + (bw.count > 0 ? 1 : 0);  // the last partial byte, zero-padded
  };

  *out++ = 0x78;  // zlib header: deflate, 32 KiB window
  *out++ = 0x01;  // no dictionary, "fastest" level; (0x78 · 256 + 0x01) % 31 = 0
  // The rows in two blocks, each with the same codes: the first half's block, closed by an
  // empty stored block (3 bits, padding to a byte, LEN 0, NLEN 0xffff: what zlib's
  // Z_SYNC_FLUSH writes) so that the second, final block starts on a byte and can be coded
  // at the same time into a buffer of its own, then appended.
  const std::size_t h0 = h >= 2 ? (h + 1) / 2 : h;  // rows of the first block
  BitWriter first{out};
  block_header(first, h0 == h);
  if (h0 == h) {
    for (std::size_t y = 0; y < h; ++y) encode_row(first, pixels + y * w);
    out = end_of_block(first);
  } else {
    thread_local std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>> side;
    side.resize(256 + ((h - h0) * (w + 1) * kMaxCodeBits) / 8 + 16);
    BitWriter second{side.data()};
    block_header(second, true);
    for (std::size_t y = 0; y < h - h0; ++y)
      encode_two_rows(first, pixels + y * w, second, pixels + (h0 + y) * w);
    for (std::size_t y = h - h0; y < h0; ++y) encode_row(first, pixels + y * w);  // h odd
    first.put_flush(code[kEndOfBlock], len[kEndOfBlock]);
    first.put_flush(0, 3);  // stored block, not final
    out = first.out + (first.count > 0 ? 1 : 0);
    *out++ = 0x00;
    *out++ = 0x00;
    *out++ = 0xff;
    *out++ = 0xff;
    const std::uint8_t* side_end = end_of_block(second);
    std::memcpy(out, side.data(), static_cast<std::size_t>(side_end - side.data()));
    out += side_end - side.data();
  }

  // Adler-32 of the uncompressed stream: each row's filter byte, then the row (libdeflate's
  // checksums use the CPU's vector units; zlib's CRC-32 took 10 % of the encoding).
  std::uint32_t adler = 1;
  static constexpr std::uint8_t kFilterNone = 0;
  for (std::size_t y = 0; y < h; ++y) {
    adler = libdeflate_adler32(adler, &kFilterNone, 1);
    adler = libdeflate_adler32(adler, pixels + y * w, w);
  }
  put_be32(out, adler);
  return out;
}

void check_indexed(const IndexedImage& image, const std::string& what) {
  if (image.width < 1 || image.height < 1 ||
      image.index.size() !=
          static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    throw Error(fmt::format("{}: indexed picture is empty or inconsistent ({} x {}, {} bytes)",
                            what, image.width, image.height, image.index.size()));
  }
  if (image.palette.size() > 256) {
    throw Error(fmt::format("{}: palette of {} colours (PNG allows at most 256)", what,
                            image.palette.size()));
  }
}

}  // namespace

std::uint8_t IndexedImage::colour_index(Rgb colour) {
  for (std::size_t i = 0; i < palette.size(); ++i)
    if (palette[i].r == colour.r && palette[i].g == colour.g && palette[i].b == colour.b)
      return static_cast<std::uint8_t>(i);
  if (palette.size() >= 256) throw Error("indexed picture: the palette is full (256 colours)");
  palette.push_back(colour);
  return static_cast<std::uint8_t>(palette.size() - 1);
}

namespace {

using PngBytes = std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>>;

// The file's bytes, in a buffer of the calling thread, valid until its next call.
const PngBytes& encode(const IndexedImage& image) {
  const std::size_t w = static_cast<std::size_t>(image.width);
  const std::size_t h = static_cast<std::size_t>(image.height);
  // Bound: signature, IHDR, PLTE, IDAT (zlib header, two block headers ≤ 180 bytes each, an
  // empty stored block, ≤ 12 bits a
  // symbol, Adler-32), IEND, and 8 bytes of slack for the bit writer's 8-byte stores.
  const std::size_t bound =
      8 + 25 + (12 + 768) + 12 + 2 + 2 * 256 + 8 + (h * (w + 1) * 12) / 8 + 8 + 4 + 12 + 16;
  thread_local PngBytes buf;
  buf.resize(bound);
  std::uint8_t* const begin = buf.data();
  std::uint8_t* p = begin;
  static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::memcpy(p, kSignature, 8);
  p += 8;

  std::uint8_t* chunk = p;
  p += 8;
  put_be32(p, static_cast<std::uint32_t>(w));
  put_be32(p, static_cast<std::uint32_t>(h));
  *p++ = 8;  // bits per index
  *p++ = 3;  // colour type: palette
  *p++ = 0;  // deflate
  *p++ = 0;  // adaptive filtering (every row uses filter 0, none)
  *p++ = 0;  // not interlaced
  p = close_chunk(chunk, "IHDR", p);

  chunk = p;
  p += 8;
  for (std::size_t i = 0; i < 256; ++i) {
    const Rgb c = i < image.palette.size() ? image.palette[i] : Rgb{};
    *p++ = c.r;
    *p++ = c.g;
    *p++ = c.b;
  }
  p = close_chunk(chunk, "PLTE", p);

  chunk = p;
  p = close_chunk(chunk, "IDAT", deflate_rows(image, chunk + 8));
  chunk = p;
  p = close_chunk(chunk, "IEND", chunk + 8);
  buf.resize(static_cast<std::size_t>(p - begin));
  return buf;
}

}  // namespace

std::vector<std::uint8_t> encode_png_indexed(const IndexedImage& image) {
  check_indexed(image, "encode_png_indexed");
  const PngBytes& bytes = encode(image);
  return std::vector<std::uint8_t>(bytes.begin(), bytes.end());
}

void write_png_indexed(const fs::path& path, const IndexedImage& image) {
  check_indexed(image, fmt::format("cannot write '{}'", path.string()));
  const PngBytes& bytes = encode(image);
  AtomicFile out(path);
  std::FILE* f = std::fopen(out.path().c_str(), "wb");
  if (!f) {
    throw Error(
        fmt::format("cannot open '{}' for writing: {}", out.path().string(), std::strerror(errno)));
  }
  const bool write_ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool close_ok = std::fclose(f) == 0;
  if (!write_ok || !close_ok) throw Error(fmt::format("write error on '{}'", path.string()));
  out.commit();
}

}  // namespace startrail
