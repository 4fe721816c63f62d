// Mindlin tangential spring: sticking (F_t = -S_t xi), sliding at mu F_n, tangent-plane history, torques.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "contact_test_support.hpp"

namespace rstdem::dem::contact {
namespace {
using test::equal_spheres;
using test::thesis_like_material;

constexpr double kRadius = 1.0e-3;
constexpr double kOverlap = 1.0e-5;
constexpr double kDt = 1.0e-6;

Material undamped() {
  Material m = thesis_like_material();
  m.restitution = 1.0;  // no dashpot: the spring force alone is checked
  return m;
}

double mindlin_stiffness(const Material& m) {
  const double g_star = m.shear_modulus_Pa / (2.0 * (2.0 - m.poisson_ratio));
  return 8.0 * g_star * std::sqrt(kRadius / 2 * kOverlap);
}

TEST(ContactMindlin, SticksWithSpringForceThenSlidesAtCoulombLimit) {
  const Material m = undamped();
  const auto params = HertzMindlin::make_params(particle_pair(m, {}));
  const double k_t = mindlin_stiffness(m);
  const double speed = 1e-2;  // i slides along +x relative to j
  ContactHistory h;
  bool slid = false;
  double normal = 0.0;
  for (int step = 1; step <= 1000; ++step) {
    PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
    k.rel_velocity_m_s = Vec3(speed, 0, 0);
    const PairForce f = HertzMindlin::compute(params, k, h);
    normal = f.normal_force_N;
    const double limit = m.static_friction * normal;
    const double displacement = speed * kDt * step;
    if (k_t * displacement < limit * (1 - 1e-9)) {
      ASSERT_FALSE(f.sliding) << step;
      EXPECT_NEAR(f.force_on_i_N.x(), -k_t * displacement, 1e-9 * k_t * displacement);
    } else if (k_t * displacement > limit * (1 + 1e-9)) {
      ASSERT_TRUE(f.sliding) << step;
      slid = true;
      EXPECT_NEAR(f.force_on_i_N.x(), -limit, 1e-12 * limit);
      EXPECT_NEAR(f.tangential_force_N, limit, 1e-12 * limit);
      // The spring is truncated to the limit, so reversing unloads elastically from there.
      EXPECT_NEAR(h.tangential_spring_m[0], limit / k_t, 1e-9 * limit / k_t);
    }
    EXPECT_NEAR(f.force_on_i_N.z(), normal, 1e-15);
  }
  EXPECT_TRUE(slid);
  // Reverse: the force drops by k_t per unit displacement immediately (no slip on reversal).
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.rel_velocity_m_s = Vec3(-speed, 0, 0);
  const PairForce back = HertzMindlin::compute(params, k, h);
  EXPECT_FALSE(back.sliding);
  EXPECT_NEAR(back.force_on_i_N.x(), -m.static_friction * normal + k_t * speed * kDt, 1e-9 * normal);
}

TEST(ContactMindlin, DampingAddsWhileSticking) {
  Material m = thesis_like_material();
  m.restitution = 0.5;
  const auto params = HertzMindlin::make_params(particle_pair(m, {}));
  ContactHistory h;
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.rel_velocity_m_s = Vec3(0, 1e-4, 0);
  const PairForce f = HertzMindlin::compute(params, k, h);
  const double k_t = mindlin_stiffness(m);
  const double log_e = std::log(0.5);
  const double gamma_t = 2.0 * std::sqrt(5.0 / 6.0) * -log_e / std::sqrt(log_e * log_e + M_PI * M_PI) *
                         std::sqrt(k_t * k.eff_mass_kg);
  EXPECT_NEAR(f.force_on_i_N.y(), -k_t * 1e-4 * kDt - gamma_t * 1e-4, 1e-9 * gamma_t * 1e-4);
}

TEST(ContactMindlin, SpringStaysInTangentPlaneWithLengthWhenNormalTurns) {
  const Material m = undamped();
  const auto params = HertzMindlin::make_params(particle_pair(m, {}));
  ContactHistory h;
  h.tangential_spring_m[0] = 1e-8;  // along x, normal z
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.normal = Vec3(1, 0, 1).normalized();  // turned by 45 degrees about y
  k.rel_velocity_m_s = Vec3::Zero();
  HertzMindlin::compute(params, k, h);
  const Vec3 spring(h.tangential_spring_m[0], h.tangential_spring_m[1], h.tangential_spring_m[2]);
  EXPECT_NEAR(spring.dot(k.normal), 0.0, 1e-22);
  EXPECT_NEAR(spring.norm(), 1e-8, 1e-20);
}

TEST(ContactMindlin, TangentialForceTorquesBothSpheresConsistently) {
  const Material m = undamped();
  const auto params = HertzMindlin::make_params(particle_pair(m, {}));
  ContactHistory h;
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.radius_j_m = 2 * kRadius;
  k.rel_velocity_m_s = Vec3(1e-3, 0, 0);
  const PairForce f = HertzMindlin::compute(params, k, h);
  const Vec3 ft(f.force_on_i_N.x(), f.force_on_i_N.y(), 0.0);
  // Contact point at -R_i n from i, +R_j n from j; j receives -F.
  EXPECT_NEAR((f.torque_on_i_Nm - (-kRadius * k.normal).cross(ft)).norm(), 0.0, 1e-18);
  EXPECT_NEAR((f.torque_on_j_Nm - (2 * kRadius * k.normal).cross(-ft)).norm(), 0.0, 1e-18);
  // Torque on i spins it so that its contact point slip is reduced: omega_i x (-R_i n) is along -x.
  EXPECT_LT(f.torque_on_i_Nm.cross(-kRadius * k.normal).x(), 0.0);
}

TEST(ContactMindlin, WallContactTakesNoTorqueAndStaysFinite) {
  Material m = undamped();
  WallMaterial w;
  const auto params = make_wall_params<HertzMindlin>(m, w, {});
  ContactHistory h;
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.radius_j_m = std::numeric_limits<double>::infinity();
  k.eff_radius_m = kRadius;
  k.eff_mass_kg = test::sphere_mass(m, kRadius);
  k.rel_velocity_m_s = Vec3(1.0, 0, 0);  // fast: slides at the wall friction 0.1
  const PairForce f = HertzMindlin::compute(params, k, h);
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(f.tangential_force_N, 0.1 * f.normal_force_N, 1e-12);
  EXPECT_TRUE(f.torque_on_j_Nm.allFinite());
  EXPECT_EQ(f.torque_on_j_Nm.norm(), 0.0);
}

TEST(ContactMindlin, ElasticAdhesiveReferenceAddsTheAdhesiveOffset) {
  tangential::Mindlin::Params p{1e6, 1.0, 0.0, 0.5, 1.0};
  NormalResponse nr{-0.002, 10.0, 1e-4, 0.005};  // net attractive F_n, offset -f0 + k_adh delta^chi
  ContactHistory h;
  h.tangential_spring_m[0] = 1.0;  // far beyond the limit
  PairKinematics k;
  PairForce out;
  tangential::Mindlin::apply(p, k, nr, h, out);
  EXPECT_NEAR(out.tangential_force_N, 0.5 * 0.003, 1e-15);
  p.adhesive_reference_weight = 0.0;
  h = {};
  h.tangential_spring_m[0] = 1.0;
  out = {};
  tangential::Mindlin::apply(p, k, nr, h, out);
  EXPECT_NEAR(out.tangential_force_N, 0.5 * 0.002, 1e-15);
}

}  // namespace
}  // namespace rstdem::dem::contact
