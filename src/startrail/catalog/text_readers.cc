#include "startrail/catalog/text_readers.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>

#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

std::string read_text(const std::filesystem::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("cannot open {} '{}'", what, path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string trim(const std::string& s) {
  std::size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  std::size_t e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

struct HipField {
  int index;
  const char* name;
};
constexpr HipField kHip{1, "HIP"}, kVmag{5, "Vmag"}, kRAdeg{8, "RAdeg"}, kDEdeg{9, "DEdeg"},
    kPlx{11, "Plx"}, kPmRA{12, "pmRA"}, kPmDE{13, "pmDE"}, kBV{37, "B-V"};

// Parses a field as a number; returns false if blank. Throws on garbage.
bool hip_number(const std::vector<std::string>& fields, HipField f, const std::string& source,
                std::size_t line, double& out) {
  if (static_cast<std::size_t>(f.index) >= fields.size()) return false;
  std::string s = trim(fields[static_cast<std::size_t>(f.index)]);
  if (s.empty()) return false;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (*first == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec != std::errc() || ptr != last || !std::isfinite(out)) {
    throw Error(fmt::format("{}:{}: field H{} ({}): expected a number, got '{}'", source, line,
                            f.index, f.name, s));
  }
  return true;
}

}  // namespace

TextCatalog parse_hip_main(const std::string& text, const std::string& source_name) {
  TextCatalog cat;
  std::istringstream in(text);
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) continue;
    ++cat.lines_read;
    std::vector<std::string> fields;
    std::size_t start = 0;
    while (true) {
      std::size_t bar = line.find('|', start);
      fields.push_back(
          line.substr(start, bar == std::string::npos ? std::string::npos : bar - start));
      if (bar == std::string::npos) break;
      start = bar + 1;
    }
    if (fields.size() < 14) {
      throw Error(fmt::format(
          "{}:{}: expected a hip_main.dat line with '|'-separated fields H0..H77, got {} field{}",
          source_name, line_no, fields.size(), fields.size() == 1 ? "" : "s"));
    }
    if (trim(fields[0]) != "H") {
      throw Error(fmt::format("{}:{}: field H0 (Catalog): expected 'H', got '{}'", source_name,
                              line_no, trim(fields[0])));
    }
    CatalogStar s;
    {
      std::string h = trim(fields[kHip.index]);
      long long v = 0;
      auto [ptr, ec] = std::from_chars(h.data(), h.data() + h.size(), v);
      if (h.empty() || ec != std::errc() || ptr != h.data() + h.size() || v <= 0) {
        throw Error(fmt::format("{}:{}: field H{} ({}): expected a positive integer, got '{}'",
                                source_name, line_no, kHip.index, kHip.name, h));
      }
      s.hip = v;
    }
    double ra = 0, dec = 0, vmag = 0;
    bool has_ra = hip_number(fields, kRAdeg, source_name, line_no, ra);
    bool has_dec = hip_number(fields, kDEdeg, source_name, line_no, dec);
    bool has_v = hip_number(fields, kVmag, source_name, line_no, vmag);
    double plx = 0, pmra = 0, pmde = 0, bv = 0;
    hip_number(fields, kPlx, source_name, line_no, plx);
    hip_number(fields, kPmRA, source_name, line_no, pmra);
    hip_number(fields, kPmDE, source_name, line_no, pmde);
    bool has_bv = hip_number(fields, kBV, source_name, line_no, bv);
    if (has_ra != has_dec) {
      throw Error(
          fmt::format("{}:{}: fields H8 (RAdeg) and H9 (DEdeg): one is blank, the other not",
                      source_name, line_no));
    }
    if (!has_ra) {
      ++cat.skipped_no_astrometry;
      continue;
    }
    if (!has_v) {
      ++cat.skipped_no_vmag;
      continue;
    }
    if (ra < 0 || ra >= 360 || dec < -90 || dec > 90) {
      throw Error(fmt::format("{}:{}: fields H8/H9 (RAdeg/DEdeg): position {} {} out of range",
                              source_name, line_no, ra, dec));
    }
    s.ra_deg = ra;
    s.dec_deg = dec;
    s.vmag = vmag;
    s.parallax_mas = plx;
    s.pmra_masyr = pmra;
    s.pmdec_masyr = pmde;
    s.bv = has_bv ? bv : std::numeric_limits<double>::quiet_NaN();
    s.epoch_jyear = 1991.25;  // I/239: ICRS positions at epoch J1991.25
    s.unit = radec_to_unit(ra, dec);
    cat.stars.push_back(s);
  }
  return cat;
}

TextCatalog read_hip_main(const std::filesystem::path& path) {
  return parse_hip_main(read_text(path, "Hipparcos catalog"), path.string());
}

TextCatalog parse_catalog_csv(const std::string& text, const std::string& source_name,
                              double default_epoch_jyear) {
  // A '# epoch J2016.5' comment (before any data) sets the default epoch.
  {
    std::istringstream in(text.rfind("\xEF\xBB\xBF", 0) == 0 ? text.substr(3) : text);
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty() || line[0] != '#') break;
      std::string body = trim(line.substr(1));
      if (body.rfind("epoch", 0) == 0) {
        std::string v = trim(body.substr(5));
        if (!v.empty() && (v[0] == 'J' || v[0] == 'j')) v = v.substr(1);
        double e = 0;
        auto [ptr, ec] = std::from_chars(v.data(), v.data() + v.size(), e);
        if (!v.empty() && ec == std::errc() && ptr == v.data() + v.size()) {
          if (!(e >= 1000 && e <= 3000))
            throw Error(
                fmt::format("{}: '# epoch {}': expected a Julian year between 1000 and "
                            "3000",
                            source_name, v));
          default_epoch_jyear = e;
        }
      }
    }
  }
  CsvTable t = CsvTable::parse(text, source_name);
  TextCatalog cat;
  const bool has_hip = t.has_column("hip");
  const bool has_id = t.has_column("id");
  const std::size_t c_ra = t.column("ra_deg");
  const std::size_t c_dec = t.column("dec_deg");
  const std::size_t c_v = t.column("vmag");
  auto opt = [&](const char* name) -> long {
    return t.has_column(name) ? static_cast<long>(t.column(name)) : -1L;
  };
  const long c_pmra = opt("pmra_mas_yr"), c_pmdec = opt("pmdec_mas_yr"), c_bv = opt("bv"),
             c_plx = opt("parallax_mas"), c_ep = opt("epoch");
  const std::size_t c_hip = has_hip ? t.column("hip") : (has_id ? t.column("id") : 0);
  auto get = [&](std::size_t row, long col, double fallback) {
    if (col < 0) return fallback;
    const auto c = static_cast<std::size_t>(col);
    if (t.text(row, c).empty()) return fallback;
    return t.number(row, c);
  };
  std::map<std::tuple<long long, double, double>, std::size_t> seen;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    ++cat.lines_read;
    CatalogStar s;
    if (has_hip || has_id) {
      if (!t.text(r, c_hip).empty()) {
        s.hip = t.integer(r, c_hip);
        if (s.hip < 0) {
          throw Error(fmt::format("{}:{}: column '{}': expected a non-negative integer, got '{}'",
                                  source_name, t.line_of(r), t.header()[c_hip], t.text(r, c_hip)));
        }
      }
    }
    s.ra_deg = t.number(r, c_ra);
    s.dec_deg = t.number(r, c_dec);
    s.vmag = t.number(r, c_v);
    if (s.dec_deg < -90 || s.dec_deg > 90) {
      throw Error(fmt::format("{}:{}: column 'dec_deg': {} is outside [-90, 90]", source_name,
                              t.line_of(r), s.dec_deg));
    }
    s.ra_deg = std::fmod(s.ra_deg, 360.0);
    if (s.ra_deg < 0) s.ra_deg += 360.0;
    s.pmra_masyr = get(r, c_pmra, 0.0);
    s.pmdec_masyr = get(r, c_pmdec, 0.0);
    s.bv = get(r, c_bv, std::numeric_limits<double>::quiet_NaN());
    s.parallax_mas = get(r, c_plx, 0.0);
    s.epoch_jyear = get(r, c_ep, default_epoch_jyear);
    if (!(s.epoch_jyear >= 1000 && s.epoch_jyear <= 3000))
      throw Error(
          fmt::format("{}:{}: column 'epoch': {:g} is not a Julian year between 1000 and "
                      "3000",
                      source_name, t.line_of(r), s.epoch_jyear));
    if (!(std::abs(s.vmag) < 100))
      throw Error(fmt::format("{}:{}: column 'vmag': {:g} is not a magnitude (|V| < 100)",
                              source_name, t.line_of(r), s.vmag));
    // A repeated row would be merged with its twin and the star made brighter: refused.
    const auto [it, fresh] =
        seen.emplace(std::make_tuple(s.hip, s.ra_deg, s.dec_deg), t.line_of(r));
    if (!fresh)
      throw Error(
          fmt::format("{}:{}: the star (hip {}, ra {}, dec {}) repeats line {}; list each "
                      "star once",
                      source_name, t.line_of(r), s.hip, s.ra_deg, s.dec_deg, it->second));
    s.unit = radec_to_unit(s.ra_deg, s.dec_deg);
    cat.stars.push_back(s);
  }
  return cat;
}

TextCatalog read_catalog_csv(const std::filesystem::path& path, double default_epoch_jyear) {
  return parse_catalog_csv(read_text(path, "star catalog CSV"), path.string(), default_epoch_jyear);
}

}  // namespace startrail
