// Triangle-mesh walls: resting on a two-triangle square (face and shared edge), edge and vertex contacts of a
// box, a rotating bar's torque balance, a servo mesh lid, radial bars under sector periodicity, checkpoints.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "engine_test_util.hpp"
#include "rstdem/dem/mesh.hpp"
#include "scratch.hpp"

namespace rstdem::dem {
namespace {

using test::soft_material;

constexpr double kR = 1e-3;

using test::OneSphere;

// 10 mm square in z = 0 whose shared diagonal runs along x = y.
Wall square_floor() {
  return make_mesh_wall(Vec3::Zero(), make_rect_mesh(Vec3::Zero(), Vec3(5e-3, 0, 0), Vec3(0, 5e-3, 0)));
}

void expect_rest_at_hertz_overlap(const Vec3& xy) {
  OneSphere o(Vec3(xy.x(), xy.y(), 1.2e-3), square_floor());
  o.sim.run(20000);
  const System& s = o.sim.system;
  const double delta = kR - s.particles.position_m[0].z();
  EXPECT_LT(s.particles.velocity_m_s[0].norm(), 1e-6);
  EXPECT_NEAR(o.hertz_N(delta), o.weight_N(), 1e-4 * o.weight_N()) << "one contact, Hertz at the weight";
  EXPECT_NEAR(-s.walls[0].force_N.z(), o.weight_N(), 1e-4 * o.weight_N());
  EXPECT_NEAR(s.particles.position_m[0].x(), xy.x(), 1e-12);
  ASSERT_EQ(s.wall_contacts.size(), 1u);
}

TEST(EngineMesh, SphereRestsOnTriangleFaceAtHertzOverlap) { expect_rest_at_hertz_overlap(Vec3(1e-3, -2e-3, 0)); }

TEST(EngineMesh, SphereRestsOnSharedDiagonalWithoutDoubleForce) {
  expect_rest_at_hertz_overlap(Vec3(1.5e-3, 1.5e-3, 0));  // on the shared edge
  expect_rest_at_hertz_overlap(Vec3(5e-3, 5e-3, 0));      // on the shared corner vertex (2 triangles)
}

// A sphere rolling across the shared diagonal feels, step by step, the force a plane would give.
TEST(EngineMesh, SphereRollingAcrossSharedEdgeFeelsThePlaneForce) {
  const Vec3 x0(-1.5e-3, 0.5e-3, 0.99e-3), v0(0.05, 0, 0);
  OneSphere mesh(x0, square_floor(), v0);
  OneSphere plane(x0, test::floor_plane(), v0);
  double max_diff = 0.0;
  bool crossed_from_lower = false, crossed_to_upper = false;
  for (int k = 0; k < 8000; ++k) {
    mesh.sim.run(1);
    plane.sim.run(1);
    const Vec3 x = mesh.sim.system.particles.position_m[0];
    crossed_from_lower |= x.x() < x.y();
    crossed_to_upper |= crossed_from_lower && x.x() > x.y();
    max_diff = std::max(max_diff, (mesh.sim.system.walls[0].force_N - plane.sim.system.walls[0].force_N).norm());
  }
  EXPECT_TRUE(crossed_from_lower && crossed_to_upper) << "the sphere must cross the diagonal x = y";
  EXPECT_GT(mesh.sim.system.particles.angular_velocity_rad_s[0].norm(), 1.0) << "rolling";
  EXPECT_LT(max_diff, 1e-9 * mesh.weight_N());
}

struct PressedSphere {
  Material m = soft_material(0.3, 0.5);
  WallMaterial w = test::wall_like(m, 0.5, 0.3);
  Simulation sim;
  // A frozen sphere at x overlapping the wall: the force of the initial state, no motion (no damping).
  PressedSphere(const Vec3& x, const Wall& wall) {
    System& s = sim.system;
    s.materials = {inertia_of(m)};
    s.settings.gravity_m_s2.setZero();
    s.settings.skin_m = 0.2e-3;
    s.add_particle(x, kR, 0, Vec3::Zero(), kFrozen);
    s.add_wall(wall);
    sim.use_law(m, w, ContactOptions{});
    sim.run(1);
  }
  double hertz_N(double overlap) const { return test::hertz_wall_force_N(m, w, kR, overlap); }
};

TEST(EngineMesh, BoxEdgeContactPushesAlongClosestPointDirection) {
  const double h = 2e-3, overlap = 2e-5, a = (kR - overlap) / std::sqrt(2.0);
  // Edge of the box along z at (h, h); the centre off the edge diagonally, at mid height.
  PressedSphere p(Vec3(h + a, h + a, 0.3e-3), make_mesh_wall(Vec3::Zero(), make_box_mesh(Vec3::Zero(), Vec3(h, h, h))));
  const Vec3 f = p.sim.system.particles.force_N[0];
  const Vec3 dir = Vec3(1, 1, 0).normalized();
  EXPECT_NEAR(f.norm(), p.hertz_N(overlap), 1e-9 * p.hertz_N(overlap));
  EXPECT_NEAR(f.normalized().dot(dir), 1.0, 1e-12);
  EXPECT_LT((p.sim.system.walls[0].force_N + f).norm(), 1e-15) << "reaction on the box";
}

// Vertex of a box turned by the wall's orientation (body frame != world frame).
TEST(EngineMesh, RotatedBoxCornerContactPushesAlongClosestPointDirection) {
  const double h = 2e-3, overlap = 3e-5;
  Wall box = make_mesh_wall(Vec3(0.01, 0, 0), make_box_mesh(Vec3::Zero(), Vec3(h, h, h)));
  box.mesh_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()));
  const Mat3 R = box.mesh_orientation.toRotationMatrix();
  const Vec3 corner = box.point_m + R * Vec3(h, h, h), dir = R * Vec3(1, 1, 1).normalized();
  PressedSphere p(corner + (kR - overlap) * dir, box);
  const Vec3 f = p.sim.system.particles.force_N[0];
  EXPECT_NEAR(f.norm(), p.hertz_N(overlap), 1e-8 * p.hertz_N(overlap));
  EXPECT_NEAR(f.normalized().dot(dir), 1.0, 1e-12);
}

// A bar rotating about z sweeps into a sphere that is initially beyond the list cutoff: only the rebuild
// triggered by the bar's vertex displacement makes it a candidate. Per step the recorded torque on the bar is
// -(c - point) x F of the contact force, and the sphere's angular momentum about the axis grows by the
// impulse of the opposite of the bar's torque.
TEST(EngineMesh, RotatingBarPushesSphereWithBalancedTorque) {
  Material m = soft_material(0.3, 0.5);
  Simulation sim;
  System& s = sim.system;
  s.materials = {inertia_of(m)};
  s.settings.gravity_m_s2.setZero();
  s.settings.skin_m = 0.2e-3;
  const double omega = 2.0;
  Wall bar = make_mesh_wall(Vec3::Zero(), make_box_mesh(Vec3(7e-3, 0, 0), Vec3(5e-3, 1e-3, 1e-3)));
  bar.angular_velocity_rad_s = Vec3(0, 0, omega);
  s.add_wall(bar);
  s.add_particle(Vec3(8e-3, 1e-3 + kR + 1.0e-3, 0), kR, 0);  // 1 mm gap ahead of the bar's +y face
  sim.use_law(m, test::wall_like(m, 0.5, 0.3), ContactOptions{});
  sim.record_every_n_steps = 1;
  const double lz0 = s.angular_momentum_kg_m2_s(Vec3::Zero()).z();
  // Velocity Verlet kicks with the torques of both ends of a step: the impulse is their trapezoid sum.
  double impulse = 0.0, max_torque_err = 0.0, max_torque = 0.0, previous_torque = s.walls[0].torque_Nm.z();
  const int steps = 12000;
  for (int k = 0; k < steps; ++k) {
    sim.run(1);
    const Wall& w = s.walls[0];
    impulse -= 0.5 * (previous_torque + w.torque_Nm.z()) * s.settings.dt_s;
    previous_torque = w.torque_Nm.z();
    Vec3 expected = Vec3::Zero();
    for (std::size_t c = 0; c < s.wall_contacts.size(); ++c) {
      if (!s.wall_contacts.touching[c]) continue;
      const auto i = static_cast<std::size_t>(s.wall_contacts.particle[c]);
      double dist;
      Vec3 n;
      ASSERT_TRUE(mesh_closest(w, s.particles.position_m[i], dist, n));
      const Vec3 contact_point = s.particles.position_m[i] - kR * n;
      expected -= (contact_point - w.point_m).cross(s.record.wall_force_on_particle_N[c]);
    }
    max_torque_err = std::max(max_torque_err, (w.torque_Nm - expected).norm());
    max_torque = std::max(max_torque, std::abs(w.torque_Nm.z()));
  }
  const double lz1 = s.angular_momentum_kg_m2_s(Vec3::Zero()).z();
  EXPECT_GT(max_torque, 0.0) << "the bar reached the sphere (rotation-triggered rebuild)";
  EXPECT_LT(max_torque_err, 1e-12 * max_torque);
  EXPECT_GT(lz1 - lz0, 0.0) << "pushed along with the rotation";
  EXPECT_NEAR(lz1 - lz0, impulse, 1e-9 * std::abs(impulse));
  // The mesh really turned: orientation angle = omega t.
  EXPECT_NEAR(Eigen::AngleAxisd(s.walls[0].mesh_orientation).angle(), omega * steps * s.settings.dt_s, 1e-9);
  EXPECT_GT(s.rebuild_count, 3);
}

TEST(EngineMesh, ServoMeshLidReachesTargetForce) {
  OneSphere o(Vec3(0, 0, 1.0e-3), test::floor_plane());
  Wall lid = make_mesh_wall(Vec3(0, 0, 2.1e-3), make_box_mesh(Vec3(0, 0, 0.5e-3), Vec3(3e-3, 3e-3, 0.5e-3)));
  lid.normal = -Vec3::UnitZ();
  test::expect_servo_lid_reaches_target_force(o, lid);
}

TEST(EngineMesh, RadialBarsGeometry) {
  const Wall bars = make_radial_bars(Vec3(0, 0, 0.01), 4, 0.05, 0.1, 0.0, 2e-3, 3e-3, 0.0, std::numbers::pi / 2);
  ASSERT_EQ(bars.mesh_triangles_m.size(), 48u);
  Vec3 lo, hi;
  mesh_bounds(bars, lo, hi);
  EXPECT_NEAR(lo.z(), 0.0, 1e-15);
  EXPECT_NEAR(hi.z(), 2e-3, 1e-15);
  EXPECT_GT(lo.x(), 0.0);
  EXPECT_GT(lo.y(), 0.0) << "all bars inside the first quadrant";
  // Top face centre of the first bar (angle pi/16, mid radius): 1 mm above it the distance is 1 mm, normal +z.
  const double a = std::numbers::pi / 16, rm = 0.075;
  double d;
  Vec3 n;
  ASSERT_TRUE(mesh_closest(bars, Vec3(rm * std::cos(a), rm * std::sin(a), 3e-3), d, n));
  EXPECT_NEAR(d, 1e-3, 1e-15);
  EXPECT_NEAR(n.z(), 1.0, 1e-15);
}

// A settling bed on a floor with a rotating bar mesh (radial bars in a quarter sector, sector periodicity):
// 2N steps equal N + checkpoint + load + N bit for bit, mesh orientation included.
std::unique_ptr<Simulation> make_bar_bed() {
  auto sim = std::make_unique<Simulation>();
  System& s = sim->system;
  const Material m = soft_material(0.3, 0.5);
  s.materials = {inertia_of(m)};
  s.settings.skin_m = 0.4e-3;
  s.settings.resort_every_rebuilds = 2;
  s.set_sector_periodicity(Vec3::Zero(), 0.0, std::numbers::pi / 2);
  InsertionRegion region;
  region.annulus = true;
  region.inner_radius_m = 0.012;
  region.outer_radius_m = 0.028;
  region.start_rad = 0.0;
  region.angle_rad = std::numbers::pi / 2;
  region.lo = Vec3(0, 0, 3e-3);
  region.hi = Vec3(0, 0, 0.012);
  PortableRng rng(5);
  const SizeDistribution dist{2e-3, 0.2e-3, 1.6e-3, 2.4e-3, false};
  insert_without_overlap(s, region, sample_diameters(dist, rng, 80), 0, rng);
  Wall inner, outer;
  inner.shape = WallShape::CylinderOutside;
  inner.radius_m = 0.01;
  outer.shape = WallShape::CylinderInside;
  outer.radius_m = 0.03;
  s.add_wall(inner);
  s.add_wall(outer);
  s.add_wall(test::plane(Vec3::Zero(), Vec3::UnitZ()));
  Wall bars = make_radial_bars(Vec3::Zero(), 2, 0.01, 0.03, 0.0, 2e-3, 2e-3, 0.2, std::numbers::pi / 2 - 0.4);
  bars.angular_velocity_rad_s = Vec3(0, 0, 3.0);
  s.add_wall(bars);
  sim->use_law(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
  sim->series.every_n_steps = 50;
  return sim;
}

TEST(EngineMesh, CheckpointWithRotatingMeshIsBitIdentical) {
  const auto path = rstdem::test::scratch_path("engine_mesh_checkpoint_test.h5");
  auto straight = make_bar_bed();
  straight->run(6000);
  auto first = make_bar_bed();
  first->run(3000);
  first->save_checkpoint(path);
  Simulation resumed;
  resumed.use_law(soft_material(0.3, 0.5), test::wall_like(soft_material(0.3, 0.5), 0.3, 0.3), ContactOptions{});
  resumed.load_checkpoint(path);
  ASSERT_EQ(resumed.system.walls.size(), 4u);
  EXPECT_EQ(resumed.system.walls[3].shape, WallShape::Mesh);
  EXPECT_EQ(resumed.system.walls[3].mesh_orientation.coeffs(), first->system.walls[3].mesh_orientation.coeffs());
  ASSERT_EQ(resumed.system.walls[3].mesh_triangles_m.size(), 24u);
  EXPECT_EQ(0, std::memcmp(resumed.system.walls[3].mesh_triangles_m.data(), first->system.walls[3].mesh_triangles_m.data(),
                           24 * sizeof(Triangle)));
  resumed.run(3000);
  const System& a = straight->system;
  const System& b = resumed.system;
  ASSERT_EQ(a.particles.size(), b.particles.size());
  EXPECT_EQ(a.particles.id, b.particles.id);
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    ASSERT_EQ(a.particles.position_m[i], b.particles.position_m[i]) << i;
    ASSERT_EQ(a.particles.velocity_m_s[i], b.particles.velocity_m_s[i]) << i;
    ASSERT_EQ(a.particles.angular_velocity_rad_s[i], b.particles.angular_velocity_rad_s[i]) << i;
  }
  ASSERT_EQ(a.wall_contacts.history.size(), b.wall_contacts.history.size());
  EXPECT_EQ(0, std::memcmp(a.wall_contacts.history.data(), b.wall_contacts.history.data(),
                           a.wall_contacts.history.size() * sizeof(ContactHistory)));
  for (std::size_t w = 0; w < a.walls.size(); ++w) {
    EXPECT_EQ(a.walls[w].force_N, b.walls[w].force_N) << w;
    EXPECT_EQ(a.walls[w].torque_Nm, b.walls[w].torque_Nm) << w;
  }
  EXPECT_EQ(a.walls[3].mesh_orientation.coeffs(), b.walls[3].mesh_orientation.coeffs());
  EXPECT_EQ(a.rebuild_count, b.rebuild_count);
  EXPECT_EQ(straight->series.wall_torque_Nm, resumed.series.wall_torque_Nm);
  EXPECT_GT(a.rebuild_count, 5);
  double bar_torque = 0.0;
  for (std::size_t r = 0; r < straight->series.step.size(); ++r)
    bar_torque = std::max(bar_torque, std::abs(straight->series.wall_torque_Nm[(r * 4 + 3) * 3 + 2]));
  EXPECT_GT(bar_torque, 0.0) << "the bars must touch grains for the test to mean anything";
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace rstdem::dem
