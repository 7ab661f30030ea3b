#pragma once
// FITS header cards -> FrameInfo: the one interpretation shared by the cfitsio reader
// (fits_io.cc) and the direct reader (fits_direct.cc), so both give the same FrameInfo.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "startrail/image/image.h"

namespace startrail::detail {

// One header card as cfitsio's fits_read_keyn returns it: the keyword name and the value
// text (a string value still quoted, '' not yet undone; a number or logical as its token).
// `long_text` is the whole text of a string continued on CONTINUE cards (FITS 4.0 §4.2.1.2),
// as cfitsio's fits_read_key_longstr assembles it, when the value ends with '&'.
struct FitsCard {
  std::string name;
  std::string value;
  std::optional<std::string> long_text;
};

std::string fits_trim(std::string_view s);
// 'It''s  ' -> It's (trailing blanks are not significant in FITS strings); false if `value`
// is not a quoted string.
bool fits_unquote(const std::string& value, std::string& out);
// A finite number (FITS 'D' exponents allowed); false otherwise.
bool parse_fits_number(const std::string& text, double& out);
// Cards that describe the file's structure (never copied into FrameInfo::keywords).
bool is_structural_fits_key(const std::string& key, bool compressed);

// Fills info from the cards (in header order); throws Error naming the file for a card
// startrail reads (TIME_S, EXPTIME, SATURATE, BITDEPTH, Q0..Q3) with a bad value.
void apply_fits_cards(const std::filesystem::path& path, const std::vector<FitsCard>& cards,
                      bool compressed, FrameInfo& info, bool& have_saturate, bool& have_bitdepth);

// Saturation of a BITPIX image without a SATURATE card: the raw type's extreme × BSCALE +
// BZERO for integers, FLT_MAX for floating point.
double fits_default_saturation(int bitpix, double bscale, double bzero);

}  // namespace startrail::detail
