// Checkpoint/restart identity, history carried across rebuilds and re-sorts, domain errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "engine_test_util.hpp"
#include "scratch.hpp"

namespace rstdem::dem {
namespace {

using test::soft_material;

// A settling, frictional bed in a box periodic in x/y with a floor and a moving lid: contacts, wall
// histories, wraps and re-sorts all happen.
std::unique_ptr<Simulation> make_bed(std::uint64_t seed) {
  auto sim = std::make_unique<Simulation>();
  System& s = sim->system;
  const Material m = soft_material(0.3, 0.5);
  s.materials = {inertia_of(m)};
  s.settings.dt_s = 1e-5;
  s.settings.skin_m = 0.4e-3;
  s.settings.resort_every_rebuilds = 2;
  const Vec3 lo(0, 0, 0), hi(0.012, 0.012, 0.03);
  s.set_box_periodicity({true, true, false}, lo, hi);
  test::random_gas(s, 150, lo, Vec3(hi.x(), hi.y(), 0.014), 0.3, seed);
  s.add_wall(test::plane(Vec3::Zero(), Vec3::UnitZ()));
  Wall lid = test::plane(Vec3(0, 0, 0.016), -Vec3::UnitZ());
  lid.velocity_m_s = Vec3(0.05, 0, -0.1);
  s.add_wall(lid);
  sim->use_law(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
  sim->series.every_n_steps = 50;
  sim->record_every_n_steps = 25;
  return sim;
}

void expect_identical(const System& a, const System& b) {
  ASSERT_EQ(a.particles.size(), b.particles.size());
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.time_s, b.time_s);
  EXPECT_EQ(a.particles.id, b.particles.id);
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    ASSERT_EQ(a.particles.position_m[i], b.particles.position_m[i]) << i;
    ASSERT_EQ(a.particles.velocity_m_s[i], b.particles.velocity_m_s[i]) << i;
    ASSERT_EQ(a.particles.angular_velocity_rad_s[i], b.particles.angular_velocity_rad_s[i]) << i;
    ASSERT_EQ(a.particles.force_N[i], b.particles.force_N[i]) << i;
    ASSERT_EQ(a.particles.torque_Nm[i], b.particles.torque_Nm[i]) << i;
  }
  EXPECT_EQ(a.pairs.j, b.pairs.j);
  EXPECT_EQ(a.pairs.touching, b.pairs.touching);
  ASSERT_EQ(a.pairs.history.size(), b.pairs.history.size());
  EXPECT_EQ(0, std::memcmp(a.pairs.history.data(), b.pairs.history.data(), a.pairs.history.size() * sizeof(ContactHistory)));
  ASSERT_EQ(a.wall_contacts.history.size(), b.wall_contacts.history.size());
  EXPECT_EQ(0, std::memcmp(a.wall_contacts.history.data(), b.wall_contacts.history.data(),
                           a.wall_contacts.history.size() * sizeof(ContactHistory)));
  for (std::size_t w = 0; w < a.walls.size(); ++w) {
    EXPECT_EQ(a.walls[w].point_m, b.walls[w].point_m);
    EXPECT_EQ(a.walls[w].force_N, b.walls[w].force_N);
    EXPECT_EQ(a.walls[w].torque_Nm, b.walls[w].torque_Nm);
  }
}

TEST(EngineState, CheckpointRestartIsBitIdentical) {
  const auto path = rstdem::test::scratch_path("engine_checkpoint_test.h5");
  auto straight = make_bed(3);
  straight->run(6000);
  auto first = make_bed(3);
  first->run(3000);
  first->save_checkpoint(path);
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  Simulation resumed;
  resumed.use_law(soft_material(0.3, 0.5), test::wall_like(soft_material(0.3, 0.5), 0.3, 0.3), ContactOptions{});
  resumed.load_checkpoint(path);
  resumed.run(3000);
  EXPECT_GT(straight->system.rebuild_count, 10);
  EXPECT_GT(straight->system.coordination_number(), 0.5) << "the bed must have contacts for the test to mean anything";
  expect_identical(straight->system, resumed.system);
  EXPECT_EQ(straight->series.kinetic_energy_J, resumed.series.kinetic_energy_J);
  EXPECT_EQ(straight->series.wall_force_N, resumed.series.wall_force_N);
  // And a different seed does differ (the comparison can fail).
  auto other = make_bed(4);
  other->run(6000);
  EXPECT_NE(other->system.particles.position_m[0], straight->system.particles.position_m[0]);
  std::filesystem::remove(path);
}

std::map<std::pair<std::int64_t, std::int64_t>, ContactHistory> live_histories(const System& s) {
  std::map<std::pair<std::int64_t, std::int64_t>, ContactHistory> out;
  for (std::size_t i = 0; i + 1 < s.pairs.first.size(); ++i)
    for (std::int32_t k = s.pairs.first[i]; k < s.pairs.first[i + 1]; ++k)
      if (s.pairs.touching[static_cast<std::size_t>(k)])
        out[{s.particles.id[i], s.particles.id[static_cast<std::size_t>(s.pairs.j[static_cast<std::size_t>(k)])]}] =
            s.pairs.history[static_cast<std::size_t>(k)];
  for (std::size_t c = 0; c < s.wall_contacts.size(); ++c)
    if (s.wall_contacts.touching[c])
      out[{s.particles.id[static_cast<std::size_t>(s.wall_contacts.particle[c])], -1 - s.wall_contacts.wall[c]}] =
          s.wall_contacts.history[c];
  return out;
}

// Every live history of `before` is in `after`, byte for byte, and no other.
template <class Histories>
void expect_same_histories(const Histories& before, const Histories& after) {
  EXPECT_EQ(before.size(), after.size());
  for (const auto& [key, h] : before) {
    const auto it = after.find(key);
    ASSERT_NE(it, after.end()) << key.first << "-" << key.second;
    EXPECT_EQ(0, std::memcmp(&h, &it->second, sizeof(ContactHistory)));
  }
}

TEST(EngineState, HistorySurvivesRebuildAndResort) {
  auto sim = make_bed(9);
  sim->run(5000);
  System& s = sim->system;
  const auto before = live_histories(s);
  ASSERT_GT(before.size(), 50u);
  std::size_t nonzero_springs = 0;
  for (const auto& [key, h] : before) nonzero_springs += h.tangential_spring_m[0] != 0.0;
  ASSERT_GT(nonzero_springs, 20u);
  const std::vector<std::int64_t> order_before = s.particles.id;
  s.settings.resort_every_rebuilds = 1;  // force a re-sort now
  s.rebuild_neighbours();
  const auto after = live_histories(s);
  expect_same_histories(before, after);
  // The particle order did change across the 5000 steps' re-sorts (ids != indices), so matching is by id.
  std::size_t moved = 0;
  for (std::size_t i = 0; i < s.particles.size(); ++i) moved += s.particles.id[i] != static_cast<std::int64_t>(i);
  EXPECT_GT(moved, 10u);
  // The run goes on from the rebuilt lists.
  sim->run(100);
  EXPECT_EQ(s.particles.size(), 150u);
  // A rebuild without a re-sort carries the histories from the old list itself (by index): the same records.
  const auto before_plain = live_histories(s);
  ASSERT_GT(before_plain.size(), 50u);
  s.settings.resort_every_rebuilds = 0;
  const std::vector<std::int64_t> ids = s.particles.id;
  s.rebuild_neighbours();
  EXPECT_EQ(s.particles.id, ids) << "no re-sort";
  // The carry-over also counts each owner's work for the threads' chunking (PairList::entry_work): a recount.
  ASSERT_EQ(s.pairs.work_generation, s.pairs.generation);
  ASSERT_EQ(s.pairs.entry_work.size(), s.particles.size());
  for (std::size_t i = 0; i < s.particles.size(); ++i) {
    std::int32_t units = 0;
    for (std::int32_t k = s.pairs.first[i]; k < s.pairs.first[i + 1]; ++k)
      units += PairList::entry_units(s.pairs.touching[static_cast<std::size_t>(k)]);
    ASSERT_EQ(s.pairs.entry_work[i], units) << "particle " << i;
  }
  const auto after_plain = live_histories(s);
  expect_same_histories(before_plain, after_plain);
}

// A re-sort moves every array of a particle with it (apply_permutation_ gathers into the kept second set of arrays,
// System::Scratch::resorted, and swaps): each attribute, looked up by id, is the same before and after, over several
// re-sorts so that the kept arrays (holding an older order) are reused.
TEST(EngineState, ResortMovesEveryArrayWithItsParticle) {
  auto sim = make_bed(5);
  System& s = sim->system;
  std::size_t permuted = 0;
  for (int round = 0; round < 3; ++round) {
    sim->run(400);
    s.settings.resort_every_rebuilds = 0;
    s.rebuild_neighbours();  // the periodic wrap first, so that the re-sort's own rebuild moves nothing
    const Particles before = s.particles;
    s.settings.resort_every_rebuilds = 1;
    s.rebuild_neighbours();
    const Particles& after = s.particles;
    ASSERT_EQ(after.size(), before.size());
    std::vector<std::size_t> was(before.size());
    for (std::size_t i = 0; i < before.size(); ++i) was[static_cast<std::size_t>(before.id[i])] = i;
    for (std::size_t k = 0; k < after.size(); ++k) {
      const std::size_t i = was[static_cast<std::size_t>(after.id[k])];
      permuted += i != k;
      ASSERT_EQ(s.index_of(after.id[k]), static_cast<std::int32_t>(k));
      ASSERT_EQ(after.position_m[k], before.position_m[i]) << "round " << round << ", id " << after.id[k];
      ASSERT_EQ(after.velocity_m_s[k], before.velocity_m_s[i]);
      ASSERT_EQ(after.angular_velocity_rad_s[k], before.angular_velocity_rad_s[i]);
      ASSERT_EQ(after.force_N[k], before.force_N[i]);
      ASSERT_EQ(after.torque_Nm[k], before.torque_Nm[i]);
      ASSERT_EQ(after.radius_m[k], before.radius_m[i]);
      ASSERT_EQ(after.mass_kg[k], before.mass_kg[i]);
      ASSERT_EQ(after.inv_mass_1_kg[k], before.inv_mass_1_kg[i]);
      ASSERT_EQ(after.inv_inertia_1_kgm2[k], before.inv_inertia_1_kgm2[i]);
      ASSERT_EQ(after.material[k], before.material[i]);
      ASSERT_EQ(after.flags[k], before.flags[i]);
    }
  }
  EXPECT_GT(permuted, 10u) << "the re-sorts must move particles for the test to mean anything";
}

// The re-sort puts slowest the axis whose cross-section (twice over if periodic) is smallest: the threads' chunks
// are index ranges, so their border is a plane across that axis, and across a periodic axis they meet at the wrap
// as well. Checked on lattices inserted x-major: the first quarter of the indices lies wholly below the last quarter
// along the expected axis (along any other, each quarter spans the whole lattice).
TEST(EngineState, ResortSplitsAcrossTheSmallestBorder) {
  struct Lattice {
    int columns[3];
    bool periodic_xy;
    int slowest;
  };
  for (const Lattice& c : {Lattice{{24, 6, 3}, false, 0}, Lattice{{3, 24, 6}, false, 1}, Lattice{{6, 3, 24}, false, 2},
                           Lattice{{10, 8, 8}, false, 0}, Lattice{{10, 8, 8}, true, 2}}) {
    Simulation sim;
    System& s = sim.system;
    const Material m = soft_material(0.3, 0.5);
    s.materials = {inertia_of(m)};
    s.settings.dt_s = 1e-5;
    s.settings.skin_m = 0.2e-3;
    s.settings.gravity_m_s2 = Vec3::Zero();
    s.settings.resort_every_rebuilds = 1;
    const double a = 2.4e-3;
    if (c.periodic_xy) s.set_box_periodicity({true, true, false}, Vec3::Zero(), Vec3(c.columns[0] * a, c.columns[1] * a, 1.0));
    PortableRng rng(5);
    for (int i = 0; i < c.columns[0]; ++i)
      for (int j = 0; j < c.columns[1]; ++j)
        for (int k = 0; k < c.columns[2]; ++k)
          s.add_particle(Vec3((i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a) + 0.1e-3 * Vec3(rng.uniform(), rng.uniform(), rng.uniform()),
                         1e-3, 0);
    sim.use_law(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
    sim.run(1);  // the first build re-sorts
    const Particles& p = s.particles;
    const std::size_t n = p.size(), q = n / 4;
    for (int d = 0; d < 3; ++d) {
      double first_max = -1.0, last_min = 1.0;
      for (std::size_t i = 0; i < q; ++i) first_max = std::max(first_max, p.position_m[i][d]);
      for (std::size_t i = n - q; i < n; ++i) last_min = std::min(last_min, p.position_m[i][d]);
      EXPECT_EQ(first_max < last_min, d == c.slowest)
          << c.columns[0] << " x " << c.columns[1] << " x " << c.columns[2] << (c.periodic_xy ? " periodic" : "") << ", axis " << d;
    }
  }
}

TEST(EngineState, ParticleLeavingTheDomainIsAnError) {
  Simulation sim;
  System& s = sim.system;
  const Material m = soft_material();
  s.materials = {inertia_of(m)};
  s.settings.skin_m = 0.2e-3;
  s.settings.domain_lo = Vec3(-1, -1, 0);
  s.settings.domain_hi = Vec3(1, 1, 1);
  s.add_particle(Vec3(0, 0, 0.0015), 1e-3, 0, Vec3(0, 0, -1.0));  // no floor: falls through z = 0
  sim.use_law(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
  EXPECT_THROW(sim.run(1000), std::runtime_error);
}

// With threads (4096 particles and more: the wrap and the domain check run in parallel) the error is still the
// serial loops' one: the first particle that cannot be wrapped, else the first one outside the domain.
TEST(EngineState, DomainErrorsWithThreadsNameTheFirstParticle) {
  const auto message = [](std::int64_t bad_low, std::int64_t bad_high, bool wrap_high) {
    Simulation sim;
    System& s = sim.system;
    const Material m = soft_material();
    s.materials = {inertia_of(m)};
    s.settings.skin_m = 0.2e-3;
    s.settings.gravity_m_s2 = Vec3::Zero();
    s.settings.domain_lo = Vec3(0, 0, 0);
    s.settings.domain_hi = Vec3(1, 1, 1);
    s.set_box_periodicity({true, false, false}, Vec3(0, 0, 0), Vec3(1, 1, 1));
    for (int k = 0; k < 5000; ++k)  // a sparse cubic lattice, 5 mm apart: no contacts
      s.add_particle(Vec3(0.0025 + 0.005 * (k % 20), 0.0025 + 0.005 * ((k / 20) % 20), 0.0025 + 0.005 * (k / 400)), 1e-3, 0);
    s.particles.position_m[static_cast<std::size_t>(bad_low)].z() = 1.5;  // above the domain
    if (wrap_high) s.particles.position_m[static_cast<std::size_t>(bad_high)].x() = 2.5;  // beyond one periodic length
    else s.particles.position_m[static_cast<std::size_t>(bad_high)].y() = -0.5;  // below the domain
    sim.threads = 2;
    sim.use_law(m, test::wall_like(m, 0.3, 0.3), ContactOptions{});
    try {
      sim.run(1);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // Both outside the domain, one in each thread's half: the lower index is named.
  EXPECT_NE(message(1234, 4321, false).find("particle id 1234 left the domain"), std::string::npos) << message(1234, 4321, false);
  EXPECT_NE(message(4321, 1234, false).find("particle id 1234 left the domain"), std::string::npos);
  // A wrap error comes first, even at a higher index.
  EXPECT_NE(message(1234, 4321, true).find("particle id 4321 moved more than one periodic length"), std::string::npos)
      << message(1234, 4321, true);
}

}  // namespace
}  // namespace rstdem::dem
