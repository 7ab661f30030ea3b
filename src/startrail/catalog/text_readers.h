#pragma once
// Text star catalogs: Hipparcos hip_main.dat (CDS I/239) and a plain CSV.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/catalog/star_catalog.h"

namespace startrail {

struct TextCatalog {
  std::vector<CatalogStar> stars;
  std::size_t lines_read = 0;             // data lines seen
  std::size_t skipped_no_astrometry = 0;  // hip_main: no RAdeg/DEdeg (no astrometric solution)
  std::size_t skipped_no_vmag = 0;        // hip_main: blank Vmag
};

// hip_main.dat: one star per line, fields separated by '|' (field k = label Hk of the
// I/239 ReadMe): H1 HIP, H5 Vmag, H8 RAdeg, H9 DEdeg (ICRS, epoch J1991.25), H11 Plx (mas),
// H12 pmRA (μα·cosδ, mas/yr), H13 pmDE (mas/yr), H37 B−V. Blank optional fields read as 0
// (parallax, proper motion) or NaN (B−V); lines without RAdeg/DEdeg or Vmag are skipped and
// counted. Anything else malformed throws Error "file:line: field Hk (name): ...".
TextCatalog read_hip_main(const std::filesystem::path& path);
TextCatalog parse_hip_main(const std::string& text, const std::string& source_name);

// CSV (core/csv.h rules, '#' comment lines skipped) with a header row naming the columns:
// required ra_deg, dec_deg, vmag; optional hip (or id), pmra_mas_yr (μα·cosδ),
// pmdec_mas_yr, bv, parallax_mas, epoch (Julian year of ra/dec). Empty optional fields count
// as missing. Rows without an epoch column get `default_epoch_jyear`. A '# epoch J2016.5'
// comment line before the header sets the default epoch (as written by
// `startrail catalog export`). Malformed values throw Error "file:line: column ...".
TextCatalog read_catalog_csv(const std::filesystem::path& path, double default_epoch_jyear);
TextCatalog parse_catalog_csv(const std::string& text, const std::string& source_name,
                              double default_epoch_jyear);

}  // namespace startrail
