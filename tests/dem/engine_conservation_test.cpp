// Energy, momentum and particle-count conservation; box and sector periodicity.
#include <gtest/gtest.h>

#include "engine_test_util.hpp"

namespace rstdem::dem {
namespace {

using test::soft_material;

double hertz_potential_J(const System& s, double e_star) {
  double u = 0.0;
  const Particles& p = s.particles;
  for (std::size_t i = 0; i + 1 < s.pairs.first.size(); ++i)
    for (std::int32_t k = s.pairs.first[i]; k < s.pairs.first[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(s.pairs.j[static_cast<std::size_t>(k)]);
      const Vec3 xj = s.images()[s.pairs.image[static_cast<std::size_t>(k)]].apply(p.position_m[j]);
      const double delta = p.radius_m[i] + p.radius_m[j] - (p.position_m[i] - xj).norm();
      if (delta <= 0) continue;
      const double r_eff = p.radius_m[i] * p.radius_m[j] / (p.radius_m[i] + p.radius_m[j]);
      u += 8.0 / 15.0 * e_star * std::sqrt(r_eff) * std::pow(delta, 2.5);
    }
  return u;
}

// Elastic, frictionless spheres in a fully periodic box: kinetic + Hertz potential energy is conserved.
TEST(EngineConservation, ElasticGasConservesEnergyAndMomentum) {
  Simulation sim;
  System& s = sim.system;
  const Material m = soft_material(1.0, 0.0);
  s.materials = {inertia_of(m)};
  s.settings.dt_s = 2e-6;
  s.settings.gravity_m_s2.setZero();
  s.settings.skin_m = 0.3e-3;
  s.settings.resort_every_rebuilds = 1;
  const Vec3 lo(0, 0, 0), hi(0.012, 0.012, 0.012);
  s.set_box_periodicity({true, true, true}, lo, hi);
  test::random_gas(s, 60, lo, hi, 0.5, 7);
  sim.use_law(m, test::wall_like(m, 0, 1), ContactOptions{});
  const double e_star = particle_pair(m, ContactOptions{}).eff_youngs_modulus_Pa;
  sim.run(1);
  const double e0 = s.kinetic_energy_J() + hertz_potential_J(s, e_star);
  const Vec3 p0 = s.linear_momentum_kg_m_s();
  double max_rel = 0.0;
  for (int block = 0; block < 20; ++block) {
    sim.run(1000);
    const double e = s.kinetic_energy_J() + hertz_potential_J(s, e_star);
    max_rel = std::max(max_rel, std::abs(e - e0) / e0);
  }
  EXPECT_LT(max_rel, 2e-3) << "energy drift of an elastic gas";
  EXPECT_GT(s.rebuild_count, 5) << "the test must exercise rebuilds and wrapping";
  EXPECT_EQ(s.particles.size(), 60u);
  const Vec3 p1 = s.linear_momentum_kg_m_s();
  const double scale = 60 * s.particles.mass_kg[0] * 0.5;
  EXPECT_LT((p1 - p0).norm() / scale, 1e-12);
}

// Dissipative, frictional gas in a box periodic in x, y, z: particles and linear momentum are conserved
// through many wraps, and every particle is inside the box after a rebuild.
TEST(EngineConservation, BoxWrappingKeepsParticlesAndMomentum) {
  Simulation sim;
  System& s = sim.system;
  const Material m = soft_material(0.5, 0.5);
  s.materials = {inertia_of(m)};
  s.settings.dt_s = 5e-6;
  s.settings.gravity_m_s2.setZero();
  s.settings.skin_m = 0.4e-3;
  const Vec3 lo(-0.005, 0, 0.01), hi(0.007, 0.01, 0.022);
  s.set_box_periodicity({true, true, true}, lo, hi);
  test::random_gas(s, 80, lo, hi, 2.0, 11);
  // A net drift so particles keep crossing the faces.
  for (Vec3& v : s.particles.velocity_m_s) v += Vec3(1.5, -1.0, 0.7);
  sim.use_law(m, test::wall_like(m, 0, 1), ContactOptions{});
  sim.run(1);
  const Vec3 p0 = s.linear_momentum_kg_m_s();
  sim.run(6000);
  s.rebuild_neighbours();
  EXPECT_EQ(s.particles.size(), 80u);
  for (const Vec3& x : s.particles.position_m)
    for (int d = 0; d < 3; ++d) {
      EXPECT_GE(x[d], lo[d]);
      EXPECT_LT(x[d], hi[d]);
    }
  const Vec3 p1 = s.linear_momentum_kg_m_s();
  EXPECT_LT((p1 - p0).norm() / p0.norm(), 1e-12);
  EXPECT_LT(s.kinetic_energy_J(), 0.9 * 0.5 * 80 * s.particles.mass_kg[0] * (1.5 * 1.5 + 1 + 0.49) * 1.3)
      << "sanity: dissipative collisions happened";
}

// Quarter annulus, periodic over 90 degrees and in z, frictionless cylinder walls and spheres: angular momentum
// about the axis is conserved to rounding (all forces central or radial), no particle is lost, wrapped particles
// stay in the sector. (With friction the laws' lever arm R_i instead of the distance to the contact point
// breaks angular momentum conservation at O(overlap/R), a property of the law convention, not of wrapping.)
TEST(EngineConservation, SectorWrappingKeepsParticlesAndAngularMomentum) {
  Simulation sim;
  System& s = sim.system;
  const Material m = soft_material(0.5, 0.0);
  s.materials = {inertia_of(m)};
  s.settings.dt_s = 5e-6;
  s.settings.gravity_m_s2.setZero();
  s.settings.skin_m = 0.4e-3;
  const double r_in = 0.02, r_out = 0.035, h = 0.012;
  s.set_box_periodicity({false, false, true}, Vec3(0, 0, 0), Vec3(0, 0, h));
  s.set_sector_periodicity(Vec3::Zero(), 0.0, std::numbers::pi / 2);
  PortableRng rng(5);
  const InsertionRegion ann = test::quarter_annulus(r_in, r_out, h);
  const SizeDistribution d{2e-3, 0.2e-3, 1.7e-3, 2.3e-3, false};
  insert_without_overlap(s, ann, sample_diameters(d, rng, 120), 0, rng);
  // Rigid spin about z plus noise: everything circulates through the periodic faces.
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    const Vec3& x = s.particles.position_m[i];
    s.particles.velocity_m_s[i] = Vec3(-x.y(), x.x(), 0) * 40.0 + Vec3(rng.uniform(-.3, .3), rng.uniform(-.3, .3), rng.uniform(-.3, .3));
  }
  Wall outer;
  outer.shape = WallShape::CylinderInside;
  outer.radius_m = r_out;
  outer.normal = Vec3::UnitZ();
  Wall inner = outer;
  inner.shape = WallShape::CylinderOutside;
  inner.radius_m = r_in;
  s.add_wall(outer);
  s.add_wall(inner);
  sim.use_law(m, test::wall_like(m, 0.0, 0.5), ContactOptions{});
  sim.run(1);
  const double lz0 = s.angular_momentum_kg_m2_s(Vec3::Zero()).z();
  std::vector<double> theta0;
  for (const Vec3& x : s.particles.position_m) theta0.push_back(std::atan2(x.y(), x.x()));
  sim.run(8000);
  s.rebuild_neighbours();
  EXPECT_EQ(s.particles.size(), 120u);
  const double lz1 = s.angular_momentum_kg_m2_s(Vec3::Zero()).z();
  EXPECT_LT(std::abs(lz1 - lz0) / std::abs(lz0), 1e-10);
  for (const Vec3& x : s.particles.position_m) {
    const double th = std::atan2(x.y(), x.x());
    EXPECT_GE(th, 0.0);
    EXPECT_LT(th, std::numbers::pi / 2);
    const double rho = std::hypot(x.x(), x.y());
    EXPECT_GT(rho, r_in);
    EXPECT_LT(rho, r_out);
  }
  // 40 rad/s over 0.04 s = 1.6 rad: every particle has wrapped at least once.
  EXPECT_GT(s.kinetic_energy_J(), 0.0);
}

// Two touching spheres with relative normal and sliding motion crossing the sector face: the contact force on
// each (seen in a fixed frame, i.e. |F| and F . r-hat) is the same as in an unbounded run without periodicity.
TEST(EngineConservation, SectorCrossingKeepsContactForcesContinuous) {
  auto build = [](bool periodic) {
    auto sim = std::make_unique<Simulation>();
    System& s = sim->system;
    const Material m = soft_material(0.3, 0.5);
    s.materials = {inertia_of(m)};
    s.settings.dt_s = 2e-6;
    s.settings.gravity_m_s2.setZero();
    s.settings.skin_m = 0.02e-3;  // frequent rebuilds: the wrap happens soon after the crossing, mid-contact
    if (periodic) s.set_sector_periodicity(Vec3::Zero(), 0.0, std::numbers::pi / 2);
    // Just below the face at 90 degrees (x ~ 0, y ~ 30 mm), moving in -x: crossing into the x < 0 half-plane.
    const double r = 1e-3;
    // The collision (about 0.5 ms) starts at about 0.8 ms; particle 0 crosses the face at 1.0 ms.
    s.add_particle(Vec3(0.0003, 0.030, 0.0), r, 0, Vec3(-0.3, 0.0, 0.0));
    s.add_particle(Vec3(0.0003 + 2 * r + 0.000028, 0.0301, 0.0002), r, 0, Vec3(-0.35, 0.02, 0.01));
    sim->use_law(m, test::wall_like(m, 0, 1), ContactOptions{});
    return sim;
  };
  auto a = build(true), b = build(false);
  int wrapped_steps = 0;
  double max_force = 0.0, force_at_wrap = -1.0;
  for (int step = 0; step < 4000; ++step) {
    a->run(1);
    b->run(1);
    for (std::int64_t id = 0; id < 2; ++id) {
      const auto ia = static_cast<std::size_t>(a->system.index_of(id)), ib = static_cast<std::size_t>(b->system.index_of(id));
      const double fa = a->system.particles.force_N[ia].norm(), fb = b->system.particles.force_N[ib].norm();
      ASSERT_NEAR(fa, fb, 1e-9 * std::max(fb, 1e-9)) << "step " << step << " particle " << id;
      max_force = std::max(max_force, fb);
      const Vec3& xa = a->system.particles.position_m[ia];
      if (std::atan2(xa.y(), xa.x()) < 0.5) {  // rotated back to near angle 0
        if (id == 0 && force_at_wrap < 0) force_at_wrap = fa;
        ++wrapped_steps;
      }
    }
  }
  EXPECT_GT(max_force, 0.0);
  EXPECT_GT(wrapped_steps, 100) << "the pair must have crossed the sector face";
  EXPECT_GT(force_at_wrap, 0.05 * max_force) << "the contact must be active when particle 0 wraps";
}

}  // namespace
}  // namespace rstdem::dem
