#pragma once
// Small builders shared by the engine tests.
#include <cmath>
#include <numbers>

#include "rstdem/dem/contact/law.hpp"
#include "rstdem/dem/generate.hpp"
#include "rstdem/dem/simulation.hpp"

namespace rstdem::dem::test {

/// A normal model without its batch form (contact/lanes.hpp): a law with it runs one contact at a time, the
/// reference the engine's lanes are compared with.
template <class Inner>
struct OneContactOnly {
  using Params = typename Inner::Params;
  static Params make_params(const PairMaterial& pm) { return Inner::make_params(pm); }
  static contact::NormalResponse compute(const Params& p, const contact::PairKinematics& k, contact::ContactHistory& h) {
    return Inner::compute(p, k, h);
  }
  static double interaction_range_m(const Params& p, double ri, double rj) { return Inner::interaction_range_m(p, ri, rj); }
};

inline Material soft_material(double restitution = 0.5, double friction = 0.5) {
  Material m;
  m.density_kg_m3 = 1070.0;
  m.shear_modulus_Pa = 1.0e6;
  m.poisson_ratio = 0.28;
  m.restitution = restitution;
  m.static_friction = friction;
  return m;
}

inline WallMaterial wall_like(const Material& m, double friction, double restitution) {
  WallMaterial w;
  w.static_friction = friction;
  w.restitution = restitution;
  w.shear_modulus_Pa = m.shear_modulus_Pa;
  w.poisson_ratio = m.poisson_ratio;
  return w;
}

inline Wall plane(const Vec3& point, const Vec3& normal) {
  Wall w;
  w.shape = WallShape::Plane;
  w.point_m = point;
  w.normal = normal;
  return w;
}

/// Random gas of `n` spheres of radius ~1 mm in a box, with random velocities (no overlaps).
inline void random_gas(System& s, int n, const Vec3& lo, const Vec3& hi, double speed, std::uint64_t seed, double r_std = 0.1e-3) {
  PortableRng rng(seed);
  const SizeDistribution d{2e-3, 2 * r_std, 1.6e-3, 2.4e-3, false};
  InsertionRegion box;
  box.lo = lo;
  box.hi = hi;
  const auto ids = insert_without_overlap(s, box, sample_diameters(d, rng, static_cast<std::size_t>(n)), 0, rng);
  for (std::int64_t id : ids) {
    Vec3& v = s.particles.velocity_m_s[static_cast<std::size_t>(s.index_of(id))];
    for (int a = 0; a < 3; ++a) v[a] = speed * (2 * rng.uniform() - 1);
  }
}

}  // namespace rstdem::dem::test
