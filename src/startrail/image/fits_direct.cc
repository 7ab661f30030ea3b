// The direct FITS reader (see fits_direct.h). FITS 4.0: a header of 80-character ASCII
// cards in 2880-byte blocks ending with END (§4.1), the data big-endian from the next
// block (§3.3.2, §5), physical = BZERO + BSCALE × raw, raw == BLANK undefined (§5.3).
// Each card is parsed as cfitsio's fits_read_keyn does for the cards accepted here;
// anything else makes the reader decline (return false), never guess.
#include "startrail/image/fits_direct.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "startrail/image/fits_header.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"

namespace startrail::detail {
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kCard = 80;
constexpr std::size_t kBlock = 2880;
constexpr std::size_t kMaxHeaderBlocks = 64;  // 2304 cards; a longer header goes to cfitsio

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// Reads exactly n bytes at offset; false on error or end of file.
bool read_at(int fd, void* buf, std::size_t n, std::uint64_t offset) {
  auto* p = static_cast<std::uint8_t*>(buf);
  while (n > 0) {
    const ssize_t got = ::pread(fd, p, n, static_cast<off_t>(offset));
    if (got <= 0) return false;
    p += got;
    n -= static_cast<std::size_t>(got);
    offset += static_cast<std::uint64_t>(got);
  }
  return true;
}

bool is_key_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
}

// The keyword name (columns 1-8, §4.1.2.1): key characters then blanks; nullopt otherwise.
std::optional<std::string> card_name(std::string_view card) {
  std::size_t n = 0;
  while (n < 8 && is_key_char(card[n])) ++n;
  for (std::size_t i = n; i < 8; ++i) {
    if (card[i] != ' ') return std::nullopt;
  }
  return std::string(card.substr(0, n));
}

// After a value: blanks, then nothing or a '/' comment.
bool rest_is_comment(std::string_view card, std::size_t i) {
  while (i < kCard && card[i] == ' ') ++i;
  return i == kCard || card[i] == '/';
}

// The value text from column `from` on, as cfitsio gives it: a string from its opening to
// its closing quote ('' kept), else the token up to a blank or '/'. nullopt for an empty
// value, an unclosed string, a complex value or anything after the value but a comment.
std::optional<std::string> card_value(std::string_view card, std::size_t from) {
  std::size_t i = from;
  while (i < kCard && card[i] == ' ') ++i;
  if (i == kCard || card[i] == '/' || card[i] == '(') return std::nullopt;
  std::size_t end = i;
  if (card[i] == '\'') {
    std::size_t j = i + 1;
    for (;;) {
      if (j >= kCard) return std::nullopt;  // no closing quote
      if (card[j] == '\'') {
        if (j + 1 < kCard && card[j + 1] == '\'') {
          j += 2;
          continue;
        }
        break;
      }
      ++j;
    }
    end = j + 1;
  } else {
    while (end < kCard && card[end] != ' ' && card[end] != '/') ++end;
  }
  if (!rest_is_comment(card, end)) return std::nullopt;
  return std::string(card.substr(i, end - i));
}

// A plain decimal integer (optional sign).
bool parse_integer(const std::string& s, long long& out) {
  std::size_t i = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0;
  if (i == s.size() || s.size() - i > 18) return false;
  long long v = 0;
  for (std::size_t k = i; k < s.size(); ++k) {
    if (s[k] < '0' || s[k] > '9') return false;
    v = v * 10 + (s[k] - '0');
  }
  out = s[0] == '-' ? -v : v;
  return true;
}

// A plain real number (digits, sign, '.', 'E'): what cfitsio and strtod read alike.
bool parse_real(const std::string& s, double& out) {
  for (char c : s) {
    if (!((c >= '0' && c <= '9') || c == '+' || c == '-' || c == '.' || c == 'E' || c == 'e')) {
      return false;
    }
  }
  return parse_fits_number(s, out);
}

// The text of a string value as cfitsio's ffc2s gives it: quotes removed, '' -> ',
// trailing blanks removed.
std::string string_text(const std::string& quoted) {
  std::string out;
  fits_unquote(quoted, out);
  return out;
}

struct Header {
  int bitpix = 0;
  long long width = 0, height = 0;
  double bscale = 1.0, bzero = 0.0;
  std::optional<long long> blank;
  std::uint64_t data_start = 0;
  std::vector<FitsCard> cards;
};

// Keywords whose presence makes the file something other than a plain primary image.
bool declines_key(const std::string& key) {
  static const std::set<std::string> kOther = {"SIMPLE", "BITPIX", "XTENSION", "GROUPS", "PCOUNT",
                                               "GCOUNT", "ZIMAGE", "TFIELDS",  "THEAP",  "END"};
  return kOther.count(key) > 0 || key.rfind("NAXIS", 0) == 0;
}

std::optional<Header> parse_header(int fd, std::uint64_t file_size) {
  Header h;
  std::vector<char> text;
  std::size_t ncards = 0;
  bool ended = false;
  for (std::size_t b = 0; b < kMaxHeaderBlocks && !ended; ++b) {
    if ((b + 1) * kBlock > file_size) return std::nullopt;
    text.resize((b + 1) * kBlock);
    if (!read_at(fd, text.data() + b * kBlock, kBlock, b * kBlock)) return std::nullopt;
    for (std::size_t c = b * 36; c < (b + 1) * 36; ++c) {
      const std::string_view card(text.data() + c * kCard, kCard);
      for (char ch : card) {
        if (ch < 32 || ch > 126) return std::nullopt;  // FITS headers are printable ASCII
      }
      if (ended) {
        if (card.find_first_not_of(' ') != std::string_view::npos) return std::nullopt;
        continue;
      }
      if (card.substr(0, 8) == "END     ") {
        if (card.find_first_not_of(' ', 3) != std::string_view::npos) return std::nullopt;
        ended = true;
        ncards = c;
        continue;
      }
    }
  }
  if (!ended) return std::nullopt;
  h.data_start = static_cast<std::uint64_t>(text.size());

  std::vector<std::string> names(ncards);
  std::vector<std::optional<std::string>> values(ncards);
  for (std::size_t c = 0; c < ncards; ++c) {
    const std::string_view card(text.data() + c * kCard, kCard);
    auto name = card_name(card);
    if (!name) return std::nullopt;
    names[c] = *name;
    if (*name == "" || *name == "COMMENT" || *name == "HISTORY" || *name == "CONTINUE") continue;
    if (card.substr(8, 2) != "= ") return std::nullopt;
    values[c] = card_value(card, 10);
    if (!values[c]) return std::nullopt;
  }
  // The mandatory cards in order (§4.4.1.1): SIMPLE = T, BITPIX, NAXIS 2 (or 3 with
  // NAXIS3 = 1), NAXIS1, NAXIS2.
  long long v = 0;
  if (ncards < 5 || names[0] != "SIMPLE" || *values[0] != "T") return std::nullopt;
  if (names[1] != "BITPIX" || !parse_integer(*values[1], v)) return std::nullopt;
  if (v != 8 && v != 16 && v != 32 && v != -32 && v != -64) return std::nullopt;
  h.bitpix = static_cast<int>(v);
  long long naxis = 0;
  if (names[2] != "NAXIS" || !parse_integer(*values[2], naxis)) return std::nullopt;
  if (naxis != 2 && naxis != 3) return std::nullopt;
  const std::size_t first_free = 3 + static_cast<std::size_t>(naxis);
  if (ncards < first_free) return std::nullopt;
  long long axes[3] = {0, 0, 0};
  for (long long a = 0; a < naxis; ++a) {
    const std::size_t c = 3 + static_cast<std::size_t>(a);
    if (names[c] != "NAXIS" + std::to_string(a + 1) || !parse_integer(*values[c], axes[a])) {
      return std::nullopt;
    }
  }
  if (naxis == 3 && axes[2] != 1) return std::nullopt;
  h.width = axes[0];
  h.height = axes[1];
  if (h.width < 1 || h.height < 1 || h.width > kMaxImageSide || h.height > kMaxImageSide ||
      static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height) > kMaxImagePixels) {
    return std::nullopt;  // cfitsio's path gives the message
  }

  std::set<std::string> seen;
  h.cards.reserve(ncards);
  for (std::size_t c = 0; c < ncards; ++c) {
    const std::string& name = names[c];
    const bool commentary = name == "" || name == "COMMENT" || name == "HISTORY";
    if (c >= first_free && !commentary && name != "CONTINUE") {
      // A second card of a name: cfitsio's by-name look-ups would pick one; decline.
      if (declines_key(name) || !seen.insert(name).second) return std::nullopt;
    }
    FitsCard card{name, values[c] ? *values[c] : std::string(), std::nullopt};
    if (name == "BSCALE" || name == "BZERO") {
      double x = 0;
      if (!parse_real(card.value, x)) return std::nullopt;
      (name == "BSCALE" ? h.bscale : h.bzero) = x;
    } else if (name == "BLANK") {
      long long b = 0;
      if (!parse_integer(card.value, b)) return std::nullopt;
      h.blank = b;
    }
    std::string first;
    if (!commentary && name != "CONTINUE" && card.value.front() == '\'' &&
        !(first = string_text(card.value)).empty() && first.back() == '&') {
      // A long string (§4.2.1.2): while the text ends with '&', the next card, if it is
      // CONTINUE with a non-empty string, replaces the '&' with its text.
      std::string whole = first;
      for (std::size_t k = c + 1; k < ncards && !whole.empty() && whole.back() == '&'; ++k) {
        if (names[k] != "CONTINUE") break;
        const std::string_view next(text.data() + k * kCard, kCard);
        if (next.substr(8, 2) != "  ") return std::nullopt;
        const auto cont = card_value(next, 10);
        if (!cont || cont->front() != '\'') return std::nullopt;
        const std::string piece = string_text(*cont);
        if (piece.empty()) break;
        whole.pop_back();
        whole += piece;
      }
      card.long_text = whole;
    }
    h.cards.push_back(std::move(card));
  }
  if (h.bscale == 0.0) return std::nullopt;
  if (h.bitpix < 0 && (h.bscale != 1.0 || h.bzero != 0.0 || h.blank)) return std::nullopt;
  if (h.blank) {
    const long long lo = h.bitpix == 8 ? 0 : h.bitpix == 16 ? -32768 : -2147483648LL;
    const long long hi = h.bitpix == 8 ? 255 : h.bitpix == 16 ? 32767 : 2147483647LL;
    if (*h.blank < lo || *h.blank > hi) return std::nullopt;  // cfitsio narrows it
  }
  // Scaled integers stay well inside float range (so no float overflow to reason about).
  if (h.bitpix > 0 && std::abs(h.bscale) * 2147483648.0 + std::abs(h.bzero) > 1e37) {
    return std::nullopt;
  }
  return h;
}

inline std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// Integer raw value i of BITPIX bitpix at p.
template <int kBitpix>
inline std::int64_t raw_int(const std::uint8_t* p, std::size_t i) {
  if constexpr (kBitpix == 8) {
    return p[i];
  } else if constexpr (kBitpix == 16) {
    return static_cast<std::int16_t>((p[2 * i] << 8) | p[2 * i + 1]);
  } else {
    return static_cast<std::int32_t>(be32(p + 4 * i));
  }
}

// raw -> float as cfitsio's TFLOAT read computes it: (float) raw without scaling, else
// (float)(raw·BSCALE + BZERO) in double; raw == BLANK -> NaN (returns whether any was).
template <int kBitpix, bool kScaled, bool kBlank>
bool convert_ints(const std::uint8_t* raw, float* out, std::size_t n, const Header& h) {
  const double scale = h.bscale, zero = h.bzero;
  const std::int64_t blank = h.blank.value_or(0);
  bool any_blank = false;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t v = raw_int<kBitpix>(raw, i);
    float f =
        kScaled ? static_cast<float>(static_cast<double>(v) * scale + zero) : static_cast<float>(v);
    if constexpr (kBlank) {
      if (v == blank) {
        f = std::numeric_limits<float>::quiet_NaN();
        any_blank = true;
      }
    }
    out[i] = f;
  }
  return any_blank;
}

// BITPIX 16 with BSCALE 1 and an integer BZERO (32768 for unsigned sensor data, what
// write_fits_u16 writes): raw + BZERO is exact in int32 and in double, so (float) of either
// is the same number; the int32 form vectorises.
void convert_offset16(const std::uint8_t* raw, float* out, std::size_t n, std::int32_t offset) {
  for (std::size_t i = 0; i < n; ++i) {
    const auto v = static_cast<std::int16_t>((raw[2 * i] << 8) | raw[2 * i + 1]);
    out[i] = static_cast<float>(v + offset);
  }
}

template <int kBitpix>
bool convert_chunk(const std::uint8_t* raw, float* out, std::size_t n, const Header& h) {
  const bool scaled = !(h.bscale == 1.0 && h.bzero == 0.0);
  if constexpr (kBitpix == 16) {
    if (!h.blank && h.bscale == 1.0 && h.bzero == std::round(h.bzero) && std::abs(h.bzero) < 1e7) {
      convert_offset16(raw, out, n, static_cast<std::int32_t>(h.bzero));
      return false;
    }
  }
  if (h.blank) {
    return scaled ? convert_ints<kBitpix, true, true>(raw, out, n, h)
                  : convert_ints<kBitpix, false, true>(raw, out, n, h);
  }
  return scaled ? convert_ints<kBitpix, true, false>(raw, out, n, h)
                : convert_ints<kBitpix, false, false>(raw, out, n, h);
}

// -32: NaN/Inf -> NaN (undefined, as cfitsio), zero and subnormals -> +0 (cfitsio's
// underflow rule), else the value.
bool convert_floats(const std::uint8_t* raw, float* out, std::size_t n) {
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits = be32(raw + 4 * i);
    const std::uint32_t exponent = bits & 0x7F800000U;
    if (exponent == 0x7F800000U) {
      bits = 0x7FC00000U;  // quiet NaN
      any = true;
    } else if (exponent == 0) {
      bits = 0;
    }
    std::memcpy(out + i, &bits, sizeof bits);
  }
  return any;
}

// The image's n raw values lie at the end of out's own storage (`raw`); converts them in
// place, in chunks copied out first: writing floats [i0, i1) only overwrites raw bytes of
// values < i1, all copied already, and the copy lets the compiler vectorise.
bool convert_in_place(const std::uint8_t* raw, float* out, std::size_t n, const Header& h) {
  constexpr std::size_t kChunk = 2048;
  alignas(64) std::uint8_t buf[4 * kChunk];
  const std::size_t bytes = static_cast<std::size_t>(std::abs(h.bitpix) / 8);
  bool any = false;
  for (std::size_t i0 = 0; i0 < n; i0 += kChunk) {
    const std::size_t m = std::min(kChunk, n - i0);
    std::memcpy(buf, raw + bytes * i0, bytes * m);
    switch (h.bitpix) {
      case 8:
        any = convert_chunk<8>(buf, out + i0, m, h) || any;
        break;
      case 16:
        any = convert_chunk<16>(buf, out + i0, m, h) || any;
        break;
      case 32:
        any = convert_chunk<32>(buf, out + i0, m, h) || any;
        break;
      default:
        any = convert_floats(buf, out + i0, m) || any;
        break;
    }
  }
  return any;
}

}  // namespace

bool read_fits_direct(const fs::path& path, Image& image) {
  Fd file;
  file.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (file.fd < 0) return false;
  struct stat st {};
  if (::fstat(file.fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size <= 0) return false;
  const auto file_size = static_cast<std::uint64_t>(st.st_size);
  const auto header = parse_header(file.fd, file_size);
  if (!header) return false;
  const Header& h = *header;
  const std::size_t w = static_cast<std::size_t>(h.width);
  const std::size_t ht = static_cast<std::size_t>(h.height);
  const std::size_t n = w * ht;  // <= kMaxImagePixels (2^28)
  const std::size_t bytes = static_cast<std::size_t>(std::abs(h.bitpix) / 8);
  const std::uint64_t data_bytes = static_cast<std::uint64_t>(n) * bytes;
  const std::uint64_t padded = (data_bytes + kBlock - 1) / kBlock * kBlock;
  // Exactly one HDU, complete to its last block; anything else is cfitsio's to judge.
  if (file_size != h.data_start + padded) return false;

  Image out;
  out.width = static_cast<int>(w);
  out.height = static_cast<int>(ht);
  bool have_saturate = false, have_bitdepth = false;
  apply_fits_cards(path, h.cards, false, out.info, have_saturate, have_bitdepth);
  if (!have_bitdepth) out.info.bit_depth = std::abs(h.bitpix);
  if (!have_saturate) out.info.saturation = fits_default_saturation(h.bitpix, h.bscale, h.bzero);

  out.data.resize(n);
  float* dst = out.data.data();
  bool check = false;
  if (h.bitpix == -64) {
    std::vector<std::uint8_t> raw(static_cast<std::size_t>(data_bytes));
    if (!read_at(file.fd, raw.data(), raw.size(), h.data_start)) return false;
    for (std::size_t i = 0; i < n; ++i) {
      // FITS rows run bottom first, ours top first.
      float* to = dst + (ht - 1 - i / w) * w + i % w;
      const std::uint64_t bits =
          (std::uint64_t{be32(raw.data() + 8 * i)} << 32) | be32(raw.data() + 8 * i + 4);
      const std::uint64_t exponent = bits & 0x7FF0000000000000ULL;
      double d = 0;
      std::memcpy(&d, &bits, sizeof d);
      if (exponent == 0x7FF0000000000000ULL) {
        *to = std::numeric_limits<float>::quiet_NaN();  // NaN/Inf -> undefined
        check = true;
      } else if (exponent == 0) {
        *to = 0.0f;  // zero and subnormals read as +0 (cfitsio's underflow rule)
      } else if (std::abs(d) > static_cast<double>(FLT_MAX)) {
        return false;  // cfitsio reports an overflow
      } else {
        *to = static_cast<float>(d);
      }
    }
  } else {
    // One read straight into the image's storage, at its end; FITS rows run bottom first
    // (ours top first): the raw rows are swapped, then converted in place.
    auto* base = reinterpret_cast<std::uint8_t*>(dst);
    std::uint8_t* raw = base + (4 * n - static_cast<std::size_t>(data_bytes));
    if (!read_at(file.fd, raw, static_cast<std::size_t>(data_bytes), h.data_start)) return false;
    const std::size_t row = w * bytes;
    for (std::size_t j = 0; j < ht / 2; ++j) {
      std::swap_ranges(raw + j * row, raw + (j + 1) * row, raw + (ht - 1 - j) * row);
    }
    check = convert_in_place(raw, dst, n, h);
  }
  if (check) check_finite(path, out);
  image = std::move(out);
  return true;
}

}  // namespace startrail::detail
