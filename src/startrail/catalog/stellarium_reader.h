#pragma once
// Reader of Stellarium's binary star catalog files (stars_L_0v0_8.cat, type 0 = 28-byte
// Hipparcos records), as shipped by the Debian package stellarium-data. Format details and
// the facts this decoder was checked against: shared/docs/CATALOG.md.
//
// Decoded per record: HIP number, position (at the catalog's own epoch, which the file does
// not state; see StarCatalog for the epoch rule), V (+0.025 midpoint correction), B−V,
// proper motion (the catalog builder's encoding), parallax.
#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/catalog/star_catalog.h"

namespace startrail {

inline constexpr std::uint32_t kStellariumMagic = 0x835F040Au;

struct StellariumHeader {
  std::uint32_t magic = 0;
  int type = 0, major = 0, minor = 0, level = 0;
  int mag_min_millimag = 0, mag_range_millimag = 0, mag_steps = 0;
};

struct StellariumFile {
  std::filesystem::path path;
  StellariumHeader header;
  std::vector<std::uint32_t> zone_counts;  // 20·4^level
  std::vector<CatalogStar> stars;          // file order; epoch_jyear left at 1991.25
  std::vector<int> component;              // component byte per record (same order)
};

// One triangle of the subdivided icosahedron with its zone frame.
struct IcosahedronZone {
  Eigen::Vector3d corner[3];
  Eigen::Vector3d center;  // C = norm(c0+c1+c2)
  Eigen::Vector3d axis0;   // A0 = norm(ẑ × C)
  Eigen::Vector3d axis1;   // A1 = C × A0
};

// All 20·4^level zones in Stellarium's order.
std::vector<IcosahedronZone> icosahedron_zones(int level);
// Position scale S (radians per unit of x0/x1) of a file of that level.
double stellarium_position_scale(int level);

// Decodes a whole file. Throws Error naming the path for a missing/unreadable file, a bad
// magic number, an unsupported type/version, or a truncated/oversized file.
StellariumFile read_stellarium_file(const std::filesystem::path& path);
// Same, from bytes already in memory (`source_name` used in messages).
StellariumFile parse_stellarium(const std::vector<unsigned char>& bytes,
                                const std::string& source_name);

// The builder's proper-motion encoding: (dx0, dx1) at direction s in the zone frame →
// (μα·cosδ, μδ) in mas/yr.
Eigen::Vector2d decode_stellarium_proper_motion(const Eigen::Vector3d& s,
                                                const IcosahedronZone& zone, int dx0, int dx1);

// True if the star's decoded RA and Dec both lie within 0.75 quantization steps of the
// file's position scale (stellarium_position_scale(level)) of a multiple of 1e-6°, the
// signature of positions copied from a J2000 source with 6 decimals in degrees. By chance
// a star passes with probability ≈ (1.5·S/1e-6°)² ≈ 0.1 % (level 0), 0.03 % (level 1).
bool on_microdegree_grid(const CatalogStar& star, int level);

}  // namespace startrail
