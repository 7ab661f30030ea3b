// `startrail catalog`: summary of the star catalog, cone queries, CSV export.
//   startrail catalog [--mag 7.5]                 summary of what was read
//   startrail catalog query --ra --dec --radius   stars in a cone, brightest first
//   startrail catalog export --mag --out          CSV at a stated epoch (atomic)
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "startrail/catalog/star_catalog.h"
#include "startrail/cli/commands.h"
#include "startrail/cli/option_checks.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/geometry/rotation.h"

namespace startrail::cli {
namespace {

struct CatalogArgs {
  std::string catalog_dir;
  std::string source = "stellarium";
  std::string file;
  std::string epoch_rule = "grid";
  double merge_radius_arcsec = 5.0;
  double mag = 6.5;
  double epoch = 2000.0;
};

// The options a command defines, so a subcommand can take what was given before its name
// (`catalog --epoch 2100 query …` means the same as `catalog query --epoch 2100 …`).
struct CatalogOptionRefs {
  CLI::Option *dir = nullptr, *source = nullptr, *file = nullptr, *rule = nullptr, *merge = nullptr,
              *epoch = nullptr, *mag = nullptr;
};

// Copies into `to` every option given to the parent `catalog` but not to the subcommand.
void inherit(const CatalogArgs& from, const CatalogOptionRefs& f, CatalogArgs& to,
             const CatalogOptionRefs& t) {
  auto given_above = [](const CLI::Option* parent, const CLI::Option* sub) {
    return parent->count() > 0 && sub->count() == 0;
  };
  if (given_above(f.dir, t.dir)) to.catalog_dir = from.catalog_dir;
  if (given_above(f.source, t.source)) to.source = from.source;
  if (given_above(f.file, t.file)) to.file = from.file;
  if (given_above(f.rule, t.rule)) to.epoch_rule = from.epoch_rule;
  if (given_above(f.merge, t.merge)) to.merge_radius_arcsec = from.merge_radius_arcsec;
  if (given_above(f.epoch, t.epoch)) to.epoch = from.epoch;
  if (given_above(f.mag, t.mag)) to.mag = from.mag;
}

CatalogOptionRefs add_source_options(CLI::App* cmd, CatalogArgs& a) {
  CatalogOptionRefs r;
  r.dir =
      cmd->add_option("--catalog-dir", a.catalog_dir,
                      "folder of Stellarium's star files (empty: $STARTRAIL_CATALOG_DIR, else " +
                          std::string(kDefaultStellariumDir) + ")")
          ->capture_default_str();
  r.source =
      cmd->add_option("--source", a.source,
                      "catalog format: stellarium (Debian stellarium-data), hip_main (Hipparcos "
                      "hip_main.dat, needs --file) or csv (columns hip,ra_deg,dec_deg,vmag"
                      "[,pmra_mas_yr,pmdec_mas_yr,bv,epoch], needs --file)")
          ->check(CLI::IsMember({"stellarium", "hip_main", "csv"}))
          ->capture_default_str();
  r.file = cmd->add_option("--file", a.file, "input file for --source hip_main or csv")
               ->capture_default_str();
  r.rule =
      cmd->add_option("--epoch-rule", a.epoch_rule,
                      "Stellarium only: how each position's epoch is decided: grid (positions on a "
                      "1e-6 deg grid are J2000, others J1991.25), magnitude (V < 2 J2000), j1991, "
                      "j2000")
          ->check(CLI::IsMember({"grid", "magnitude", "j1991", "j2000"}))
          ->capture_default_str();
  r.merge =
      cmd->add_option("--merge-radius", a.merge_radius_arcsec,
                      "merge entries of the same HIP number closer than this, arcsec (0: off)")
          ->capture_default_str()
          ->check(in_range(0, 3600, "arcsec"));
  return r;
}

CLI::Option* add_epoch_option(CLI::App* cmd, CatalogArgs& a) {
  return cmd
      ->add_option("--epoch", a.epoch,
                   "Julian epoch (years) to propagate positions to with proper motion, "
                   "e.g. 2016.5")
      ->capture_default_str()
      ->check(in_range(1000, 3000, "yr"));
}

StarCatalog load(const CatalogArgs& a) {
  if (!std::isfinite(a.mag)) throw Error("--mag must be a finite magnitude");
  if (!std::isfinite(a.epoch) || a.epoch < 1000 || a.epoch > 3000) {
    throw Error(fmt::format("--epoch {} is not a Julian year between 1000 and 3000", a.epoch));
  }
  if (!(a.merge_radius_arcsec >= 0)) throw Error("--merge-radius must be ≥ 0");
  CatalogOptions o;
  const std::map<std::string, CatalogSource> sources{{"stellarium", CatalogSource::stellarium},
                                                     {"hip_main", CatalogSource::hip_main},
                                                     {"csv", CatalogSource::csv}};
  const std::map<std::string, StellariumEpochRule> rules{
      {"grid", StellariumEpochRule::microdegree_grid},
      {"magnitude", StellariumEpochRule::magnitude},
      {"j1991", StellariumEpochRule::all_j1991},
      {"j2000", StellariumEpochRule::all_j2000}};
  o.source = sources.at(a.source);
  o.dir = a.catalog_dir;
  o.file = a.file;
  o.max_vmag = a.mag;
  o.epoch_jyear = a.epoch;
  o.merge_radius_arcsec = a.merge_radius_arcsec;
  o.stellarium_epoch_rule = rules.at(a.epoch_rule);
  if (o.source != CatalogSource::stellarium && a.file.empty()) {
    throw Error("--source hip_main/csv needs --file");
  }
  return StarCatalog::load(o);
}

std::string fmt_bv(double bv) {
  return std::isnan(bv) ? std::string("") : fmt::format("{:.3f}", bv);
}

void print_summary(const StarCatalog& c, const CatalogArgs& a) {
  const CatalogSummary& s = c.summary();
  std::string files;
  for (const auto& f : s.files_read) files += (files.empty() ? "" : ", ") + f;
  fmt::print("files read:         {}\n", files);
  fmt::print("records read:       {}\n", s.records_read);
  fmt::print("records V < {:<6g} {}\n", a.mag, s.below_mag_limit);
  fmt::print("duplicates merged:  {} (same HIP closer than {:g}\", flux-summed)\n",
             s.duplicates_merged, a.merge_radius_arcsec);
  fmt::print("spurious dropped:   {} (Stellarium's second Arcturus record, V 3.45)\n",
             s.spurious_dropped);
  fmt::print("stars:              {}\n", s.stars);
  if (s.stars > 0) fmt::print("magnitude range:    V {:.3f} .. {:.3f}\n", s.min_vmag, s.max_vmag);
  fmt::print("epoch assumption:   {}\n", s.epoch_assumption);
  fmt::print("catalog epochs:     {} at J1991.25, {} at J2000.0, {} other\n", s.at_j1991,
             s.at_j2000, s.stars - s.at_j1991 - s.at_j2000);
  fmt::print("positions at:       J{:g} (propagated with proper motion)\n", c.epoch());
}

}  // namespace

void add_catalog_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "catalog",
      "Star catalog: summary (no action), 'query' a cone, 'export' a CSV. Reads Stellarium's "
      "catalog (Debian stellarium-data), Hipparcos hip_main.dat or a CSV");
  auto sa = std::make_shared<CatalogArgs>();
  sa->mag = 7.5;
  CatalogOptionRefs top = add_source_options(cmd, *sa);
  top.epoch = add_epoch_option(cmd, *sa);
  top.mag = cmd->add_option("--mag", sa->mag, "magnitude limit of the summary: stars with V < mag")
                ->capture_default_str()
                ->check(in_range(-2, 30, "mag"));

  auto qa = std::make_shared<CatalogArgs>();
  auto* query =
      cmd->add_subcommand("query", "Stars within a radius of a direction, brightest first");
  CatalogOptionRefs qr = add_source_options(query, *qa);
  qr.epoch = add_epoch_option(query, *qa);
  auto ra = std::make_shared<double>(0.0), dec = std::make_shared<double>(0.0),
       radius = std::make_shared<double>(1.0);
  query->add_option("--ra", *ra, "right ascension of the centre, degrees (ICRS)")
      ->required()
      ->check(in_range(-360, 360, "deg"));
  query->add_option("--dec", *dec, "declination of the centre, degrees (ICRS)")
      ->required()
      ->check(in_range(-90, 90, "deg"));
  query->add_option("--radius", *radius, "cone radius, degrees")
      ->capture_default_str()
      ->check(in_range(0, 180, "deg"));
  qr.mag = query->add_option("--mag", qa->mag, "list stars with V < mag")
               ->capture_default_str()
               ->check(in_range(-2, 30, "mag"));
  query->callback([sa, top, qa, qr, ra, dec, radius] {
    inherit(*sa, top, *qa, qr);
    StarCatalog c = load(*qa);
    const Eigen::Vector3d centre = radec_to_unit(*ra, *dec);
    auto idx = c.cone_search(centre, *radius * kDegToRad, qa->mag);
    fmt::print("# {} stars with V < {:g} within {:g} deg of RA {:g} Dec {:g}, positions at J{:g}\n",
               idx.size(), qa->mag, *radius, *ra, *dec, c.epoch());
    fmt::print("{:>7} {:>12} {:>12} {:>7} {:>6} {:>10} {:>10} {:>9} {:>8}\n", "hip", "ra_deg",
               "dec_deg", "vmag", "bv", "pmra", "pmdec", "sep_deg", "cat_ep");
    for (std::size_t i : idx) {
      const CatalogStar& s = c[i];
      double r = 0, d = 0;
      unit_to_radec(s.unit, r, d);
      fmt::print("{:>7} {:>12.7f} {:>12.7f} {:>7.3f} {:>6} {:>10.2f} {:>10.2f} {:>9.5f} {:>8.2f}\n",
                 s.hip, r, d, s.vmag, fmt_bv(s.bv), s.pmra_masyr, s.pmdec_masyr,
                 angle_between(s.unit, centre) * kRadToDeg, s.epoch_jyear);
    }
  });

  auto ea = std::make_shared<CatalogArgs>();
  auto* exp = cmd->add_subcommand(
      "export", "Write stars with V < mag as CSV, positions propagated to --epoch (atomic)");
  CatalogOptionRefs er = add_source_options(exp, *ea);
  er.epoch = add_epoch_option(exp, *ea);
  auto out = std::make_shared<std::string>();
  er.mag = exp->add_option("--mag", ea->mag, "export stars with V < mag")
               ->capture_default_str()
               ->check(in_range(-2, 30, "mag"));
  exp->add_option("--out", *out, "output CSV file (- = standard output)")->required();
  exp->callback([sa, top, ea, er, out] {
    inherit(*sa, top, *ea, er);
    // The output is checked and staged first; it appears only if the whole export worked.
    OutputPlan plan;
    plan.add_input(ea->file);
    plan.add_input(ea->catalog_dir);
    AtomicFile f(plan.add_file("--out", *out, /*allow_stdout=*/true));
    StarCatalog c = load(*ea);
    auto& os = f.stream();
    os << fmt::format("# startrail catalog export: {} stars with V < {:g}\n", c.size(), ea->mag);
    os << fmt::format("# epoch J{:g}\n", c.epoch());
    os << fmt::format("# positions propagated from each star's catalog epoch; {}\n",
                      c.summary().epoch_assumption);
    os << "hip,ra_deg,dec_deg,vmag,bv,pmra_mas_yr,pmdec_mas_yr,parallax_mas,epoch\n";
    for (const auto& s : c.stars()) {
      double r = 0, d = 0;
      unit_to_radec(s.unit, r, d);
      os << fmt::format("{},{:.9f},{:.9f},{:.3f},{},{:.3f},{:.3f},{:.2f},{}\n", s.hip, r, d, s.vmag,
                        fmt_bv(s.bv), s.pmra_masyr, s.pmdec_masyr, s.parallax_mas,
                        format_number(c.epoch()));
    }
    f.commit();
    plan.commit();
    std::fprintf(stderr, "wrote %zu stars (V < %g, epoch J%g) to %s\n", c.size(), ea->mag,
                 c.epoch(), out->c_str());
  });

  cmd->callback([cmd, sa] {
    if (!cmd->get_subcommands().empty()) return;
    print_summary(load(*sa), *sa);
  });
}

}  // namespace startrail::cli
