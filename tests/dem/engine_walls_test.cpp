// Walls: resting overlap (Hertz), a belt (moving plane), a spinning plane's torque, servo, cylinders, stress.
#include <gtest/gtest.h>

#include "engine_test_util.hpp"

namespace rstdem::dem {
namespace {

using test::soft_material;

using test::OneSphere;

TEST(EngineWalls, SphereComesToRestAtHertzOverlap) {
  OneSphere o(Vec3(0, 0, 1.3e-3), test::floor_plane());
  o.sim.run(20000);
  const System& s = o.sim.system;
  const double delta = o.radius_m - s.particles.position_m[0].z();
  EXPECT_LT(s.particles.velocity_m_s[0].norm(), 1e-6);
  EXPECT_NEAR(o.hertz_N(delta), o.weight_N(), 1e-4 * o.weight_N());
  EXPECT_NEAR(-s.walls[0].force_N.z(), o.weight_N(), 1e-4 * o.weight_N()) << "load on the floor";
}

TEST(EngineWalls, LoveWeberStressOfARestingSphere) {
  OneSphere o(Vec3(0, 0, 1.0e-3), test::floor_plane());
  o.sim.record_every_n_steps = 1;
  o.sim.run(20000);
  const double radius = 1e-3, volume = 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  const std::vector<double> sigma = o.sim.particle_stress_Pa();
  // Branch vector to the contact point (0, 0, -R), force (0, 0, mg): sigma_zz = -R mg / V (compression < 0).
  EXPECT_NEAR(sigma[8], -radius * o.weight_N() / volume, 1e-4 * radius * o.weight_N() / volume);
  EXPECT_NEAR(sigma[0], 0.0, 1e-9);
  const Mat3 region = o.sim.region_stress_Pa(Vec3(-0.01, -0.01, -0.01), Vec3(0.01, 0.01, 0.01));
  EXPECT_NEAR(region(2, 2), -radius * o.weight_N() / 8e-6, 1e-4 * radius * o.weight_N() / 8e-6);
  ASSERT_FALSE(o.sim.system.contacts().empty() && o.sim.system.wall_contacts.size() == 0);
}

// A sphere at rest on a belt that starts moving at u: sliding until rolling, then v = 2/7 u.
TEST(EngineWalls, SphereOnMovingPlaneReachesRollingSpeed) {
  OneSphere o(Vec3(0, 0, 1.0e-3), test::floor_plane());
  o.sim.run(5000);
  const double u = 0.1;
  o.sim.system.walls[0].velocity_m_s = Vec3(u, 0, 0);
  o.sim.run(8000);
  const System& s = o.sim.system;
  EXPECT_NEAR(s.particles.velocity_m_s[0].x(), 2.0 / 7.0 * u, 0.01 * u);
  // Rolling: contact-point velocity equals the belt's, omega_y = v / R... with the sign of rolling forwards.
  EXPECT_NEAR(s.particles.angular_velocity_rad_s[0].y() * 1e-3, -(u - s.particles.velocity_m_s[0].x()), 0.01 * u);
  EXPECT_NEAR(s.walls[0].point_m.x(), u * 8000 * 1e-5, 1e-12) << "the plane's geometry moves";
}

// A plane spinning about z drags a sphere at radius r0: the torque recorded on the wall about its axis is
// exactly what the sphere gains as angular momentum about that axis (gravity and the normal force have none).
TEST(EngineWalls, SpinningPlaneTorqueBalancesSphereAngularMomentum) {
  OneSphere o(Vec3(0, 0, 1.0e-3), test::floor_plane());
  System& s = o.sim.system;
  s.particles.position_m[0] = Vec3(0.01, 0, 1.0e-3);
  o.sim.run(3000);
  s.walls[0].angular_velocity_rad_s = Vec3(0, 0, 5.0);
  const double lz0 = s.angular_momentum_kg_m2_s(Vec3::Zero()).z();
  double impulse = 0.0;
  for (int k = 0; k < 3000; ++k) {
    o.sim.run(1);
    impulse -= s.walls[0].torque_Nm.z() * s.settings.dt_s;  // the reaction acts on the sphere
  }
  const double lz1 = s.angular_momentum_kg_m2_s(Vec3::Zero()).z();
  EXPECT_GT(lz1 - lz0, 0.0) << "dragged along with the spin";
  EXPECT_NEAR(lz1 - lz0, impulse, 0.01 * std::abs(impulse));
}

TEST(EngineWalls, ServoLidReachesTargetForce) {
  OneSphere o(Vec3(0, 0, 1.0e-3), test::floor_plane());
  test::expect_servo_lid_reaches_target_force(o, test::plane(Vec3(0, 0, 2.1e-3), -Vec3::UnitZ()));
}

// Coaxial cylinders: a sphere thrown outwards bounces off the outer wall, one thrown inwards off the inner;
// neither ends up beyond the surfaces, and the wall forces point the right way.
TEST(EngineWalls, CoaxialCylindersConfineFromInsideAndOutside) {
  Simulation sim;
  System& s = sim.system;
  const Material m = soft_material(0.5, 0.3);
  s.materials = {inertia_of(m)};
  s.settings.dt_s = 1e-5;
  s.settings.skin_m = 0.2e-3;
  s.settings.gravity_m_s2.setZero();
  Wall outer;
  outer.shape = WallShape::CylinderInside;
  outer.radius_m = 0.03;
  Wall inner = outer;
  inner.shape = WallShape::CylinderOutside;
  inner.radius_m = 0.02;
  s.add_wall(outer);
  s.add_wall(inner);
  s.add_particle(Vec3(0.027, 0, 0), 1e-3, 0, Vec3(0.5, 0.1, 0));
  s.add_particle(Vec3(0, -0.023, 0), 1e-3, 0, Vec3(0.02, 0.5, 0));
  sim.use_law(m, test::wall_like(m, 0.3, 0.5), ContactOptions{});
  double max_outer = 0.0, max_inner = 0.0;
  for (int k = 0; k < 1500; ++k) {
    sim.run(1);
    max_outer = std::max(max_outer, s.walls[0].force_N.x());  // pushed outwards (+x) by particle 0
    max_inner = std::max(max_inner, -s.walls[1].force_N.y());  // pushed towards -y... inner wall gets -y push
  }
  EXPECT_GT(max_outer, 0.0);
  EXPECT_GT(max_inner, 0.0);
  const Vec3 x0 = s.particles.position_m[static_cast<std::size_t>(s.index_of(0))];
  const Vec3 x1 = s.particles.position_m[static_cast<std::size_t>(s.index_of(1))];
  EXPECT_LT(std::hypot(x0.x(), x0.y()), 0.03 - 0.9e-3);
  EXPECT_GT(std::hypot(x1.x(), x1.y()), 0.02 + 0.9e-3);
  EXPECT_LT(s.particles.velocity_m_s[static_cast<std::size_t>(s.index_of(0))].x(), 0.0) << "bounced back";
  EXPECT_LT(s.particles.velocity_m_s[static_cast<std::size_t>(s.index_of(1))].y(), 0.0) << "bounced back";
}

}  // namespace
}  // namespace rstdem::dem
