// Hertz normal force with EDEM damping: force-overlap law, contact duration and restitution against theory.
#include <gtest/gtest.h>

#include <cmath>

#include "contact_test_support.hpp"

namespace rstdem::dem::contact {
namespace {
using test::equal_spheres;
using test::thesis_like_material;

constexpr double kRadius = 1.0e-3;

TEST(ContactHertz, ForceOverlapIsHertz) {
  Material m = thesis_like_material();
  const auto p = normal::Hertz::make_params(particle_pair(m, {}));
  const double e_star = test::eff_youngs(m);
  for (double overlap : {1e-9, 1e-7, 3e-6, 2e-5, 1e-4}) {
    ContactHistory h;
    const NormalResponse r = normal::Hertz::compute(p, equal_spheres(m, kRadius, overlap, 0.0, 1e-7), h);
    const double expected = 4.0 / 3.0 * e_star * std::sqrt(kRadius / 2) * std::pow(overlap, 1.5);
    EXPECT_NEAR(r.force_N, expected, 1e-12 * expected) << overlap;
    EXPECT_NEAR(r.stiffness_N_m, 2.0 * e_star * std::sqrt(kRadius / 2 * overlap), 1e-9 * r.stiffness_N_m);
  }
}

TEST(ContactHertz, DampingOpposesRelativeNormalMotion) {
  Material m = thesis_like_material();
  const auto p = normal::Hertz::make_params(particle_pair(m, {}));
  ContactHistory h;
  const double still = normal::Hertz::compute(p, equal_spheres(m, kRadius, 1e-5, 0.0, 1e-7), h).force_N;
  EXPECT_GT(normal::Hertz::compute(p, equal_spheres(m, kRadius, 1e-5, 0.1, 1e-7), h).force_N, still);
  EXPECT_LT(normal::Hertz::compute(p, equal_spheres(m, kRadius, 1e-5, -0.1, 1e-7), h).force_N, still);
}

// Head-on collision of two equal spheres integrated on the relative coordinate with velocity Verlet.
struct Collision {
  double duration_s;
  double restitution;
};
Collision collide(const Material& m, double impact_speed, int steps_per_contact) {
  const auto params = HertzMindlin::make_params(particle_pair(m, {}));
  const double m_star = test::sphere_mass(m, kRadius) / 2;
  const double e_star = test::eff_youngs(m);
  const double r_star = kRadius / 2;
  const double t_hertz = 2.87 * std::pow(m_star * m_star / (r_star * e_star * e_star * impact_speed), 0.2);
  const double dt = t_hertz / steps_per_contact;
  ContactHistory h;
  double overlap = 0.0, rate = impact_speed, t = 0.0;
  auto force = [&](double d, double v) {
    return HertzMindlin::compute(params, equal_spheres(m, kRadius, d, v, dt), h).normal_force_N;
  };
  double f = force(overlap, rate);
  for (int i = 0; i < 100 * steps_per_contact; ++i) {
    const double half = rate - 0.5 * dt * f / m_star;
    const double next = overlap + dt * half;
    if (next <= 0.0 && i > 0) {
      const double frac = overlap / (overlap - next);  // linear interpolation of the crossing
      return {t + frac * dt, -half / impact_speed};
    }
    overlap = next;
    t += dt;
    f = force(overlap, half);  // rate estimate at the half step, then corrected
    f = force(overlap, half - 0.5 * dt * f / m_star);
    rate = half - 0.5 * dt * f / m_star;
  }
  ADD_FAILURE() << "spheres never separated";
  return {0, 0};
}

TEST(ContactHertz, UndampedContactDurationMatchesHertzTheory) {
  Material m = thesis_like_material();
  m.restitution = 1.0;
  for (double v : {0.01, 0.1, 1.0}) {
    const double m_star = test::sphere_mass(m, kRadius) / 2;
    const double e_star = test::eff_youngs(m);
    const double t_hertz = 2.87 * std::pow(m_star * m_star / (kRadius / 2 * e_star * e_star * v), 0.2);
    const Collision c = collide(m, v, 4000);
    EXPECT_NEAR(c.duration_s, t_hertz, 2e-3 * t_hertz) << "v = " << v;
    EXPECT_NEAR(c.restitution, 1.0, 1e-5);
  }
}

TEST(ContactHertz, MeasuredRestitutionMatchesInput) {
  for (double e : {0.1, 0.5, 0.9}) {
    Material m = thesis_like_material();
    m.restitution = e;
    const Collision c = collide(m, 0.5, 4000);
    // Tsuji-type dashpot: e depends on beta only; measured to ~1e-4 (brief asks ~2 %, 0.5 % kept as margin).
    EXPECT_NEAR(c.restitution, e, 0.005 * e) << "input e = " << e;
  }
}

TEST(ContactHertz, LawPushesAlongNormalWithoutTorqueHeadOn) {
  Material m = thesis_like_material();
  const auto params = HertzMindlin::make_params(particle_pair(m, {}));
  ContactHistory h;
  PairKinematics k = equal_spheres(m, kRadius, 1e-5, 0.0, 1e-7);
  k.normal = Vec3(1, 2, 2) / 3.0;
  const PairForce f = HertzMindlin::compute(params, k, h);
  EXPECT_GT(f.normal_force_N, 0.0);
  EXPECT_NEAR((f.force_on_i_N - f.normal_force_N * k.normal).norm(), 0.0, 1e-15);
  EXPECT_EQ(f.torque_on_i_Nm.norm(), 0.0);
  EXPECT_EQ(HertzMindlin::interaction_range_m(params, kRadius, kRadius), 0.0);
}

}  // namespace
}  // namespace rstdem::dem::contact
