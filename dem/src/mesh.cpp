// Triangle-mesh walls: closest points (Ericson 5.1.5) and builders.
#include "rstdem/dem/mesh.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace rstdem::dem {

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;  // vertex region a
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;  // vertex region b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;  // edge ab
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;  // vertex region c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;  // edge ac
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);  // edge bc
  const double denom = 1.0 / (va + vb + vc);  // face interior
  return a + ab * (vb * denom) + ac * (vc * denom);
}

bool mesh_closest(const Wall& w, const Vec3& x, double& distance_m, Vec3& normal) {
  const Mat3 R = mesh_rotation(w);
  const Vec3 p = R.transpose() * (x - w.point_m);  // one transform of the sphere instead of every vertex
  double best = std::numeric_limits<double>::infinity();
  Vec3 best_q = Vec3::Zero();
  // Strict '<': of equally close triangles (shared edge/vertex) the first one wins, deterministically; the
  // point and hence the normal are the same for all of them.
  for (const Triangle& t : w.mesh_triangles_m) {
    const Vec3 q = closest_point_on_triangle(p, t.a, t.b, t.c);
    const double d2 = (p - q).squaredNorm();
    if (d2 < best) { best = d2; best_q = q; }
  }
  if (!(best > 0.0) || best == std::numeric_limits<double>::infinity()) return false;
  distance_m = std::sqrt(best);
  normal = R * ((p - best_q) * (1.0 / distance_m));
  return true;
}

void mesh_bounds(const Wall& w, Vec3& lo, Vec3& hi) {
  const Mat3 R = mesh_rotation(w);
  lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (const Triangle& t : w.mesh_triangles_m)
    for (const Vec3* v : {&t.a, &t.b, &t.c}) {
      const Vec3 x = w.point_m + R * *v;
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
}

std::vector<Triangle> make_box_mesh(const Vec3& centre, const Vec3& h, const Mat3& rotation) {
  auto corner = [&](int i) {
    const Vec3 local((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
    return Vec3(centre + rotation * local);
  };
  // Faces as corner quadruples, counter-clockwise seen from outside.
  static constexpr int kFaces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  std::vector<Triangle> out;
  out.reserve(12);
  for (const auto& f : kFaces) {
    out.push_back({corner(f[0]), corner(f[1]), corner(f[2])});
    out.push_back({corner(f[0]), corner(f[2]), corner(f[3])});
  }
  return out;
}

std::vector<Triangle> make_rect_mesh(const Vec3& centre, const Vec3& half_u, const Vec3& half_v) {
  const Vec3 p00 = centre - half_u - half_v, p10 = centre + half_u - half_v, p11 = centre + half_u + half_v,
             p01 = centre - half_u + half_v;
  return {{p00, p10, p11}, {p00, p11, p01}};
}

Wall make_mesh_wall(const Vec3& point_m, std::vector<Triangle> triangles, std::int32_t material) {
  Wall w;
  w.shape = WallShape::Mesh;
  w.point_m = point_m;
  w.normal = Vec3::UnitZ();
  w.material = material;
  w.mesh_triangles_m = std::move(triangles);
  return w;
}

Wall make_radial_bars(const Vec3& axis_point, int n_bars, double r_inner, double r_outer, double z_base, double bar_height,
                      double bar_width, double sector_start_rad, double sector_angle_rad, std::int32_t material) {
  if (n_bars < 1 || !(r_outer > r_inner && r_inner >= 0.0) || !(bar_height > 0.0) || !(bar_width > 0.0) || !(sector_angle_rad > 0.0))
    throw std::invalid_argument("make_radial_bars: need n_bars >= 1, 0 <= r_inner < r_outer, positive height, width, angle");
  std::vector<Triangle> tris;
  const double r_mid = 0.5 * (r_inner + r_outer);
  const Vec3 half(0.5 * (r_outer - r_inner), 0.5 * bar_width, 0.5 * bar_height);
  for (int k = 0; k < n_bars; ++k) {
    const double angle = sector_start_rad + (k + 0.5) * sector_angle_rad / n_bars;
    const Mat3 rot = Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 centre(r_mid * std::cos(angle), r_mid * std::sin(angle), z_base + 0.5 * bar_height - axis_point.z());
    const std::vector<Triangle> box = make_box_mesh(centre, half, rot);
    tris.insert(tris.end(), box.begin(), box.end());
  }
  return make_mesh_wall(axis_point, std::move(tris), material);
}

}  // namespace rstdem::dem
