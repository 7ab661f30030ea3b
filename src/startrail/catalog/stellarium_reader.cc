#include "startrail/catalog/stellarium_reader.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

constexpr std::size_t kHeaderBytes = 32;
constexpr std::size_t kRecordBytes = 28;

std::int32_t read_i32(const unsigned char* p) {
  std::uint32_t u = static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
                    (static_cast<std::uint32_t>(p[2]) << 16) |
                    (static_cast<std::uint32_t>(p[3]) << 24);
  std::int32_t v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}
std::uint32_t read_u32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

IcosahedronZone make_zone(const Eigen::Vector3d& c0, const Eigen::Vector3d& c1,
                          const Eigen::Vector3d& c2) {
  IcosahedronZone z;
  z.corner[0] = c0;
  z.corner[1] = c1;
  z.corner[2] = c2;
  z.center = (c0 + c1 + c2).normalized();
  z.axis0 = Eigen::Vector3d::UnitZ().cross(z.center).normalized();
  z.axis1 = z.center.cross(z.axis0);
  return z;
}

}  // namespace

std::vector<IcosahedronZone> icosahedron_zones(int level) {
  if (level < 0 || level > 8) throw Error(fmt::format("icosahedron level {} out of range", level));
  const double G = (1.0 + std::sqrt(5.0)) / 2.0;
  const double b = 1.0 / std::sqrt(1.0 + G * G);
  const double a = b * G;
  const Eigen::Vector3d c[12] = {{a, -b, 0}, {a, b, 0}, {-a, b, 0}, {-a, -b, 0},
                                 {0, a, -b}, {0, a, b}, {0, -a, b}, {0, -a, -b},
                                 {-b, 0, a}, {b, 0, a}, {b, 0, -a}, {-b, 0, -a}};
  static constexpr int kFaces[20][3] = {
      {1, 0, 10}, {0, 1, 9},   {0, 9, 6},  {9, 8, 6},  {0, 7, 10}, {6, 7, 0},   {7, 6, 3},
      {6, 8, 3},  {11, 10, 7}, {7, 3, 11}, {3, 2, 11}, {2, 3, 8},  {10, 11, 4}, {2, 4, 11},
      {5, 4, 2},  {2, 8, 5},   {4, 1, 10}, {4, 5, 1},  {5, 9, 1},  {8, 9, 5}};
  std::vector<IcosahedronZone> zones;
  zones.reserve(20);
  for (const auto& f : kFaces) zones.push_back(make_zone(c[f[0]], c[f[1]], c[f[2]]));
  for (int l = 0; l < level; ++l) {
    std::vector<IcosahedronZone> next;
    next.reserve(zones.size() * 4);
    for (const auto& z : zones) {
      const Eigen::Vector3d& c0 = z.corner[0];
      const Eigen::Vector3d& c1 = z.corner[1];
      const Eigen::Vector3d& c2 = z.corner[2];
      Eigen::Vector3d e0 = (c1 + c2).normalized();
      Eigen::Vector3d e1 = (c2 + c0).normalized();
      Eigen::Vector3d e2 = (c0 + c1).normalized();
      next.push_back(make_zone(c0, e2, e1));
      next.push_back(make_zone(e2, c1, e0));
      next.push_back(make_zone(e1, e0, c2));
      next.push_back(make_zone(e0, e1, e2));
    }
    zones = std::move(next);
  }
  return zones;
}

double stellarium_position_scale(int level) {
  if (level < 0 || level > 6) throw Error(fmt::format("catalog level {} out of range 0..6", level));
  static const std::array<double, 7> table = [] {
    std::array<double, 7> t{};
    for (int l = 0; l < 7; ++l) {
      double m = 0;
      for (const auto& z : icosahedron_zones(l)) {
        for (const auto& c : z.corner) {
          const double cc = c.dot(z.center);
          m = std::max(m, std::max(std::abs(c.dot(z.axis0)), std::abs(c.dot(z.axis1))) / cc);
        }
      }
      t[static_cast<std::size_t>(l)] = m / 2147483647.0;
    }
    return t;
  }();
  return table[static_cast<std::size_t>(level)];
}

Eigen::Vector2d decode_stellarium_proper_motion(const Eigen::Vector3d& s,
                                                const IcosahedronZone& zone, int dx0, int dx1) {
  const double m0 = s.dot(zone.axis0);
  const double m1 = s.dot(zone.axis1);
  const double d = 1.0 - m0 * m0 - m1 * m1;
  Eigen::Matrix2d M;
  M << d + m0 * m0, m0 * m1, m0 * m1, d + m1 * m1;
  Eigen::Vector2d rhs(dx0, dx1);
  rhs *= std::pow(d, 1.5) / 10.0;
  return M.partialPivLu().solve(rhs);
}

StellariumFile parse_stellarium(const std::vector<unsigned char>& bytes,
                                const std::string& source_name) {
  StellariumFile f;
  f.path = source_name;
  if (bytes.size() < kHeaderBytes) {
    throw Error(fmt::format("{}: truncated Stellarium catalog: {} bytes, the header alone needs {}",
                            source_name, bytes.size(), kHeaderBytes));
  }
  StellariumHeader& h = f.header;
  h.magic = read_u32(bytes.data());
  h.type = read_i32(bytes.data() + 4);
  h.major = read_i32(bytes.data() + 8);
  h.minor = read_i32(bytes.data() + 12);
  h.level = read_i32(bytes.data() + 16);
  h.mag_min_millimag = read_i32(bytes.data() + 20);
  h.mag_range_millimag = read_i32(bytes.data() + 24);
  h.mag_steps = read_i32(bytes.data() + 28);
  if (h.magic != kStellariumMagic) {
    throw Error(fmt::format("{}: not a Stellarium star catalog: magic 0x{:08X}, expected 0x{:08X}",
                            source_name, h.magic, kStellariumMagic));
  }
  if (h.type != 0) {
    throw Error(fmt::format(
        "{}: unsupported Stellarium catalog type {} (only type 0, 28-byte Hipparcos records)",
        source_name, h.type));
  }
  if (h.major != 0 || h.minor != 8) {
    throw Error(fmt::format("{}: unsupported Stellarium catalog version {}.{} (expected 0.8)",
                            source_name, h.major, h.minor));
  }
  if (h.level < 0 || h.level > 6) {
    throw Error(fmt::format("{}: header level {} out of range 0..6", source_name, h.level));
  }
  if (h.mag_steps <= 0 || h.mag_range_millimag <= 0) {
    throw Error(fmt::format("{}: header magnitude steps {} / range {} must be positive",
                            source_name, h.mag_steps, h.mag_range_millimag));
  }
  const std::size_t zones = 20u << (2 * h.level);
  const std::size_t counts_end = kHeaderBytes + 4 * zones;
  if (bytes.size() < counts_end) {
    throw Error(
        fmt::format("{}: truncated Stellarium catalog: {} bytes, header and {} zone counts need {}",
                    source_name, bytes.size(), zones, counts_end));
  }
  f.zone_counts.resize(zones);
  std::size_t total = 0;
  for (std::size_t z = 0; z < zones; ++z) {
    f.zone_counts[z] = read_u32(bytes.data() + kHeaderBytes + 4 * z);
    total += f.zone_counts[z];
  }
  const std::size_t expected = counts_end + kRecordBytes * total;
  if (bytes.size() != expected) {
    throw Error(
        fmt::format("{}: {} Stellarium catalog: {} bytes, but the zone counts announce {} records "
                    "({} bytes in all)",
                    source_name, bytes.size() < expected ? "truncated" : "oversized", bytes.size(),
                    total, expected));
  }

  const auto zone_list = icosahedron_zones(h.level);
  const double scale = stellarium_position_scale(h.level);
  f.stars.reserve(total);
  f.component.reserve(total);
  const unsigned char* p = bytes.data() + counts_end;
  for (std::size_t z = 0; z < zones; ++z) {
    const IcosahedronZone& zone = zone_list[z];
    for (std::uint32_t k = 0; k < f.zone_counts[z]; ++k, p += kRecordBytes) {
      CatalogStar s;
      s.hip = static_cast<long long>(p[0]) | (static_cast<long long>(p[1]) << 8) |
              (static_cast<long long>(p[2]) << 16);
      const int comp = p[3];
      const std::int32_t x0 = read_i32(p + 4);
      const std::int32_t x1 = read_i32(p + 8);
      const int bv = p[12];
      const int mag = p[13];
      const std::int32_t dx0 = read_i32(p + 16);
      const std::int32_t dx1 = read_i32(p + 20);
      const std::int32_t plx = read_i32(p + 24);
      Eigen::Vector3d pos = zone.center + scale * x0 * zone.axis0 + scale * x1 * zone.axis1;
      Eigen::Vector3d u = pos.normalized();
      double ra = std::atan2(u.y(), u.x()) * kRadToDeg;
      if (ra < 0) ra += 360.0;
      if (ra >= 360.0) ra -= 360.0;
      s.ra_deg = ra;
      s.dec_deg = std::asin(std::clamp(u.z(), -1.0, 1.0)) * kRadToDeg;
      // The encoder rounds V down onto its grid: the true value is in [V, V + step), so the
      // midpoint of a 0.05 mag step is V + 0.025.
      const double step = h.mag_range_millimag / 1000.0 / h.mag_steps;
      s.vmag =
          (h.mag_min_millimag + mag * static_cast<double>(h.mag_range_millimag) / h.mag_steps) /
              1000.0 +
          0.5 * step;
      s.bv = bv * 4.0 / 127.0 - 0.5;
      Eigen::Vector2d pm = decode_stellarium_proper_motion(u, zone, dx0, dx1);
      s.pmra_masyr = pm.x();
      s.pmdec_masyr = pm.y();
      s.parallax_mas = plx / 100.0;
      s.epoch_jyear = 1991.25;
      s.unit = u;
      f.stars.push_back(s);
      f.component.push_back(comp);
    }
  }
  return f;
}

bool on_microdegree_grid(const CatalogStar& star, int level) {
  const double step_deg = stellarium_position_scale(level) * kRadToDeg;
  const double dra =
      (star.ra_deg - std::round(star.ra_deg * 1e6) / 1e6) * std::cos(star.dec_deg * kDegToRad);
  const double ddec = star.dec_deg - std::round(star.dec_deg * 1e6) / 1e6;
  return std::max(std::abs(dra), std::abs(ddec)) < 0.75 * step_deg;
}

StellariumFile read_stellarium_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw Error(fmt::format("cannot open Stellarium catalog file '{}'", path.string()));
  }
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(fmt::format("error reading '{}'", path.string()));
  return parse_stellarium(bytes, path.string());
}

}  // namespace startrail
