// Contact ageing during storage (contact/ageing.hpp): the storage-time law and the WithAgeing normal wrapper.
#include <gtest/gtest.h>

#include <cmath>

#include "rstdem/dem/contact/ageing.hpp"
#include "rstdem/dem/contact/law.hpp"

using namespace rstdem::dem;
using namespace rstdem::dem::contact;

namespace {
PairMaterial eepa_pair() {
  Material m;
  m.density_kg_m3 = 1070;
  m.shear_modulus_Pa = 1e6;
  m.poisson_ratio = 0.28;
  m.restitution = 0.1;
  m.static_friction = 0.24;
  m.plasticity_ratio = 0.75;
  m.tensile_exponent = 7.7;
  m.surface_energy_J_m2 = 2.6;
  m.pull_off_force_N = -0.005;
  ContactOptions o;
  o.normal_model = NormalModel::eepa;
  return particle_pair(m, o);
}
PairKinematics kin(double overlap) {
  PairKinematics k;
  k.overlap_m = overlap;
  k.radius_i_m = k.radius_j_m = 1e-3;
  k.eff_radius_m = 0.5e-3;
  k.eff_mass_kg = 2e-6;
  k.dt_s = 1e-6;
  return k;
}
}  // namespace

TEST(ContactAgeing, GrowsWithLoadAndTimeAndSaturates) {
  const AgeingLaw law{0.2, 3600.0};
  ContactHistory h;
  double previous = 0.0;
  for (int i = 0; i < 20; ++i) {
    age_contact(law, 0.5, 900.0, h);  // 15 min increments at 0.5 N
    EXPECT_GT(h.aged_adhesion_N, previous);
    EXPECT_LE(h.aged_adhesion_N, 0.2 * 0.5);
    previous = h.aged_adhesion_N;
  }
  EXPECT_NEAR(h.aged_time_s, 20 * 900.0, 1e-9);
  // Increments reproduce the closed form exactly (piecewise-constant load).
  EXPECT_NEAR(h.aged_adhesion_N, aged_pull_off_N(law, 0.5, 18000.0), 1e-15);
  EXPECT_NEAR(h.aged_adhesion_N, 0.1, 0.1 * std::exp(-5.0) + 1e-12);  // t = 5 tau: saturated within e^-5
  // Twice the load, twice the aged pull-off; tensile load gives none.
  EXPECT_NEAR(aged_pull_off_N(law, 1.0, 1800.0), 2 * aged_pull_off_N(law, 0.5, 1800.0), 1e-15);
  EXPECT_EQ(aged_pull_off_N(law, -1.0, 1800.0), 0.0);
  ContactHistory fresh;
  age_contact(law, 0.5, 0.0, fresh);
  EXPECT_EQ(fresh.aged_adhesion_N, 0.0);
  EXPECT_EQ(fresh.aged_time_s, 0.0);
}

TEST(ContactAgeing, WrapperIsExactWithoutAgeingAndAddsAttractionInContact) {
  using Plain = ContactLaw<normal::Eepa, tangential::Mindlin, rolling::None>;
  using Aged = ContactLaw<normal::WithAgeing<normal::Eepa>, tangential::Mindlin, rolling::None>;
  const auto pm = eepa_pair();
  const auto pp = Plain::make_params(pm);
  const auto pa = Aged::make_params(pm);
  ContactHistory hp, ha;
  // A loading-unloading path: bit-identical forces and histories while nothing is aged.
  for (int i = 0; i < 200; ++i) {
    const double overlap = 2e-5 * std::sin(M_PI * i / 200.0);
    PairKinematics k = kin(overlap);
    k.rel_velocity_m_s = Vec3(1e-3, 0, 0);
    const PairForce fp = Plain::compute(pp, k, hp), fa = Aged::compute(pa, k, ha);
    ASSERT_EQ(fp.normal_force_N, fa.normal_force_N);
    ASSERT_EQ(fp.force_on_i_N, fa.force_on_i_N);
    ASSERT_EQ(hp.plastic_overlap_m, ha.plastic_overlap_m);
  }
  // With an aged pull-off the normal force is lower by exactly that amount while touching.
  ContactHistory h1, h2;
  const PairKinematics k = kin(1e-5);
  const double f_plain = Plain::compute(pp, k, h1).normal_force_N;
  h2.aged_adhesion_N = 0.01;
  const double f_aged = Aged::compute(pa, k, h2).normal_force_N;
  EXPECT_NEAR(f_plain - f_aged, 0.01, 1e-15);
  // Not in contact: no aged force.
  ContactHistory h3;
  h3.aged_adhesion_N = 0.01;
  EXPECT_EQ(Aged::compute(pa, kin(-1e-6), h3).normal_force_N, Plain::compute(pp, kin(-1e-6), h1 = {}).normal_force_N);
}
