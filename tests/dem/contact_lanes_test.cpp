// The batch (SIMD lane) form of every core sub-model against its one-contact form: for random contacts stepped
// through random motion, every lane must give the one-contact call's force, torques and history bit for bit
// (contact/lanes.hpp). Covers sliding and sticking, the EEPA adhesive and reloading lanes (left to compute()),
// Luding's friction reference, n != 1.5, walls (R_j = inf) and a lane count that is not a multiple of a vector.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "contact_test_support.hpp"
#include "rstdem/dem/contact/ageing.hpp"
#include "rstdem/dem/contact/liquid_bridge.hpp"

namespace rstdem::dem::contact {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct LaneStats {
  int sliding = 0, adhesive = 0, scalar_lanes = 0, compared = 0;
  double normal_force_sum_N = 0.0;
};

// Steps `lanes` contacts `steps` times through a random walk of overlap and relative motion (some lanes walls),
// evaluating them one by one with Law::compute and together with Law::compute_batch; fails on the first bit.
template <class Law>
LaneStats compare_lanes(const typename Law::Params& p, const Material& m, int lanes, int steps, double max_overlap,
                        unsigned seed, double aged_adhesion_N = 0.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  LaneBuffers buffers;
  buffers.reserve(static_cast<std::size_t>(lanes));
  std::vector<ContactHistory> reference(static_cast<std::size_t>(lanes));
  std::vector<PairKinematics> k(static_cast<std::size_t>(lanes));
  std::vector<double> overlap(static_cast<std::size_t>(lanes));
  const double dt = 1e-6;
  for (int b = 0; b < lanes; ++b) {
    const double ri = (0.8 + 0.4 * unit(rng)) * 1e-3;
    const bool wall = b % 7 == 3;
    const double rj = wall ? std::numeric_limits<double>::infinity() : (0.8 + 0.4 * unit(rng)) * 1e-3;
    k[b].radius_i_m = ri;
    k[b].radius_j_m = rj;
    k[b].eff_radius_m = wall ? ri : ri * rj / (ri + rj);
    const double mi = test::sphere_mass(m, ri), mj = test::sphere_mass(m, wall ? ri : rj);
    k[b].eff_mass_kg = wall ? mi : mi * mj / (mi + mj);
    k[b].dt_s = dt;
    overlap[b] = max_overlap * unit(rng);
    // storage ageing (ageing.hpp): an aged pull-off on every other lane, none on the others
    reference[b].aged_adhesion_N = b % 2 == 0 ? aged_adhesion_N * (1 + b % 5) : 0.0;
  }
  LaneStats stats;
  ContactLanes c = buffers.view(lanes, dt);
  c.want_tangential_magnitude = true;
  for (int step = 0; step < steps; ++step) {
    for (int b = 0; b < lanes; ++b) {
      // overlap random walk, kept touching; a normal that turns; sliding-scale tangential motion
      overlap[b] = std::clamp(overlap[b] + (unit(rng) - 0.5) * 0.1 * max_overlap, 1e-3 * max_overlap, max_overlap);
      Vec3 n(unit(rng) - 0.5, unit(rng) - 0.5, 1.0 + unit(rng));
      n.normalize();
      PairKinematics& kb = k[b];
      kb.normal = n;
      kb.overlap_m = overlap[b];
      kb.rel_velocity_m_s = Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5) * (b % 3 == 0 ? 1.0 : 0.01);
      kb.overlap_rate_m_s = -kb.rel_velocity_m_s.dot(n);
      kb.rel_angular_velocity_rad_s = Vec3(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5) * 50.0;
      c.nx[b] = n.x(), c.ny[b] = n.y(), c.nz[b] = n.z();
      c.overlap[b] = kb.overlap_m;
      c.overlap_rate[b] = kb.overlap_rate_m_s;
      c.vx[b] = kb.rel_velocity_m_s.x(), c.vy[b] = kb.rel_velocity_m_s.y(), c.vz[b] = kb.rel_velocity_m_s.z();
      c.wx[b] = kb.rel_angular_velocity_rad_s.x(), c.wy[b] = kb.rel_angular_velocity_rad_s.y();
      c.wz[b] = kb.rel_angular_velocity_rad_s.z();
      c.ri[b] = kb.radius_i_m, c.rj[b] = kb.radius_j_m, c.r_eff[b] = kb.eff_radius_m, c.m_eff[b] = kb.eff_mass_kg;
      c.aged_adhesion[b] = reference[b].aged_adhesion_N;  // the engine gathers it every step
    }
    Law::compute_batch(p, c);
    for (int b = 0; b < lanes; ++b) {
      const PairForce f = Law::compute(p, k[b], reference[b]);
      const ContactHistory& h = reference[b];
      const double expected[] = {f.force_on_i_N.x(), f.force_on_i_N.y(), f.force_on_i_N.z(), f.torque_on_i_Nm.x(),
                                 f.torque_on_i_Nm.y(), f.torque_on_i_Nm.z(), f.torque_on_j_Nm.x(), f.torque_on_j_Nm.y(),
                                 f.torque_on_j_Nm.z(), f.normal_force_N, f.tangential_force_N,
                                 h.tangential_spring_m[0], h.tangential_spring_m[1], h.tangential_spring_m[2],
                                 h.rolling_torque_Nm[0], h.rolling_torque_Nm[1], h.rolling_torque_Nm[2],
                                 h.plastic_overlap_m, h.previous_overlap_m, h.adhesive_stiffness};
      const double got[] = {c.fx[b], c.fy[b], c.fz[b], c.tix[b], c.tiy[b], c.tiz[b], c.tjx[b], c.tjy[b], c.tjz[b],
                            c.normal_force[b], c.tangential_force[b], c.spring_x[b], c.spring_y[b], c.spring_z[b],
                            c.rolling_x[b], c.rolling_y[b], c.rolling_z[b], c.plastic_overlap[b],
                            c.previous_overlap[b], c.adhesive_stiffness[b]};
      for (std::size_t q = 0; q < std::size(expected); ++q) {
        if (!same_bits(expected[q], got[q])) {
          ADD_FAILURE() << "step " << step << " lane " << b << " value " << q << ": one contact " << expected[q]
                        << ", lanes " << got[q];
          return stats;
        }
      }
      ++stats.compared;
      stats.sliding += f.sliding;
      stats.adhesive += f.normal_force_N < 0.0;
      stats.normal_force_sum_N += f.normal_force_N;
      stats.scalar_lanes += c.scalar_lane[b] != 0;
    }
  }
  return stats;
}

Material lanes_material() {
  Material m = test::thesis_like_material();
  m.static_friction = 0.3;
  return m;
}

TEST(ContactLanes, HertzMindlinLanesGiveTheBitsOfOneContact) {
  static_assert(HertzMindlin::has_batch && HertzMindlinTypeC::has_batch);
  // The liquid bridge has no batch form: the engine calls a law with it one contact at a time, ageing or not.
  static_assert(!ContactLaw<normal::WithLiquidBridge<normal::Hertz>, tangential::Mindlin, rolling::None>::has_batch);
  static_assert(!ContactLaw<normal::WithAgeing<normal::WithLiquidBridge<normal::Hertz>>, tangential::Mindlin,
                            rolling::None>::has_batch);
  const Material m = lanes_material();
  const auto p = HertzMindlin::make_params(particle_pair(m, {}));
  const LaneStats s = compare_lanes<HertzMindlin>(p, m, 37, 400, 20e-6, 1);
  EXPECT_EQ(s.compared, 37 * 400);
  EXPECT_GT(s.sliding, 200);                   // both branches of the Coulomb select were compared
  EXPECT_LT(s.sliding, s.compared - 200);
  const auto pc = HertzMindlinTypeC::make_params(particle_pair(m, {}));
  EXPECT_EQ(compare_lanes<HertzMindlinTypeC>(pc, m, 37, 400, 20e-6, 2).compared, 37 * 400);
}

TEST(ContactLanes, EepaTypeCLanesGiveTheBitsOfOneContactOnEveryBranch) {
  static_assert(EepaMindlinTypeC::has_batch && EepaMindlin::has_batch);
  Material m = lanes_material();
  const auto p = EepaMindlinTypeC::make_params(particle_pair(m, {}));
  ASSERT_TRUE(p.normal.hertzian);
  ASSERT_FALSE(p.normal.reports_adhesive_offset);
  const LaneStats s = compare_lanes<EepaMindlinTypeC>(p, m, 37, 600, 20e-6, 3);
  EXPECT_EQ(s.compared, 37 * 600);
  EXPECT_GT(s.adhesive, 100);                                       // adhesive branch reached
  EXPECT_GT(s.scalar_lanes, 100);                                   // lanes left to compute()
  EXPECT_LT(s.scalar_lanes, s.compared / 2);                        // and most taken in lanes
  // Luding's reference (the offset is needed every step: all lanes one by one) and n != 1.5 (pow)
  ContactOptions luding_options;
  luding_options.friction_reference = FrictionReference::elastic_adhesive;
  const auto luding = EepaMindlinTypeC::make_params(particle_pair(m, luding_options));
  ASSERT_TRUE(luding.normal.reports_adhesive_offset);
  EXPECT_EQ(compare_lanes<EepaMindlinTypeC>(luding, m, 37, 200, 20e-6, 4).scalar_lanes, 37 * 200);
  m.slope_exponent = 1.3;
  const auto curved = EepaMindlin::make_params(particle_pair(m, {}));
  EXPECT_EQ(compare_lanes<EepaMindlin>(curved, m, 37, 200, 20e-6, 5).compared, 37 * 200);
}

// The ageing wrapper's lanes: the inner model's lanes plus the aged pull-off, on aged and fresh lanes alike. Every
// shear-cell replay runs through this wrapper (scenarios/shear_cell.cpp).
TEST(ContactLanes, AgeingLanesGiveTheBitsOfOneContact) {
  using AgedEepa = ContactLaw<normal::WithAgeing<normal::Eepa>, tangential::Mindlin, rolling::TypeC>;
  using AgedHertz = ContactLaw<normal::WithAgeing<normal::Hertz>, tangential::Mindlin, rolling::None>;
  static_assert(AgedEepa::has_batch && AgedEepa::lanes_read_aged_adhesion);
  static_assert(AgedHertz::has_batch && !HertzMindlin::lanes_read_aged_adhesion);
  const Material m = lanes_material();
  const auto pe = AgedEepa::make_params(particle_pair(m, {}));
  const LaneStats s = compare_lanes<AgedEepa>(pe, m, 37, 600, 20e-6, 6, 2e-5);
  EXPECT_EQ(s.compared, 37 * 600);
  EXPECT_GT(s.adhesive, 100);
  EXPECT_GT(s.scalar_lanes, 100);  // EEPA's own one-by-one lanes, then the aged term in lanes
  const auto ph = AgedHertz::make_params(particle_pair(m, {}));
  EXPECT_EQ(compare_lanes<AgedHertz>(ph, m, 37, 400, 20e-6, 7, 2e-5).compared, 37 * 400);
  // the aged pull-off is felt (same random walk without it: 0.1 mN less attraction per aged lane on average)
  const LaneStats fresh = compare_lanes<AgedEepa>(pe, m, 37, 600, 20e-6, 6, 0.0);
  EXPECT_GT(fresh.normal_force_sum_N - s.normal_force_sum_N, 0.5 * 19 * 600 * 6e-5);
}

}  // namespace
}  // namespace rstdem::dem::contact
