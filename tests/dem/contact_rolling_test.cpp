// Rolling resistance type C (Ai et al. 2011): elastic spring below the limit, limit torque mu_r R* F_n, damping.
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

TEST(ContactRollingTypeC, ElasticSpringBelowLimitThenLimitTorque) {
  Material m = thesis_like_material();
  m.restitution = 1.0;
  m.rolling_damping_ratio = 0.0;
  const auto params = HertzMindlinTypeC::make_params(particle_pair(m, {}));
  const double r_star = kRadius / 2;
  const double s_n = 2 * test::eff_youngs(m) * std::sqrt(r_star * kOverlap);
  const double k_r = 2.25 * m.rolling_friction * m.rolling_friction * r_star * r_star * s_n;
  const double omega = 5.0;  // rad/s about x, relative
  ContactHistory h;
  bool limited = false;
  for (int step = 1; step <= 20000; ++step) {
    PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
    k.rel_velocity_m_s.setZero();
    k.rel_angular_velocity_rad_s = Vec3(omega, 0, 0);
    const PairForce f = HertzMindlinTypeC::compute(params, k, h);
    const double limit = m.rolling_friction * r_star * f.normal_force_N;
    const double elastic = k_r * omega * kDt * step;
    if (elastic < limit * (1 - 1e-9)) {
      EXPECT_NEAR(f.torque_on_i_Nm.x(), -elastic, 1e-9 * elastic) << step;
    } else if (elastic > limit * (1 + 1e-9)) {
      limited = true;
      EXPECT_NEAR(f.torque_on_i_Nm.x(), -limit, 1e-12 * limit) << step;
    }
    EXPECT_NEAR((f.torque_on_j_Nm + f.torque_on_i_Nm).norm(), 0.0, 1e-20);
  }
  EXPECT_TRUE(limited);
}

TEST(ContactRollingTypeC, ViscousTorqueUsesEquivalentInertiaBelowLimit) {
  Material m = thesis_like_material();
  m.restitution = 1.0;
  const auto params = HertzMindlinTypeC::make_params(particle_pair(m, {}));
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.rel_velocity_m_s.setZero();
  k.rel_angular_velocity_rad_s = Vec3(0, 1e-3, 0);
  ContactHistory h;
  const PairForce f = HertzMindlinTypeC::compute(params, k, h);
  const double r_star = kRadius / 2;
  const double s_n = 2 * test::eff_youngs(m) * std::sqrt(r_star * kOverlap);
  const double k_r = 2.25 * m.rolling_friction * m.rolling_friction * r_star * r_star * s_n;
  const double mass = test::sphere_mass(m, kRadius);
  const double inertia = 0.7 * mass * kRadius * kRadius;  // [2 / (1.4 m R^2)]^-1 for equal spheres
  EXPECT_NEAR(rolling::TypeC::equivalent_inertia_kg_m2(k), inertia, 1e-12 * inertia);
  const double c_r = m.rolling_damping_ratio * 2 * std::sqrt(inertia * k_r);
  EXPECT_NEAR(f.torque_on_i_Nm.y(), -k_r * 1e-3 * kDt - c_r * 1e-3, 1e-9 * c_r * 1e-3);
}

TEST(ContactRollingTypeC, TorsionIsNotResistedAndHistoryStaysTangent) {
  Material m = thesis_like_material();
  const auto params = HertzMindlinTypeC::make_params(particle_pair(m, {}));
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.rel_velocity_m_s.setZero();
  k.rel_angular_velocity_rad_s = Vec3(0, 0, 3.0);  // spin about the normal
  ContactHistory h;
  const PairForce f = HertzMindlinTypeC::compute(params, k, h);
  EXPECT_EQ(f.torque_on_i_Nm.norm(), 0.0);
  h.rolling_torque_Nm[0] = 1e-9;
  k.normal = Vec3(1, 1, 0).normalized();
  k.rel_angular_velocity_rad_s.setZero();
  HertzMindlinTypeC::compute(params, k, h);
  const Vec3 stored(h.rolling_torque_Nm[0], h.rolling_torque_Nm[1], h.rolling_torque_Nm[2]);
  EXPECT_NEAR(stored.dot(k.normal), 0.0, 1e-24);
}

TEST(ContactRollingTypeC, WallInertiaIsThatOfTheParticle) {
  Material m = thesis_like_material();
  PairKinematics k = equal_spheres(m, kRadius, kOverlap, 0.0, kDt);
  k.radius_j_m = std::numeric_limits<double>::infinity();
  k.eff_mass_kg = test::sphere_mass(m, kRadius);
  const double expected = 1.4 * k.eff_mass_kg * kRadius * kRadius;
  EXPECT_NEAR(rolling::TypeC::equivalent_inertia_kg_m2(k), expected, 1e-12 * expected);
}

}  // namespace
}  // namespace rstdem::dem::contact
