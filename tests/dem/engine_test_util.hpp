#pragma once
// Small builders shared by the engine tests.
#include <gtest/gtest.h>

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

/// Hertz's force between a sphere of radius R and a flat wall at overlap delta: F = 4/3 E* sqrt(R) delta^1.5.
inline double hertz_wall_force_N(const Material& m, const WallMaterial& w, double radius_m, double overlap_m) {
  const double e_star = particle_wall_pair(m, w, ContactOptions{}).eff_youngs_modulus_Pa;
  return 4.0 / 3.0 * e_star * std::sqrt(radius_m) * std::pow(overlap_m, 1.5);
}

/// The floor z = 0, facing up.
inline Wall floor_plane() { return plane(Vec3::Zero(), Vec3::UnitZ()); }

/// A 90 degree annular sector about the z axis from z = 0 to `height_m` (the quarter cell's insertion shape).
inline InsertionRegion quarter_annulus(double inner_radius_m, double outer_radius_m, double height_m) {
  InsertionRegion a;
  a.annulus = true;
  a.inner_radius_m = inner_radius_m;
  a.outer_radius_m = outer_radius_m;
  a.angle_rad = std::numbers::pi / 2;
  a.lo = Vec3(0, 0, 0);
  a.hi = Vec3(0, 0, height_m);
  return a;
}

/// One sphere (radius 1 mm unless given, soft material, restitution 0.3) released at x0 above `floor` (wall 0), with
/// gravity: the wall tests' single-contact case, whose rest state is Hertz at the sphere's weight.
struct OneSphere {
  Simulation sim;
  Material m = soft_material(0.3, 0.5);
  WallMaterial w = wall_like(m, 0.5, 0.3);
  double radius_m;
  OneSphere(const Vec3& x0, const Wall& floor, const Vec3& v0 = Vec3::Zero(), double radius = 1e-3) : radius_m(radius) {
    System& s = sim.system;
    s.materials = {inertia_of(m)};
    s.settings.dt_s = 1e-5;
    s.settings.skin_m = 0.2e-3;
    s.add_particle(x0, radius, 0, v0);
    s.add_wall(floor);
    sim.use_law(m, w, ContactOptions{});
  }
  double weight_N() const { return sim.system.particles.mass_kg[0] * 9.81; }
  double hertz_N(double overlap_m) const { return hertz_wall_force_N(m, w, radius_m, overlap_m); }
};

/// A servo lid (wall 1, above the sphere resting on wall 0, facing down) driven to 0.01 N: it must settle on the
/// sphere with that load, and the floor must carry the lid's load plus the weight. Shared by the plane and mesh lids.
inline void expect_servo_lid_reaches_target_force(OneSphere& o, Wall lid) {
  System& s = o.sim.system;
  lid.servo = true;
  lid.servo_target_N = 0.01;
  lid.servo_gain_m_Ns = 0.5;
  lid.servo_max_speed_m_s = 0.01;
  s.add_wall(lid);
  o.sim.run(40000);
  EXPECT_NEAR(s.walls[1].load_N(), 0.01, 1e-4 * 0.01);
  EXPECT_NEAR(s.walls[0].load_N(), 0.01 + o.weight_N(), 1e-4 * 0.01);
  EXPECT_LT(s.walls[1].point_m.z(), 2.0e-3) << "the lid moved down onto the sphere";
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
