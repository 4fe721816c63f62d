// The batched pair loop (force_loop.hpp) against the plain loop it replaces: every pair of the half list one at a
// time, in list order, through Law::compute, with the owner's sum added after its entries. The case is one large
// sphere (10 mm) with 300 small ones (1 mm) around it, most of them pressed onto it: the large sphere has the
// smallest id, so it owns every one of those pairs, more than one batch holds (PairBatch::kCapacity), and the
// loop must split it over batches and carry its force sum. Its pairs are of the powder-bar kind (material 1), the
// small-small ones powder-powder, so the batches mix two parameter sets too.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "engine_test_util.hpp"
#include "rstdem/dem/force_loop.hpp"

namespace rstdem::dem {
namespace {

constexpr double kBigRadius = 5e-3, kSmallRadius = 0.5e-3;
constexpr int kSmall = 300;

void build(System& s) {
  const Material m = test::soft_material(0.3, 0.5);
  s.materials = {inertia_of(m), inertia_of(m)};
  s.settings.dt_s = 1e-5;
  s.settings.skin_m = 0.3e-3;
  s.settings.gravity_m_s2 = Vec3::Zero();
  PortableRng rng(5);
  s.add_particle(Vec3::Zero(), kBigRadius, 1, Vec3(0.01, -0.02, 0.005));  // id 0: owns all its pairs
  // Fibonacci points on a sphere: 300 small spheres, each pressed 2 um onto the large one, every 5th one 0.1 mm
  // off it (in the list, not touching).
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < kSmall; ++k) {
    const double z = 1.0 - 2.0 * (k + 0.5) / kSmall, rho = std::sqrt(1.0 - z * z), phi = golden * k;
    const double gap = k % 5 == 0 ? 0.1e-3 : -2e-6;
    const Vec3 dir(rho * std::cos(phi), rho * std::sin(phi), z);
    Vec3 vel;
    for (int a = 0; a < 3; ++a) vel[a] = 0.05 * (2 * rng.uniform() - 1);
    s.add_particle((kBigRadius + kSmallRadius + gap) * dir, kSmallRadius, 0, vel);
  }
  for (auto& w : s.particles.angular_velocity_rad_s)
    for (int a = 0; a < 3; ++a) w[a] = 20.0 * (2 * rng.uniform() - 1);
}

template <class Law>
LawTables<Law> tables() {
  const Material m = test::soft_material(0.3, 0.5);
  return powder_and_equipment_tables<Law>(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
}

// For an EEPA + type C law: the large sphere's pairs (material-table index 1 * 2 + 0) and the small-small ones
// (index 0) of two powders with plasticity, adhesion and rolling resistance (equipment pairs have none), so that
// every history field the lanes carry moves, and the batches still mix two parameter sets.
template <class Law>
LawTables<Law> powder_tables() {
  Material m = test::soft_material(0.3, 0.5);
  m.plasticity_ratio = 0.5;
  m.surface_energy_J_m2 = 0.5;
  m.rolling_friction = 0.3;
  m.rolling_damping_ratio = 0.3;
  Material m2 = m;
  m2.static_friction = 0.4;
  LawTables<Law> t = powder_and_equipment_tables<Law>(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
  t.particle_pair[2] = contact::make_particle_params<Law>(m2, ContactOptions{});
  return t;
}

// The plain loop: the one-pair kinematics (the operations of force_loop.hpp's pass 2, in Eigen), Law::compute on
// `hist`, forces added to f/tq in list order. No images (no periodicity here), no walls.
template <class Law>
void plain_pair_loop(const System& s, const LawTables<Law>& t, std::vector<ContactHistory>& hist, std::vector<Vec3>& f,
                     std::vector<Vec3>& tq) {
  const Particles& P = s.particles;
  const PairList& L = s.pairs;
  for (std::size_t i = 0; i + 1 < L.first.size(); ++i) {
    if (L.first[i] == L.first[i + 1]) continue;
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    for (std::int32_t kk = L.first[i]; kk < L.first[i + 1]; ++kk) {
      const auto j = static_cast<std::size_t>(L.j[static_cast<std::size_t>(kk)]);
      const Vec3 d = P.position_m[i] - P.position_m[j];
      const double r2 = d.squaredNorm(), ri = P.radius_m[i], rj = P.radius_m[j];
      const auto& params = t.particle_pair[static_cast<std::size_t>(P.material[i] * t.n_materials + P.material[j])];
      const double cut = ri + rj + Law::interaction_range_m(params, ri, rj);
      if (!(r2 < cut * cut && r2 > 0.0)) {
        hist[static_cast<std::size_t>(kk)] = ContactHistory{};
        continue;
      }
      const double dist = std::sqrt(r2);
      contact::PairKinematics k;
      k.dt_s = s.settings.dt_s;
      k.normal = d * (1.0 / dist);
      k.overlap_m = ri + rj - dist;
      const Vec3 wi = P.angular_velocity_rad_s[i], wj = P.angular_velocity_rad_s[j];
      k.rel_velocity_m_s = P.velocity_m_s[i] - P.velocity_m_s[j] - (ri * wi + rj * wj).cross(k.normal);
      k.overlap_rate_m_s = -k.rel_velocity_m_s.dot(k.normal);
      k.rel_angular_velocity_rad_s = wi - wj;
      k.radius_i_m = ri;
      k.radius_j_m = rj;
      k.eff_radius_m = ri * rj / (ri + rj);
      k.eff_mass_kg = P.mass_kg[i] * P.mass_kg[j] / (P.mass_kg[i] + P.mass_kg[j]);
      const contact::PairForce pf = Law::compute(params, k, hist[static_cast<std::size_t>(kk)]);
      fi += pf.force_on_i_N;
      ti += pf.torque_on_i_Nm;
      f[j] -= pf.force_on_i_N;
      tq[j] += pf.torque_on_j_Nm;
    }
    f[i] += fi;
    tq[i] += ti;
  }
}

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0; }
bool same_bits(const ContactHistory& a, const ContactHistory& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// final_history: the history after the third evaluation.
template <class Law>
void expect_plain_loop_bits(int threads, const LawTables<Law>& t, std::vector<ContactHistory>* final_history = nullptr) {
  System s;
  build(s);
  s.threads = threads;
  s.rebuild_neighbours();
  const std::size_t big = static_cast<std::size_t>(s.index_of(0));
  const std::int32_t big_entries = s.pairs.first[big + 1] - s.pairs.first[big];
  ASSERT_GT(big_entries, PairBatch::kCapacity) << "the large sphere must own more pairs than one batch holds";
  std::vector<ContactHistory> hist = s.pairs.history;
  // Three evaluations on one state: the second and third start from the tangential springs the first left.
  for (int round = 0; round < 3; ++round) {
    s.clear_forces();
    std::vector<Vec3> f = s.particles.force_N, tq = s.particles.torque_Nm;
    plain_pair_loop<Law>(s, t, hist, f, tq);
    compute_forces<Law, false>(s, t);
    int touching = 0;
    for (std::int32_t kk = s.pairs.first[big]; kk < s.pairs.first[big + 1]; ++kk) touching += s.pairs.touching[static_cast<std::size_t>(kk)];
    ASSERT_GT(touching, 200) << "most of the small spheres press on the large one";
    for (std::size_t p = 0; p < s.particles.size(); ++p) {
      ASSERT_TRUE(same_bits(s.particles.force_N[p], f[p])) << "force, particle " << p << ", round " << round;
      ASSERT_TRUE(same_bits(s.particles.torque_Nm[p], tq[p])) << "torque, particle " << p << ", round " << round;
    }
    for (std::size_t kk = 0; kk < hist.size(); ++kk)
      ASSERT_TRUE(same_bits(s.pairs.history[kk], hist[kk])) << "history, entry " << kk << ", round " << round;
  }
  EXPECT_GT(s.particles.force_N[big].norm(), 0.0);
  if (final_history) *final_history = s.pairs.history;
}

using Hertz = contact::HertzMindlin;
using HertzOneByOne = contact::ContactLaw<test::OneContactOnly<contact::normal::Hertz>, contact::tangential::Mindlin,
                                          contact::rolling::None>;

TEST(EnginePairLoop, AnOwnerSplitOverBatchesGivesTheBitsOfThePlainLoopInLanes) { expect_plain_loop_bits<Hertz>(1, tables<Hertz>()); }
TEST(EnginePairLoop, AnOwnerSplitOverBatchesGivesTheBitsOfThePlainLoopOneByOne) {
  expect_plain_loop_bits<HertzOneByOne>(1, tables<HertzOneByOne>());
}
TEST(EnginePairLoop, AnOwnerSplitOverBatchesGivesTheBitsOfThePlainLoopWithTwoThreads) {
  expect_plain_loop_bits<Hertz>(2, tables<Hertz>());
}
// EEPA + type C in lanes: the plastic, adhesive and rolling history fields (Law::lane_history) go through the lanes.
TEST(EnginePairLoop, EepaTypeCGivesTheBitsOfThePlainLoopInLanes) {
  std::vector<ContactHistory> history;
  using Eepa = contact::EepaMindlinTypeC;
  expect_plain_loop_bits<Eepa>(1, powder_tables<Eepa>(), &history);
  int plastic = 0, rolling = 0, spring = 0;
  for (const ContactHistory& h : history) {
    plastic += h.plastic_overlap_m > 0.0 && h.adhesive_stiffness != 0.0 && h.previous_overlap_m > 0.0;
    rolling += h.rolling_torque_Nm[0] != 0.0;
    spring += h.tangential_spring_m[0] != 0.0;
  }
  EXPECT_GT(plastic, 200);  // the case moves every field the lanes carry
  EXPECT_GT(rolling, 200);
  EXPECT_GT(spring, 200);
}

}  // namespace
}  // namespace rstdem::dem
