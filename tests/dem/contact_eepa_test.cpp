// EEPA normal force: every branch of a loading-unloading-reloading cycle against the closed forms of
// contact-models.md §1, plastic overlap, pull-off from surface energy, reloading from the adhesive branch, fuzz.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "contact_test_support.hpp"

namespace rstdem::dem::contact {
namespace {
using test::equal_spheres;
using test::thesis_like_material;

constexpr double kRadius = 1.0e-3;
constexpr double kDt = 1.0e-7;

Material static_eepa() {
  Material m = thesis_like_material();
  m.restitution = 1.0;  // no dashpot: the hysteretic curve alone
  return m;
}

// Closed forms, written independently of normal_eepa.hpp (unfactored lens formula of LIGGGHTS calculate_k_adh).
struct Closed {
  double k1, k2, n, chi, lambda, gamma, f0;
  explicit Closed(const Material& m)
      : k1(4.0 / 3.0 * test::eff_youngs(m) * std::sqrt(kRadius / 2)), k2(k1 / (1 - m.plasticity_ratio)),
        n(m.slope_exponent), chi(m.tensile_exponent), lambda(m.plasticity_ratio), gamma(m.surface_energy_J_m2),
        f0(m.pull_off_force_N) {}
  double plastic(double max_overlap) const { return std::pow(lambda, 1 / n) * max_overlap; }
  double lens_radius(double dp) const {
    const double d = 2 * kRadius - dp, r = kRadius;
    return std::sqrt(4 * d * d * r * r - (d * d) * (d * d)) / (2 * d);
  }
  double f_min(double dp) const { return std::min(1.5 * M_PI * gamma * lens_radius(dp), 0.5 * k2 * std::pow(dp, n)); }
  double min_overlap(double dp) const { return std::pow((k2 * std::pow(dp, n) - f_min(dp)) / k2, 1 / n); }
  double k_adh(double dp) const { return f_min(dp) / std::pow(min_overlap(dp), chi); }
  double loading(double d) const {
    d = std::max(d, 0.0); return f0 + k1 * std::pow(d, n); }
  double unloading(double d, double dp) const {
    d = std::max(d, 0.0); return f0 + k2 * (std::pow(d, n) - std::pow(dp, n)); }
  double adhesive(double d, double dp) const {
    d = std::max(d, 0.0); return f0 - k_adh(dp) * std::pow(d, chi); }
};

struct Driver {
  Material m;
  normal::Eepa::Params p;
  ContactHistory h;
  explicit Driver(const Material& mat) : m(mat), p(normal::Eepa::make_params(particle_pair(mat, {}))) {}
  NormalResponse at(double overlap, double rate = 0.0) {
    return normal::Eepa::compute(p, equal_spheres(m, kRadius, overlap, rate, kDt), h);
  }
  /// Move linearly to `target` in steps of `step`; returns the force at every step.
  std::vector<std::pair<double, double>> go(double from, double target, double step) {
    std::vector<std::pair<double, double>> out;
    const int count = static_cast<int>(std::lround(std::abs(target - from) / step));
    for (int i = 1; i <= count; ++i) {
      const double d = from + (target - from) * i / count;
      out.emplace_back(d, at(d).force_N);
    }
    return out;
  }
};

TEST(ContactEepa, LoadingUnloadingReloadingCycleFollowsClosedForms) {
  const Material m = static_eepa();
  const Closed c(m);
  Driver drv(m);
  const double um = 1e-6;
  // Virgin loading 0 -> 20 um.
  for (auto [d, f] : drv.go(0, 20 * um, 0.25 * um)) EXPECT_NEAR(f, c.loading(d), 1e-12) << d;
  const double dp20 = c.plastic(20 * um);
  EXPECT_NEAR(drv.h.plastic_overlap_m, dp20, 1e-12 * dp20);
  // Unloading 20 -> 14 um on the k2 line (14 um is above delta_min here).
  ASSERT_GT(14 * um, c.min_overlap(dp20));
  for (auto [d, f] : drv.go(20 * um, 14 * um, 0.25 * um)) EXPECT_NEAR(f, c.unloading(d, dp20), 1e-12) << d;
  // Reloading 14 -> 30 um: the same k2 line up to delta_max = 20 um, then virgin loading again.
  for (auto [d, f] : drv.go(14 * um, 30 * um, 0.25 * um))
    EXPECT_NEAR(f, d <= 20 * um ? c.unloading(d, dp20) : c.loading(d), 1e-12) << d;
  const double dp30 = c.plastic(30 * um);
  EXPECT_NEAR(drv.h.plastic_overlap_m, dp30, 1e-12 * dp30);
  // Unloading 30 -> 0: unloading line above delta_min, adhesive branch below.
  const double dmin = c.min_overlap(dp30);
  int adhesive_points = 0;
  for (auto [d, f] : drv.go(30 * um, 0.0, 0.25 * um)) {
    const bool adhesive = d < dmin;
    adhesive_points += adhesive;
    EXPECT_NEAR(f, adhesive ? c.adhesive(d, dp30) : c.unloading(d, dp30), 1e-12) << d;
  }
  EXPECT_GT(adhesive_points, 10);
  EXPECT_NEAR(drv.h.plastic_overlap_m, dp30, 1e-12 * dp30);  // unloading never changes delta_p
  EXPECT_NEAR(drv.h.adhesive_stiffness, c.k_adh(dp30), 1e-9 * c.k_adh(dp30));
}

TEST(ContactEepa, PullOffIsConstantPlusSurfaceEnergyTermAtPlasticContactRadius) {
  Material m = static_eepa();
  for (double gamma : {0.5, 5.0}) {
    m.surface_energy_J_m2 = gamma;
    const Closed c(m);
    Driver drv(m);
    drv.go(0, 40e-6, 0.1e-6);
    double minimum = 1e9;
    for (auto [d, f] : drv.go(40e-6, 0.0, 1e-10)) minimum = std::min(minimum, f);
    const double dp = c.plastic(40e-6);
    const double a = std::sqrt(kRadius * dp);  // ~ lens radius sqrt(2 R* dp) for dp << R
    const double expected = m.pull_off_force_N - 1.5 * M_PI * gamma * c.lens_radius(dp);
    ASSERT_LT(1.5 * M_PI * gamma * a, 0.5 * c.k2 * std::pow(dp, 1.5)) << "cap must not be active here";
    EXPECT_NEAR(minimum, expected, 2e-3 * std::abs(expected)) << gamma;
    EXPECT_NEAR(c.lens_radius(dp), a, 0.01 * a);
  }
}

TEST(ContactEepa, CappedPullOffLiesOnTheUnloadingLine) {
  Material m = static_eepa();
  m.surface_energy_J_m2 = 100.0;  // large: f_min capped at 0.5 k2 delta_p^n
  const Closed c(m);
  Driver drv(m);
  drv.go(0, 8e-6, 0.1e-6);
  double minimum = 1e9;
  for (auto [d, f] : drv.go(8e-6, 0.0, 1e-11)) minimum = std::min(minimum, f);
  const double dp = c.plastic(8e-6);
  const double cap = 0.5 * c.k2 * std::pow(dp, 1.5);
  EXPECT_NEAR(minimum, m.pull_off_force_N - cap, 1e-3 * cap);
  EXPECT_NEAR(c.min_overlap(dp), std::pow(0.5, 1 / 1.5) * dp, 1e-12);
}

TEST(ContactEepa, ReloadingFromAdhesiveBranchStartsANewUnloadingLine) {
  const Material m = static_eepa();
  const Closed c(m);
  Driver drv(m);
  const double step = 0.05e-6;
  drv.go(0, 30e-6, step);
  const double dp30 = c.plastic(30e-6);
  const double deep = 0.5 * c.min_overlap(dp30);  // well into the adhesive branch
  auto unload = drv.go(30e-6, deep, step);
  const double f_last = unload.back().second;
  EXPECT_NEAR(f_last, c.adhesive(deep, dp30), 1e-12);
  // First reloading step: delta_p moves (down: the adhesive branch is above the old line) so that the new k2 line
  // passes through the last force point; k_adh follows the new delta_p.
  const double d1 = deep + step;
  const double f1 = drv.at(d1).force_N;
  const double dp_new = drv.h.plastic_overlap_m;
  EXPECT_LT(dp_new, dp30);
  EXPECT_GT(dp_new, deep);
  EXPECT_NEAR(std::pow(dp_new, 1.5), std::pow(deep, 1.5) + c.k_adh(dp30) / c.k2 * std::pow(deep, c.chi),
              1e-12 * std::pow(dp_new, 1.5));
  EXPECT_NEAR(c.unloading(deep, dp_new), f_last, 1e-12);  // continuous at the anchor
  EXPECT_NEAR(drv.h.adhesive_stiffness, c.k_adh(dp_new), 1e-9 * c.k_adh(dp_new));
  EXPECT_NEAR(f1, c.unloading(d1, dp_new), 1e-12);
  EXPECT_GT(f1, f_last);  // stiffer, repulsive-going reload
  // Reloading further joins the virgin curve where k2 (delta^n - dp^n) = k1 delta^n.
  const double join = dp_new / std::pow(m.plasticity_ratio, 1 / 1.5);
  for (auto [d, f] : drv.go(d1, join + 5e-6, step))
    EXPECT_NEAR(f, d < join ? c.unloading(d, dp_new) : c.loading(d), 1e-12) << d;
}

TEST(ContactEepa, ElasticEepaWithoutAdhesionIsHertzIncludingDamping) {
  Material m = thesis_like_material();
  m.plasticity_ratio = 0.0;
  m.surface_energy_J_m2 = 0.0;
  m.pull_off_force_N = 0.0;
  m.restitution = 0.3;
  const auto pe = normal::Eepa::make_params(particle_pair(m, {}));
  const auto ph = normal::Hertz::make_params(particle_pair(m, {}));
  ContactHistory he, hh;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> overlap(0, 5e-5), rate(-0.5, 0.5);
  for (int i = 0; i < 1000; ++i) {
    const auto k = equal_spheres(m, kRadius, overlap(rng), rate(rng), kDt);
    const double fe = normal::Eepa::compute(pe, k, he).force_N, fh = normal::Hertz::compute(ph, k, hh).force_N;
    EXPECT_NEAR(fe, fh, 1e-12 * (std::abs(fh) + 1e-12));
  }
}

TEST(ContactEepa, GeneralExponentsUsePowWithoutNan) {
  Material m = static_eepa();
  m.slope_exponent = 1.2;
  m.tensile_exponent = 2.0;
  const auto p = normal::Eepa::make_params(particle_pair(m, {}));
  ContactHistory h;
  const double k1 = 4.0 / 3.0 * test::eff_youngs(m) * std::pow(kRadius / 2, 2.0 - 1.2);
  const double f = normal::Eepa::compute(p, equal_spheres(m, kRadius, 1e-5, 0, kDt), h).force_N;
  EXPECT_NEAR(f, m.pull_off_force_N + k1 * std::pow(1e-5, 1.2), 1e-12);
  EXPECT_NEAR(h.plastic_overlap_m, std::pow(0.75, 1 / 1.2) * 1e-5, 1e-18);
}

TEST(ContactEepa, AdversarialPathsStayFinite) {
  Material m = thesis_like_material();
  m.restitution = 0.1;
  std::mt19937_64 rng(2024);
  for (int variant = 0; variant < 4; ++variant) {
    if (variant == 1) m.surface_energy_J_m2 = 1e4;   // always capped
    if (variant == 2) m.plasticity_ratio = 0.999;    // nearly fully plastic
    if (variant == 3) m.slope_exponent = 1.0, m.tensile_exponent = 1.0;
    const auto params = EepaMindlinTypeC::make_params(particle_pair(m, {}));
    ContactHistory h;
    std::uniform_int_distribution<int> kind(0, 9);
    std::uniform_real_distribution<double> unit(0, 1);
    double overlap = 0;
    for (int step = 0; step < 100000; ++step) {
      switch (kind(rng)) {
        case 0: overlap = 0; break;
        case 1: overlap = -unit(rng) * 1e-4; break;
        case 2: overlap = unit(rng) * 10 * kRadius; break;  // huge, beyond the sphere size
        case 3: overlap = std::ldexp(unit(rng), -1070); break;  // subnormal
        case 4: h = {}; break;                                   // engine reset after separation
        default: overlap = std::max(0.0, overlap + (unit(rng) - 0.5) * 2e-6);
      }
      PairKinematics k = equal_spheres(m, kRadius, overlap, (unit(rng) - 0.5) * 10, kDt);
      k.rel_velocity_m_s += Vec3(unit(rng) - 0.5, unit(rng) - 0.5, 0);
      k.rel_angular_velocity_rad_s = Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5) * 100;
      k.normal = Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5).normalized();
      const PairForce f = EepaMindlinTypeC::compute(params, k, h);
      ASSERT_TRUE(f.force_on_i_N.allFinite() && f.torque_on_i_Nm.allFinite() && f.torque_on_j_Nm.allFinite())
          << "variant " << variant << " step " << step << " overlap " << overlap;
      const double k_adh = normal::Eepa::current_adhesive_stiffness(params.normal, k, h);
      ASSERT_TRUE(std::isfinite(h.plastic_overlap_m) && std::isfinite(k_adh) && h.plastic_overlap_m >= 0 && k_adh >= 0)
          << "variant " << variant << " step " << step;
    }
  }
}

// k_adh is computed lazily (only where the force or the offset needs it). Asking for the offset makes every step
// compute it, as the eager code did: forces, torques and delta_p must be the same bits, and the lazily held k_adh
// must equal the eager one wherever it is resolved.
TEST(ContactEepa, LazyAdhesiveStiffnessGivesTheSameBitsAsComputingItEveryStep) {
  std::mt19937_64 rng(11);
  Material m = static_eepa();
  m.surface_energy_J_m2 = 5.0;
  m.tensile_exponent = 7.7;
  const auto lazy = EepaMindlinTypeC::make_params(particle_pair(m, {}));
  auto eager = lazy;
  eager.normal.reports_adhesive_offset = true;
  ASSERT_FALSE(lazy.normal.reports_adhesive_offset);
  ContactHistory hl, he;
  std::uniform_real_distribution<double> unit(0, 1);
  double overlap = 0;
  int stale_steps = 0, adhesive_steps = 0;
  for (int step = 0; step < 20000; ++step) {
    overlap = std::clamp(overlap + (unit(rng) - 0.45) * 4e-7, 0.0, 40e-6);
    PairKinematics k = equal_spheres(m, kRadius, overlap, (unit(rng) - 0.5) * 0.1, kDt);
    k.rel_velocity_m_s += Vec3(unit(rng) - 0.5, unit(rng) - 0.5, 0) * 0.01;
    k.rel_angular_velocity_rad_s = Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    const PairForce fl = EepaMindlinTypeC::compute(lazy, k, hl);
    const PairForce fe = EepaMindlinTypeC::compute(eager, k, he);
    ASSERT_EQ(fl.normal_force_N, fe.normal_force_N) << step;
    ASSERT_TRUE(fl.force_on_i_N == fe.force_on_i_N && fl.torque_on_i_Nm == fe.torque_on_i_Nm &&
                fl.torque_on_j_Nm == fe.torque_on_j_Nm)
        << step;
    ASSERT_EQ(hl.plastic_overlap_m, he.plastic_overlap_m) << step;
    ASSERT_EQ(normal::Eepa::current_adhesive_stiffness(lazy.normal, k, hl), he.adhesive_stiffness) << step;
    stale_steps += hl.adhesive_stiffness < 0.0;
    adhesive_steps += fe.normal_force_N < 0.0;
  }
  EXPECT_GT(stale_steps, 1000);   // the lazy path was taken
  EXPECT_GT(adhesive_steps, 100);  // and the adhesive branch was reached
}

}  // namespace
}  // namespace rstdem::dem::contact
