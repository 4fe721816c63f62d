// Liquid bridges (contact/liquid_bridge.hpp): Willett's capillary force, Lian's rupture distance, formation /
// rupture hysteresis, the off switch, the configuration keys, coarse graining and the engine (history kept in the gap).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "engine_test_util.hpp"
#include "rstdem/common/error.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/dem/config.hpp"
#include "rstdem/dem/contact/ageing.hpp"
#include "rstdem/dem/contact/law.hpp"
#include "rstdem/dem/contact/liquid_bridge.hpp"
#include "scratch.hpp"

namespace rstdem::dem {
namespace {

using namespace contact;

constexpr double kGamma = 0.072;         // water, N/m
constexpr double kTheta = 30.0 * M_PI / 180.0;
constexpr double kMoisturePct = 2.0;
constexpr double kLiquidDensity = 1000.0;
constexpr double kBridges = 6.0;

Material wet_material(double gamma = kGamma, double moisture = kMoisturePct) {
  Material m = test::soft_material(0.5, 0.5);
  m.liquid_bridge.surface_tension_N_m = gamma;
  m.liquid_bridge.contact_angle_rad = kTheta;
  m.liquid_bridge.moisture_wt_pct = moisture;
  m.liquid_bridge.liquid_density_kg_m3 = kLiquidDensity;
  m.liquid_bridge.bridges_per_particle = kBridges;
  return m;
}

// --- closed forms, written out independently of liquid_bridge.hpp ---
double sphere_mass(double density, double r) { return density * 4.0 / 3.0 * M_PI * r * r * r; }
/// V = (V_liq,i + V_liq,j) / bridges, V_liq = (w/100) m / rho_l.
double bridge_volume(const Material& m, double ri, double rj) {
  const double w = m.liquid_bridge.moisture_wt_pct / 100.0;
  return (w * sphere_mass(m.density_kg_m3, ri) / kLiquidDensity + w * sphere_mass(m.density_kg_m3, rj) / kLiquidDensity) /
         kBridges;
}
double harmonic_radius(double ri, double rj) { return 2.0 * ri * rj / (ri + rj); }  // R = 2 R*
double willett_contact(double ri, double rj) { return -2.0 * M_PI * harmonic_radius(ri, rj) * kGamma * std::cos(kTheta); }
double willett_gap(double ri, double rj, double volume, double gap) {
  const double sc = gap * std::sqrt(harmonic_radius(ri, rj) / volume);
  return willett_contact(ri, rj) / (1.0 + 1.05 * sc + 2.5 * sc * sc);
}
double lian_rupture(double volume) { return (1.0 + kTheta / 2.0) * std::pow(volume, 1.0 / 3.0); }

PairKinematics spheres(double ri, double rj, double overlap) {
  PairKinematics k;
  k.normal = Vec3::UnitZ();
  k.overlap_m = overlap;
  k.radius_i_m = ri;
  k.radius_j_m = rj;
  k.eff_radius_m = ri * rj / (ri + rj);
  k.eff_mass_kg = 1e-6;
  k.dt_s = 1e-6;
  return k;
}

using HertzBridge = ContactLaw<normal::WithLiquidBridge<normal::Hertz>, tangential::Mindlin, rolling::None>;
using EepaBridge = ContactLaw<normal::WithLiquidBridge<normal::Eepa>, tangential::Mindlin, rolling::TypeC>;

// The engine's neighbour test drops the range (r < R_i + R_j) for a law that declares touching_only: a law with
// a range beyond touching must not declare it, and one that declares it must have no range.
template <class Law>
void expect_touching_only_matches_range(const Material& m, bool expected) {
  EXPECT_EQ(Law::touching_only, expected);
  const auto p = Law::make_params(particle_pair(m, {}));
  const double range = Law::interaction_range_m(p, 1e-3, 0.4e-3);
  if (Law::touching_only) {
    EXPECT_EQ(range, 0.0);
  } else {
    EXPECT_GT(range, 0.0);
  }
}

TEST(LiquidBridge, OnlyLawsWithoutRangeAreTouchingOnly) {
  const Material wet = wet_material();
  expect_touching_only_matches_range<HertzMindlin>(wet, true);
  expect_touching_only_matches_range<EepaMindlinTypeC>(wet, true);
  expect_touching_only_matches_range<ContactLaw<normal::WithAgeing<normal::Eepa>, tangential::Mindlin, rolling::TypeC>>(
      wet, true);
  expect_touching_only_matches_range<HertzBridge>(wet, false);
  expect_touching_only_matches_range<EepaBridge>(wet, false);
  expect_touching_only_matches_range<
      ContactLaw<normal::WithAgeing<normal::WithLiquidBridge<normal::Hertz>>, tangential::Mindlin, rolling::None>>(wet,
                                                                                                                false);
}

TEST(LiquidBridge, ForceInContactIsTwoPiRGammaCosThetaForEqualAndUnequalSpheres) {
  const Material m = wet_material();
  const auto pb = HertzBridge::make_params(particle_pair(m, {}));
  const auto ph = HertzMindlin::make_params(particle_pair(m, {}));
  for (const auto& [ri, rj] : {std::pair{1e-3, 1e-3}, std::pair{1e-3, 0.4e-3}, std::pair{0.3e-3, 2e-3}}) {
    const PairKinematics k = spheres(ri, rj, 2e-6);
    ContactHistory hb, hh;
    const double hertz = HertzMindlin::compute(ph, k, hh).normal_force_N;
    const double bridged = HertzBridge::compute(pb, k, hb).normal_force_N;
    const double expected = willett_contact(ri, rj);
    EXPECT_NEAR(bridged - hertz, expected, 1e-12 * std::abs(expected)) << ri << " " << rj;
    EXPECT_NEAR(hb.liquid_bridge_volume_m3, bridge_volume(m, ri, rj), 1e-12 * bridge_volume(m, ri, rj));
  }
  // Equal spheres: R = 2 R* = the sphere radius (MercuryDPM convention), number written out.
  ContactHistory h;
  const double f = HertzBridge::compute(pb, spheres(1e-3, 1e-3, 0.0 + 1e-9), h).normal_force_N;
  EXPECT_NEAR(f, -2.0 * M_PI * 1e-3 * 0.072 * std::cos(M_PI / 6.0), 2e-9);  // Hertz at 1 nm is ~1e-9 N
}

TEST(LiquidBridge, GapForceFollowsWillettAndVanishesAtLianRupture) {
  const Material m = wet_material();
  const auto p = HertzBridge::make_params(particle_pair(m, {}));
  for (const auto& [ri, rj] : {std::pair{1e-3, 1e-3}, std::pair{1e-3, 0.5e-3}}) {
    const double volume = bridge_volume(m, ri, rj);
    const double rupture = lian_rupture(volume);
    EXPECT_NEAR(HertzBridge::interaction_range_m(p, ri, rj), rupture, 1e-12 * rupture);
    ContactHistory h;
    HertzBridge::compute(p, spheres(ri, rj, 1e-6), h);  // touch: the bridge forms
    for (double frac : {1e-6, 0.01, 0.1, 0.3, 0.6, 0.9, 0.999}) {
      const double gap = frac * rupture;
      const double f = HertzBridge::compute(p, spheres(ri, rj, -gap), h).normal_force_N;
      const double expected = willett_gap(ri, rj, volume, gap);
      EXPECT_NEAR(f, expected, 1e-12 * std::abs(expected)) << "gap " << frac << " s_rup";
      EXPECT_LT(f, 0.0);
    }
    // Force decreases monotonically with the gap; at 0.9 s_rup it is a clear fraction of the contact value.
    const double at_rupture = willett_gap(ri, rj, volume, rupture);
    EXPECT_GT(std::abs(at_rupture), 0.01 * std::abs(willett_contact(ri, rj)));
    // Beyond the rupture distance: zero, and the bridge is gone (history cleared).
    EXPECT_EQ(HertzBridge::compute(p, spheres(ri, rj, -1.001 * rupture), h).normal_force_N, 0.0);
    EXPECT_EQ(h.liquid_bridge_volume_m3, 0.0);
    EXPECT_EQ(HertzBridge::compute(p, spheres(ri, rj, -0.5 * rupture), h).normal_force_N, 0.0);
  }
  // A zero contact angle gives s_rup = V^(1/3).
  Material dry_angle = wet_material();
  dry_angle.liquid_bridge.contact_angle_rad = 0.0;
  const auto p0 = HertzBridge::make_params(particle_pair(dry_angle, {}));
  EXPECT_NEAR(HertzBridge::interaction_range_m(p0, 1e-3, 1e-3), std::cbrt(bridge_volume(m, 1e-3, 1e-3)), 1e-18);
}

TEST(LiquidBridge, FormsOnlyOnTouchingAndDoesNotReappearAfterRupture) {
  const Material m = wet_material();
  const auto p = EepaBridge::make_params(particle_pair(m, {}));
  const double r = 1e-3, rupture = lian_rupture(bridge_volume(m, r, r));
  ContactHistory h;
  // 1. Approaching from far away into the gap, no prior contact: no capillary force.
  for (double frac = 1.2; frac > 0.0; frac -= 0.05)
    ASSERT_EQ(EepaBridge::compute(p, spheres(r, r, -frac * rupture), h).normal_force_N, 0.0) << frac;
  EXPECT_EQ(h.liquid_bridge_volume_m3, 0.0);
  // 2. Touch, then separate: the force persists to s_rup, following Willett.
  EepaBridge::compute(p, spheres(r, r, 1e-6), h);
  EXPECT_GT(h.liquid_bridge_volume_m3, 0.0);
  double last = -1.0;
  for (double frac = 0.02; frac < 1.0; frac += 0.02) {
    const double f = EepaBridge::compute(p, spheres(r, r, -frac * rupture), h).normal_force_N;
    ASSERT_NEAR(f, willett_gap(r, r, bridge_volume(m, r, r), frac * rupture), 1e-12) << frac;
    ASSERT_LT(h.liquid_bridge_volume_m3, 0.0);  // bridged gap
    ASSERT_GT(f, last - 1e-18);                 // weakens with the gap (less negative)
    last = f;
  }
  // 3. Beyond s_rup: zero.
  EXPECT_EQ(EepaBridge::compute(p, spheres(r, r, -1.01 * rupture), h).normal_force_N, 0.0);
  // 4. Re-approach into the gap without touching: no force.
  for (double frac = 0.99; frac > 0.0; frac -= 0.05)
    ASSERT_EQ(EepaBridge::compute(p, spheres(r, r, -frac * rupture), h).normal_force_N, 0.0) << frac;
  // 5. Touching again forms a new bridge.
  EepaBridge::compute(p, spheres(r, r, 1e-7), h);
  EXPECT_GT(h.liquid_bridge_volume_m3, 0.0);
  EXPECT_LT(EepaBridge::compute(p, spheres(r, r, -0.5 * rupture), h).normal_force_N, 0.0);
}

TEST(LiquidBridge, EepaInnerIsNotConfusedByTheGap) {
  // EEPA returns its pull-off f0 at zero overlap and keeps delta_p: in the gap only the capillary force acts, and
  // the first contact after a bridged gap is a fresh EEPA contact (as the engine gives without a bridge).
  Material m = wet_material();
  m.plasticity_ratio = 0.75;
  m.tensile_exponent = 7.7;
  m.surface_energy_J_m2 = 5.0;
  m.pull_off_force_N = -0.005;
  m.rolling_friction = 0.3;
  ContactOptions o;
  o.normal_model = NormalModel::eepa;
  const auto pb = EepaBridge::make_params(particle_pair(m, o));
  const auto pe = EepaMindlinTypeC::make_params(particle_pair(m, o));
  const double r = 1e-3, volume = bridge_volume(m, r, r), rupture = lian_rupture(volume);
  ContactHistory hb;
  for (int i = 0; i <= 50; ++i) EepaBridge::compute(pb, spheres(r, r, 2e-5 * i / 50.0), hb);  // plastic loading
  EXPECT_GT(hb.plastic_overlap_m, 0.0);
  const double gap = 0.2 * rupture;
  EXPECT_NEAR(EepaBridge::compute(pb, spheres(r, r, -gap), hb).normal_force_N, willett_gap(r, r, volume, gap), 1e-15);
  EXPECT_EQ(hb.plastic_overlap_m, 0.0);
  EXPECT_EQ(hb.previous_overlap_m, 0.0);
  // Back into contact: EEPA force of a fresh contact + the contact capillary force, along a small loading path.
  ContactHistory he;
  for (int i = 1; i <= 20; ++i) {
    PairKinematics k = spheres(r, r, 1e-6 * i);
    k.rel_velocity_m_s = Vec3(1e-3, 0, 0);
    k.rel_angular_velocity_rad_s = Vec3(0, 5.0, 0);
    const PairForce fb = EepaBridge::compute(pb, k, hb), fe = EepaMindlinTypeC::compute(pe, k, he);
    ASSERT_NEAR(fb.normal_force_N - fe.normal_force_N, willett_contact(r, r), 1e-15) << i;
    ASSERT_EQ(hb.plastic_overlap_m, he.plastic_overlap_m);
    ASSERT_EQ(hb.tangential_spring_m[0], he.tangential_spring_m[0]);  // the gap left no tangential spring behind
    ASSERT_EQ(hb.rolling_torque_Nm[1], he.rolling_torque_Nm[1]);
  }
}

TEST(LiquidBridge, OffReproducesThePlainLawBitForBit) {
  ContactOptions o;
  o.normal_model = NormalModel::eepa;
  Material base = test::soft_material(0.3, 0.5);
  base.plasticity_ratio = 0.5;
  base.surface_energy_J_m2 = 2.0;
  base.pull_off_force_N = -0.002;
  base.rolling_friction = 0.3;
  for (const Material& m : {wet_material(0.0, kMoisturePct), wet_material(kGamma, 0.0)}) {
    Material mm = base;
    mm.liquid_bridge = m.liquid_bridge;
    EXPECT_FALSE(mm.liquid_bridge.active());
    const auto pb = EepaBridge::make_params(particle_pair(mm, o));
    const auto pe = EepaMindlinTypeC::make_params(particle_pair(mm, o));
    EXPECT_EQ(EepaBridge::interaction_range_m(pb, 1e-3, 1e-3), 0.0);
    ContactHistory hb, he;
    for (int i = 0; i < 300; ++i) {
      PairKinematics k = spheres(1e-3, 0.7e-3, 2e-5 * std::sin(M_PI * i / 150.0));  // in and out of contact
      k.rel_velocity_m_s = Vec3(1e-3, -2e-4, 0);
      k.rel_angular_velocity_rad_s = Vec3(0, 3.0, 1.0);
      k.overlap_rate_m_s = 1e-3 * std::cos(M_PI * i / 150.0);
      const PairForce fb = EepaBridge::compute(pb, k, hb), fe = EepaMindlinTypeC::compute(pe, k, he);
      ASSERT_EQ(fb.normal_force_N, fe.normal_force_N) << i;
      ASSERT_EQ(fb.force_on_i_N, fe.force_on_i_N) << i;
      ASSERT_EQ(fb.torque_on_i_Nm, fe.torque_on_i_Nm) << i;
      ASSERT_EQ(0, std::memcmp(&hb, &he, sizeof(ContactHistory))) << i;
    }
  }
  // Walls never carry bridges, even with a wet powder.
  const auto pw = make_wall_params<EepaBridge>(wet_material(), WallMaterial{}, o);
  EXPECT_FALSE(pw.normal.bridge.enabled());
  EXPECT_EQ(EepaBridge::interaction_range_m(pw, 1e-3, std::numeric_limits<double>::infinity()), 0.0);
}

TEST(LiquidBridge, ComposesWithAgeing) {
  using Aged = ContactLaw<normal::WithAgeing<normal::WithLiquidBridge<normal::Hertz>>, tangential::Mindlin, rolling::None>;
  const Material m = wet_material();
  const auto pa = Aged::make_params(particle_pair(m, {}));
  const auto pb = HertzBridge::make_params(particle_pair(m, {}));
  ContactHistory ha, hb;
  ha.aged_adhesion_N = 1e-3;
  const PairKinematics k = spheres(1e-3, 1e-3, 1e-6);
  EXPECT_NEAR(Aged::compute(pa, k, ha).normal_force_N, HertzBridge::compute(pb, k, hb).normal_force_N - 1e-3, 1e-15);
  EXPECT_NEAR(Aged::interaction_range_m(pa, 1e-3, 1e-3), HertzBridge::interaction_range_m(pb, 1e-3, 1e-3), 0.0);
  // Separating breaks the aged bond but keeps the bridge.
  EXPECT_LT(Aged::compute(pa, spheres(1e-3, 1e-3, -1e-6), ha).normal_force_N, 0.0);
  EXPECT_EQ(ha.aged_adhesion_N, 0.0);
}

// --- configuration and coarse graining ---
const char* kIni = R"([material]
density_kg_m3 = 2500
shear_modulus_Pa = 1e7
poisson_ratio = 0.25
restitution = 0.5
static_friction = 0.5

[particles]
mean_diameter_m = 1e-3
coarse_graining_factor = 3

[contact]
normal_model = hertz
liquid_bridge.surface_tension_N_m = 0.072
liquid_bridge.contact_angle_deg = 20
liquid_bridge.moisture_wt_pct = 1.5
liquid_bridge.liquid_density_kg_m3 = 998
liquid_bridge.bridges_per_particle = 4
)";

struct TempIni {
  std::string path;
  explicit TempIni(const std::string& text) {
    path = rstdem::test::scratch_path(std::string("lb_") + ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".ini")
               .string();
    std::ofstream(path) << text;
  }
  ~TempIni() { std::filesystem::remove(path); }
};

DemConfig load(const std::string& text) {
  TempIni f(text);
  return read_dem_config(ini::Config::load(f.path, dem_options(), {}));
}
std::string error_of(const std::string& text) {
  try {
    load(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}
std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(LiquidBridge, ConfigKeysAreParsedValidatedAndCoarseGrained) {
  const DemConfig c = load(kIni);
  const LiquidBridgeMaterial& lb = c.material.liquid_bridge;
  EXPECT_EQ(lb.surface_tension_N_m, 0.072);
  EXPECT_NEAR(lb.contact_angle_rad, 20.0 * M_PI / 180.0, 1e-15);
  EXPECT_EQ(lb.moisture_wt_pct, 1.5);
  EXPECT_EQ(lb.liquid_density_kg_m3, 998);
  EXPECT_EQ(lb.bridges_per_particle, 4);
  EXPECT_TRUE(lb.active());
  // Model scale: surface tension x s, everything else unchanged.
  const LiquidBridgeMaterial& lm = c.model.material.liquid_bridge;
  EXPECT_NEAR(lm.surface_tension_N_m, 3 * 0.072, 1e-15);
  EXPECT_EQ(lm.contact_angle_rad, lb.contact_angle_rad);
  EXPECT_EQ(lm.moisture_wt_pct, lb.moisture_wt_pct);
  EXPECT_EQ(lm.liquid_density_kg_m3, lb.liquid_density_kg_m3);
  EXPECT_EQ(lm.bridges_per_particle, lb.bridges_per_particle);

  // Defaults: off.
  const DemConfig d = load(std::string(kIni).substr(0, std::string(kIni).find("liquid_bridge.")));
  EXPECT_EQ(d.material.liquid_bridge.surface_tension_N_m, 0.0);
  EXPECT_EQ(d.material.liquid_bridge.contact_angle_rad, 0.0);
  EXPECT_EQ(d.material.liquid_bridge.moisture_wt_pct, 0.0);
  EXPECT_EQ(d.material.liquid_bridge.liquid_density_kg_m3, 1000.0);
  EXPECT_EQ(d.material.liquid_bridge.bridges_per_particle, 6.0);
  EXPECT_FALSE(d.material.liquid_bridge.active());

  // Bad values fail naming the key.
  for (const char* bad : {"90", "-1", "120"})
    EXPECT_NE(error_of(replace(kIni, "contact_angle_deg = 20", std::string("contact_angle_deg = ") + bad))
                  .find("contact.liquid_bridge.contact_angle_deg"), std::string::npos) << bad;
  EXPECT_NE(error_of(replace(kIni, "surface_tension_N_m = 0.072", "surface_tension_N_m = -0.01")).find("contact.liquid_bridge.surface_tension_N_m"),
            std::string::npos);
  EXPECT_NE(error_of(replace(kIni, "moisture_wt_pct = 1.5", "moisture_wt_pct = -1")).find("contact.liquid_bridge.moisture_wt_pct"),
            std::string::npos);
  EXPECT_NE(error_of(replace(kIni, "liquid_density_kg_m3 = 998", "liquid_density_kg_m3 = 0")).find("contact.liquid_bridge.liquid_density_kg_m3"),
            std::string::npos);
  EXPECT_NE(error_of(replace(kIni, "bridges_per_particle = 4", "bridges_per_particle = 0")).find("contact.liquid_bridge.bridges_per_particle"),
            std::string::npos);
  EXPECT_EQ(error_of(replace(kIni, "contact_angle_deg = 20", "contact_angle_deg = 89.9")), "no error");
}

TEST(LiquidBridge, CoarseGrainingKeepsTheCapillaryForceAsSSquared) {
  Material real = wet_material();
  ParticleSizes sizes;
  sizes.coarse_graining_factor = 5.0;
  const Material model = coarse_grain(real, sizes).material;
  EXPECT_NEAR(model.liquid_bridge.surface_tension_N_m, 5.0 * kGamma, 1e-15);
  EXPECT_EQ(model.liquid_bridge.contact_angle_rad, real.liquid_bridge.contact_angle_rad);
  EXPECT_EQ(model.liquid_bridge.moisture_wt_pct, real.liquid_bridge.moisture_wt_pct);
  // Same relative geometry at s R: force x s^2 in contact and in the gap, rupture distance x s.
  const auto pr = HertzBridge::make_params(particle_pair(real, {}));
  const auto pm = HertzBridge::make_params(particle_pair(model, {}));
  const double r = 0.2e-3, rr = lian_rupture(bridge_volume(real, r, r));
  EXPECT_NEAR(HertzBridge::interaction_range_m(pm, 5 * r, 5 * r), 5 * rr, 1e-12 * rr);
  ContactHistory hr, hm;
  HertzBridge::compute(pr, spheres(r, r, 1e-9), hr);
  HertzBridge::compute(pm, spheres(5 * r, 5 * r, 5e-9), hm);
  const double fr = HertzBridge::compute(pr, spheres(r, r, -0.4 * rr), hr).normal_force_N;
  const double fm = HertzBridge::compute(pm, spheres(5 * r, 5 * r, -0.4 * 5 * rr), hm).normal_force_N;
  EXPECT_NEAR(fm, 25.0 * fr, 1e-12 * std::abs(fm));
}

// --- engine: a pendular pair pulled apart ---
TEST(LiquidBridge, EngineKeepsTheBridgeAcrossRebuildsAndBreaksItAtRupture) {
  const Material m = wet_material();
  const double r = 1e-3, volume = bridge_volume(m, r, r), rupture = lian_rupture(volume);
  const double speed = 0.05;  // m/s, prescribed
  auto build = [&](Simulation& sim, double initial_gap) {
    System& s = sim.system;
    s.materials = {inertia_of(m)};
    s.settings.dt_s = 1e-6;
    s.settings.gravity_m_s2.setZero();
    s.settings.skin_m = 0.02e-3;
    s.settings.resort_every_rebuilds = 1;
    s.add_particle(Vec3::Zero(), r, 0, Vec3::Zero(), kFrozen);
    s.add_particle(Vec3(0, 0, 2 * r + initial_gap), r, 0, Vec3(0, 0, speed), kHoldVx | kHoldVy | kHoldVz);
    sim.use_law(m, test::wall_like(m, 0.3, 0.5), ContactOptions{});
  };
  auto gap_of = [&](const System& s) {
    return (s.particles.position_m[1] - s.particles.position_m[0]).norm() - 2 * r;
  };
  auto force_on_fixed = [&](const System& s) { return s.particles.force_N[static_cast<std::size_t>(s.index_of(0))].z(); };

  Simulation sim;
  build(sim, -1e-6);  // touching (1 um overlap), moving apart
  EXPECT_EQ(sim.law_name(), "hertz_mindlin_liquid_bridge");
  int bridged_checks = 0, broken_checks = 0;
  std::int64_t rebuilds_while_bridged = 0;
  for (int block = 0; block < 120; ++block) {
    sim.run(100);
    const System& s = sim.system;
    const double gap = gap_of(s);
    const double f = force_on_fixed(s);  // the fixed particle is pulled towards the other (+z)
    if (gap <= 0.0) continue;
    if (gap < 0.999 * rupture) {
      ASSERT_NEAR(f, -willett_gap(r, r, volume, gap), 1e-9 * std::abs(willett_contact(r, r))) << "gap " << gap;
      rebuilds_while_bridged = s.rebuild_count;
      ++bridged_checks;
    } else if (gap > 1.001 * rupture) {
      ASSERT_EQ(f, 0.0) << "gap " << gap;
      for (const ContactHistory& h : s.pairs.history) ASSERT_EQ(h.liquid_bridge_volume_m3, 0.0);
      ++broken_checks;
    }
  }
  EXPECT_GT(bridged_checks, 30);
  EXPECT_GT(broken_checks, 10);
  EXPECT_GT(rebuilds_while_bridged, 5) << "the bridged phase must span neighbour-list rebuilds";

  // The same motion starting in the gap (never touched): no force at all.
  Simulation dry;
  build(dry, 0.1 * rupture);
  for (int block = 0; block < 20; ++block) {
    dry.run(100);
    ASSERT_EQ(force_on_fixed(dry.system), 0.0);
  }
}

TEST(LiquidBridge, EngineUsesThePlainLawWhenOff) {
  Simulation sim;
  sim.use_law(wet_material(0.0, kMoisturePct), WallMaterial{}, ContactOptions{});
  EXPECT_EQ(sim.law_name(), "hertz_mindlin");
  ContactOptions o;
  o.normal_model = NormalModel::eepa;
  o.rolling_model = RollingModel::type_c;
  sim.use_law(wet_material(), WallMaterial{}, o);
  EXPECT_EQ(sim.law_name(), "eepa_mindlin_type_c_liquid_bridge");
}

}  // namespace
}  // namespace rstdem::dem
