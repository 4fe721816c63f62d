// Material mixing, the coarse-graining rule, the Rayleigh time and the time-step stability check.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "contact_test_support.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem {
namespace {

TEST(MaterialMixing, EqualMaterialsAndRigidWall) {
  const Material m = contact::test::thesis_like_material();
  const PairMaterial pp = particle_pair(m, {});
  const double e = 2 * 1e6 * 1.28;
  EXPECT_NEAR(pp.eff_youngs_modulus_Pa, e / (2 * (1 - 0.28 * 0.28)), 1e-6);
  EXPECT_NEAR(pp.eff_shear_modulus_Pa, 1e6 / (2 * (2 - 0.28)), 1e-6);
  WallMaterial w;  // steel: 7e4 times stiffer, so E* is within 1e-4 of the particle's E/(1 - nu^2)
  const PairMaterial pw = particle_wall_pair(m, w, {});
  EXPECT_NEAR(pw.eff_youngs_modulus_Pa, e / (1 - 0.28 * 0.28), 1e-4 * e);
  EXPECT_EQ(pw.static_friction, 0.1);
  EXPECT_EQ(pw.restitution, 0.1);
  EXPECT_EQ(pw.surface_energy_J_m2, 0.0);
  EXPECT_EQ(pw.pull_off_force_N, 0.0);
  EXPECT_EQ(pw.plasticity_ratio, 0.0);
}

TEST(MaterialScaling, CoarseGrainingRule) {
  Material real = contact::test::thesis_like_material();
  real.surface_energy_J_m2 = 1.13;
  real.pull_off_force_N = -1e-4;
  ParticleSizes sizes{0.289e-3, 0.094e-3, 0.10e-3, 0.5285e-3, 7.0};
  const CoarseGrained cg = coarse_grain(real, sizes);
  EXPECT_NEAR(cg.material.surface_energy_J_m2, 7 * 1.13, 1e-12);       // ~ s
  EXPECT_NEAR(cg.material.pull_off_force_N, 49 * -1e-4, 1e-15);         // ~ s^2
  EXPECT_NEAR(cg.sizes.min_diameter_m, 0.70e-3, 1e-15);                 // thesis Table 4.3
  EXPECT_NEAR(cg.sizes.max_diameter_m, 3.6995e-3, 1e-15);               // thesis: 3.70 mm
  EXPECT_NEAR(cg.sizes.mean_diameter_m, 7 * 0.289e-3, 1e-15);
  EXPECT_NEAR(cg.sizes.std_diameter_m, 7 * 0.094e-3, 1e-15);
  // Unchanged: moduli, density, friction (sliding and rolling), restitution, lambda_p, n, chi.
  EXPECT_EQ(cg.material.shear_modulus_Pa, real.shear_modulus_Pa);
  EXPECT_EQ(cg.material.density_kg_m3, real.density_kg_m3);
  EXPECT_EQ(cg.material.static_friction, real.static_friction);
  EXPECT_EQ(cg.material.rolling_friction, real.rolling_friction);
  EXPECT_EQ(cg.material.restitution, real.restitution);
  EXPECT_EQ(cg.material.plasticity_ratio, real.plasticity_ratio);
  EXPECT_EQ(cg.material.slope_exponent, real.slope_exponent);
  EXPECT_EQ(cg.material.tensile_exponent, real.tensile_exponent);
  // s = 1 is the identity.
  sizes.coarse_graining_factor = 1.0;
  EXPECT_EQ(coarse_grain(real, sizes).material.pull_off_force_N, real.pull_off_force_N);
}

TEST(MaterialScaling, PullOffFromSurfaceEnergyScalesAsSquareAtEqualStrain) {
  // With Delta gamma ~ s and a ~ s, f_min = 1.5 pi Delta gamma a ~ s^2, like f0: adhesion/elastic force ratio kept.
  Material real = contact::test::thesis_like_material();
  real.restitution = 1.0;
  ParticleSizes sizes;
  sizes.coarse_graining_factor = 7.0;
  const Material model = coarse_grain(real, sizes).material;
  auto pull_off = [](const Material& m, double radius) {
    const auto p = contact::normal::Eepa::make_params(particle_pair(m, {}));
    contact::ContactHistory h;
    const int n = 20000;
    for (int i = 1; i <= n; ++i)
      contact::normal::Eepa::compute(p, contact::test::equal_spheres(m, radius, 0.02 * radius * i / n, 0, 1e-7), h);
    double minimum = 0;
    for (int i = n; i >= 0; --i)
      minimum = std::min(minimum, contact::normal::Eepa::compute(
                                      p, contact::test::equal_spheres(m, radius, 0.02 * radius * i / n, 0, 1e-7), h).force_N);
    return minimum;
  };
  const double r = 0.15e-3;
  EXPECT_NEAR(pull_off(model, 7 * r) / pull_off(real, r), 49.0, 49.0 * 2e-3);
}

TEST(MaterialTimeStep, RayleighTimeOfThesisParticles) {
  Material m = contact::test::thesis_like_material();  // G = 1e6 Pa, rho = 1070, nu = 0.28
  // Smallest coarse-grained particle: d = 0.70 mm (thesis Table 4.3), R = 0.35 mm.
  // pi * 0.35e-3 * sqrt(1070 / 1e6) / (0.1631 * 0.28 + 0.8766) = 3.89989e-5 s; 10 % = 3.90e-6 s. The thesis'
  // 8.19e-6 s (Table 4.4) would need R = 0.735 mm: see docs/contact-models.md "Time step".
  EXPECT_NEAR(rayleigh_time_s(m, 0.35e-3), 3.8998927677e-05, 1e-14);
  const TimeStep ts = choose_time_step(m, WallMaterial{}, ContactOptions{NormalModel::eepa}, SimulationOptions{}, 0.35e-3);
  EXPECT_TRUE(ts.automatic);
  EXPECT_NEAR(ts.time_step_s, 3.8998927677e-06, 1e-15);
  EXPECT_GT(ts.stable_limit_s, ts.time_step_s);
}

TEST(MaterialTimeStep, StableLimitFromStiffestBranchRefusesTooLargeSteps) {
  Material m = contact::test::thesis_like_material();
  const double r = 0.35e-3;
  SimulationOptions s;
  ContactOptions eepa{NormalModel::eepa};
  // Stiffest: particle-wall or particle-particle unloading, n k2 delta^(n-1), delta = 0.01 R. Written out here:
  const double e = 2 * m.shear_modulus_Pa * (1 + m.poisson_ratio);
  const double mass = m.density_kg_m3 * 4.0 / 3.0 * M_PI * r * r * r;
  const double e_pp = e / (2 * (1 - 0.28 * 0.28));
  const double k_pp = 1.5 * 4.0 / 3.0 * e_pp * std::sqrt(r / 2) / (1 - 0.75) * std::sqrt(0.01 * r);
  const double dt_pp = std::sqrt(mass / 2 / k_pp);
  const double ew = 2 * 7e10 * 1.3;
  const double e_pw = 1 / ((1 - 0.28 * 0.28) / e + (1 - 0.09) / ew);
  const double dt_pw = std::sqrt(mass / (1.5 * 4.0 / 3.0 * e_pw * std::sqrt(r) * std::sqrt(0.01 * r)));
  const double limit = std::min(dt_pp, dt_pw);
  s.time_step_s = 0.99 * limit;
  const TimeStep ok = choose_time_step(m, WallMaterial{}, eepa, s, r);
  EXPECT_NEAR(ok.stable_limit_s, limit, 1e-12 * limit);
  EXPECT_FALSE(ok.warnings.empty());  // above half the limit
  s.time_step_s = 0.4 * limit;
  EXPECT_TRUE(choose_time_step(m, WallMaterial{}, eepa, s, r).warnings.empty());
  s.time_step_s = 1.01 * limit;
  EXPECT_THROW(choose_time_step(m, WallMaterial{}, eepa, s, r), std::invalid_argument);
  // Hertz (lambda_p ignored): the particle pair is 1/sqrt(1 - 0.75) = 2 times less stiff-limited.
  const TimeStep hertz = choose_time_step(m, WallMaterial{}, ContactOptions{}, SimulationOptions{}, r);
  EXPECT_NEAR(hertz.stable_limit_s, std::min(2 * dt_pp, dt_pw), 1e-12 * limit);
}

}  // namespace
}  // namespace rstdem::dem
