// `startrail database`: the star identification database (4-star pattern hash) for a field of
// view (or a range of fields) and a magnitude limit, saved for `attitude` and `solve`.
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include "startrail/attitude/pattern_database.h"
#include "startrail/catalog/star_catalog.h"
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"

namespace startrail::cli {

void add_database_command(CLI::App& app) {
  struct Args {
    double fov = 0, fov_range = 0, mag = 6.5, epoch = 2000.0, tolerance = 0.01;
    int per_fov = PatternDatabaseOptions{}.pattern_stars_per_fov;
    std::string out, catalog_dir;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "database", "Build the star identification database (4-star patterns) for a field of view");
  cmd->add_option("--fov-deg", a->fov, "horizontal field of view of the camera, degrees")
      ->required();
  cmd->add_option("--fov-range", a->fov_range,
                  "serve fields within ±this fraction of --fov-deg (e.g. 0.3: 0.7–1.3×); "
                  "adds pattern levels 1.35× apart")
      ->capture_default_str();
  cmd->add_option("--mag", a->mag, "keep catalog stars with V < mag")->capture_default_str();
  cmd->add_option("--epoch", a->epoch,
                  "Julian epoch of the star directions (proper motion applied), e.g. 2026.9")
      ->capture_default_str();
  cmd->add_option("--pattern-stars", a->per_fov, "pattern stars per field")->capture_default_str();
  cmd->add_option("--ratio-tolerance", a->tolerance, "largest edge-ratio error matched")
      ->capture_default_str();
  cmd->add_option("--catalog-dir", a->catalog_dir,
                  "Stellarium star folder (default: $STARTRAIL_CATALOG_DIR or " +
                      std::string(kDefaultStellariumDir) + ")");
  cmd->add_option("--out", a->out, "output database file (written atomically)")->required();
  cmd->callback([a] {
    if (!(a->fov > 0)) throw Error("--fov-deg must be positive");
    if (!(a->fov_range >= 0 && a->fov_range < 0.9)) throw Error("--fov-range must be in [0, 0.9)");
    OutputPlan plan;  // the output checked before the catalog is read (core/output_plan.h)
    const std::filesystem::path out = plan.add_file("--out", a->out);
    const auto t0 = std::chrono::steady_clock::now();
    CatalogOptions co;
    co.dir = a->catalog_dir;
    co.max_vmag = a->mag;
    co.epoch_jyear = a->epoch;
    StarCatalog cat = StarCatalog::load(co);
    PatternDatabaseOptions o;
    o.fov_min_deg = a->fov * (1 - a->fov_range);
    o.fov_max_deg = a->fov * (1 + a->fov_range);
    o.max_vmag = a->mag;
    o.pattern_stars_per_fov = a->per_fov;
    o.ratio_tolerance = a->tolerance;
    PatternDatabase db = PatternDatabase::build(cat, o);
    db.save(out);
    plan.commit();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fputs(db.summary().c_str(), stdout);
    std::printf("wrote %s in %.2f s\n", a->out.c_str(), s);
  });
}

}  // namespace startrail::cli
