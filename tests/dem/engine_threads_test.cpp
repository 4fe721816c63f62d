// Threads: the threaded force loop / integration must give the same bits as one thread (docs/dem-engine.md,
// "Determinism and threads"): settle + shear with walls, Hertz and EEPA type C, box and sector periodicity,
// recording steps, checkpoint / resume across thread counts.
#include <gtest/gtest.h>

#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <omp.h>

#include "engine_test_util.hpp"
#include "rstdem/dem/contact/ageing.hpp"
#include "rstdem/dem/contact/law.hpp"
#include "scratch.hpp"

namespace rstdem::dem {
namespace {

using test::soft_material;

Material eepa_material() {
  Material m = soft_material(0.9, 0.5);  // the eepa_type_c shear box's parameters (shear_box.cpp)
  m.plasticity_ratio = 0.75;
  m.slope_exponent = 1.5;
  m.tensile_exponent = 7.7;
  m.surface_energy_J_m2 = 5.0;
  m.pull_off_force_N = -0.005;
  m.rolling_friction = 0.3;
  m.rolling_damping_ratio = 0.3;
  return m;
}

enum class Case { HertzBox, EepaSector };

// A few hundred spheres on a jittered lattice, then settling under gravity, then shear (shear()).
//  HertzBox: periodic x/y, floor plane (moves in x in the shear), servo lid; Hertz-Mindlin.
//  EepaSector: quarter annulus (sector periodicity: rotated images), inner + outer cylinder, floor spinning
//  about z in the shear; EEPA + type C rolling resistance.
template <class Law>
LawTables<Law> single_tables(const Material& m, const WallMaterial& w, const ContactOptions& o) {
  LawTables<Law> t;
  t.particle_pair = {contact::make_particle_params<Law>(m, o)};
  t.particle_wall = {contact::make_wall_params<Law>(m, w, o)};
  return t;
}

// one_contact_path: the same physics through a law without a batch form (test::OneContactOnly), so the engine
// evaluates it one contact at a time. aged: the EEPA case through the ageing wrapper (in lanes or not) with an
// aged pull-off on every other contact at the start of the shear (set_aged_contacts), as a storage stage leaves it,
// and every 6th particle of material 1 (powder_and_equipment_tables: batches mix two parameter sets).
void build(Simulation& sim, Case c, bool one_contact_path = false, bool aged = false) {
  System& s = sim.system;
  const bool eepa = c == Case::EepaSector;
  const Material m = eepa ? eepa_material() : soft_material(0.3, 0.5);
  WallMaterial w = test::wall_like(m, 0.5, eepa ? 0.9 : 0.3);
  w.rolling_friction = 0.3;
  ContactOptions o;
  if (eepa) {
    o.normal_model = NormalModel::eepa;
    o.rolling_model = RollingModel::type_c;
  }
  s.materials = {inertia_of(m)};
  if (aged) s.materials.push_back(inertia_of(m));
  s.settings.dt_s = 1e-5;
  s.settings.skin_m = 0.3e-3;
  s.settings.domain_lo = Vec3(-1, -1, -1e-3);
  s.settings.domain_hi = Vec3(1, 1, 0.1);
  s.settings.gravity_m_s2 = Vec3(0, 0, -50.0);  // a bed within a few thousand steps
  PortableRng rng(eepa ? 11 : 7);
  const double a = 2.15e-3, jitter = 0.05e-3;
  if (!eepa) {
    const double L = 8 * a;
    s.set_box_periodicity({true, true, false}, Vec3::Zero(), Vec3(L, L, 0.1));
    for (int k = 1; k <= 6; ++k)
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) {
          Vec3 x((i + 0.5) * a, (j + 0.5) * a, k * a);
          for (int d = 0; d < 3; ++d) x[d] += jitter * (2 * rng.uniform() - 1);
          s.add_particle(x, 1e-3 * (0.9 + 0.15 * rng.uniform()), 0);
        }
    s.add_wall(test::plane(Vec3::Zero(), Vec3::UnitZ()));
    Wall lid = test::plane(Vec3(0, 0, 6.6 * a), -Vec3::UnitZ());
    lid.servo = true;
    lid.servo_target_N = 0.05;
    lid.servo_gain_m_Ns = 5.0;
    lid.servo_max_speed_m_s = 0.3;
    s.add_wall(lid);
  } else {
    const double r_in = 0.010, r_out = 0.030;
    s.set_sector_periodicity(Vec3::Zero(), 0.0, std::numbers::pi / 2);
    for (int k = 1; k <= 4; ++k)
      for (int j = 0; j < 14; ++j)
        for (int i = 0; i < 14; ++i) {
          Vec3 x((i + 0.5) * a, (j + 0.5) * a, k * a);
          for (int d = 0; d < 3; ++d) x[d] += jitter * (2 * rng.uniform() - 1);
          const double r = std::hypot(x.x(), x.y()), radius = 1e-3 * (0.9 + 0.15 * rng.uniform());
          // slight initial overlaps with the cylinders (< 0.05 mm): both walls are in contact from the start
          if (r - radius < r_in - 0.05e-3 || r + radius > r_out + 0.05e-3 || x.x() <= 0 || x.y() <= 0) continue;
          s.add_particle(x, radius, aged && s.particles.size() % 6 == 5 ? 1 : 0);
        }
    s.add_wall(test::plane(Vec3::Zero(), Vec3::UnitZ()));
    Wall outer, inner;
    outer.shape = WallShape::CylinderInside;
    outer.radius_m = r_out;
    inner.shape = WallShape::CylinderOutside;
    inner.radius_m = r_in;
    s.add_wall(outer);
    s.add_wall(inner);
  }
  sim.use_law(m, w, o);
  using namespace contact;
  using Aged = ContactLaw<normal::WithAgeing<normal::Eepa>, tangential::Mindlin, rolling::TypeC>;
  if (one_contact_path) {
    if (eepa) {
      using Law = ContactLaw<test::OneContactOnly<normal::WithAgeing<normal::Eepa>>, tangential::Mindlin, rolling::TypeC>;
      static_assert(!Law::has_batch && Aged::has_batch && Aged::lanes_read_aged_adhesion);
      if (aged) sim.set_law(powder_and_equipment_tables<Law>(m, w, o), "aged_eepa_mindlin_type_c_one_contact");
      else sim.set_law(single_tables<Law>(m, w, o), "eepa_mindlin_type_c_one_contact");
    } else {
      using Law = ContactLaw<test::OneContactOnly<normal::Hertz>, tangential::Mindlin, rolling::None>;
      static_assert(!Law::has_batch && HertzMindlin::has_batch && !HertzMindlin::lanes_read_aged_adhesion);
      sim.set_law(single_tables<Law>(m, w, o), "hertz_mindlin_one_contact");
    }
  } else if (aged) {
    sim.set_law(powder_and_equipment_tables<Aged>(m, w, o), "aged_eepa_mindlin_type_c");
  }
  sim.record_every_n_steps = 7;  // recording and non-recording steps
}

void shear(Simulation& sim, Case c) {
  Wall& floor = sim.system.walls[0];
  if (c == Case::HertzBox) floor.velocity_m_s = Vec3(0.05, 0, 0);
  else floor.angular_velocity_rad_s = Vec3(0, 0, 3.0);
}

constexpr std::int64_t kSettle = 2500, kShear = 1500;

// An aged pull-off of 0.2 mN (about the weight of a particle here) on every other touching contact.
void set_aged_contacts(Simulation& sim) {
  PairList& L = sim.system.pairs;
  for (std::size_t k = 0; k < L.size(); ++k)
    if (L.touching[k] && k % 2 == 0) L.history[k].aged_adhesion_N = 2e-4;
}

void run_case(Simulation& sim, Case c, int threads, bool one_contact_path = false, bool aged = false) {
  build(sim, c, one_contact_path, aged);
  sim.threads = threads;
  sim.run(kSettle);
  if (aged) set_aged_contacts(sim);
  shear(sim, c);
  sim.run(kShear);
}

template <class T>
void expect_same(const std::vector<T>& a, const std::vector<T>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if constexpr (std::is_same_v<T, Vec3>) {
      for (int d = 0; d < 3; ++d) {
        EXPECT_EQ(a[i][d], b[i][d]) << what << "[" << i << "][" << d << "]";
        if (a[i][d] != b[i][d]) return;  // one message per array
      }
    } else {
      EXPECT_EQ(a[i], b[i]) << what << "[" << i << "]";
      if (a[i] != b[i]) return;
    }
  }
}

void expect_identical(const Simulation& x, const Simulation& y) {
  const System &a = x.system, &b = y.system;
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.rebuild_count, b.rebuild_count);
  expect_same(a.particles.id, b.particles.id, "id");
  expect_same(a.particles.position_m, b.particles.position_m, "position");
  expect_same(a.particles.velocity_m_s, b.particles.velocity_m_s, "velocity");
  expect_same(a.particles.angular_velocity_rad_s, b.particles.angular_velocity_rad_s, "angular velocity");
  expect_same(a.particles.force_N, b.particles.force_N, "force");
  expect_same(a.particles.torque_Nm, b.particles.torque_Nm, "torque");
  ASSERT_EQ(a.walls.size(), b.walls.size());
  for (std::size_t k = 0; k < a.walls.size(); ++k)
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(a.walls[k].force_N[d], b.walls[k].force_N[d]) << "wall " << k << " force " << d;
      EXPECT_EQ(a.walls[k].torque_Nm[d], b.walls[k].torque_Nm[d]) << "wall " << k << " torque " << d;
      EXPECT_EQ(a.walls[k].point_m[d], b.walls[k].point_m[d]) << "wall " << k << " point " << d;
    }
  expect_same(a.pairs.touching, b.pairs.touching, "pair touching");
  ASSERT_EQ(a.pairs.history.size(), b.pairs.history.size());
  for (std::size_t k = 0; k < a.pairs.history.size(); ++k) {
    EXPECT_EQ(a.pairs.history[k].tangential_spring_m[0], b.pairs.history[k].tangential_spring_m[0]) << "history " << k;
    EXPECT_EQ(a.pairs.history[k].rolling_torque_Nm[2], b.pairs.history[k].rolling_torque_Nm[2]) << "history " << k;
    EXPECT_EQ(a.pairs.history[k].plastic_overlap_m, b.pairs.history[k].plastic_overlap_m) << "history " << k;
    if (::testing::Test::HasFailure()) return;
  }
  expect_same(x.series.wall_force_N, y.series.wall_force_N, "series wall force");
  expect_same(x.series.kinetic_energy_J, y.series.kinetic_energy_J, "series kinetic energy");
}

// The run must really exercise contacts, walls, rebuilds and periodic images, or bit-identity proves nothing.
void expect_busy(const Simulation& sim, Case c) {
  const System& s = sim.system;
  EXPECT_GT(s.particles.size(), 250u);
  EXPECT_GT(s.rebuild_count, 5);
  std::size_t touching = 0, imaged = 0;
  for (std::size_t k = 0; k < s.pairs.size(); ++k) {
    touching += s.pairs.touching[k];
    imaged += s.pairs.touching[k] && s.pairs.image[k] != 0;
  }
  EXPECT_GT(touching, s.particles.size()) << "a packed bed";
  EXPECT_GT(imaged, 3u) << "contacts across the periodic boundary";
  EXPECT_GT(-s.walls[0].force_N.z(), 0.01) << "the floor carries the bed";
  if (c == Case::HertzBox) {
    EXPECT_GT(s.walls[1].force_N.norm(), 0.0) << "lid in contact";
  } else {
    EXPECT_GT(s.walls[1].force_N.norm() + s.walls[2].force_N.norm(), 0.0) << "cylinders in contact";
  }
  EXPECT_GT(s.walls[0].torque_Nm.norm(), 0.0);
}

class EngineThreads : public ::testing::TestWithParam<Case> {};

TEST_P(EngineThreads, TwoThreadsGiveTheBitsOfOne) {
  const Case c = GetParam();
  Simulation one, two;
  one.series.every_n_steps = two.series.every_n_steps = 100;
  run_case(one, c, 1);
  run_case(two, c, 2);
  expect_busy(one, c);
  expect_identical(one, two);
  // Both paths of the threaded loop ran: particles written directly and "mixed" ones through slots and gather.
  const std::size_t mixed = two.system.force_scratch.mixed_particles.size();
  EXPECT_GT(mixed, 0u);
  EXPECT_LT(mixed, two.system.particles.size() / 2);
  // Recorded per-contact forces of the last recording step (stress, VTK) as well.
  ASSERT_TRUE(one.system.record_valid && two.system.record_valid);
  expect_same(one.system.record.force_on_i_N, two.system.record.force_on_i_N, "recorded pair force");
  expect_same(one.system.record.wall_force_on_particle_N, two.system.record.wall_force_on_particle_N, "recorded wall force");
  expect_same(one.particle_stress_Pa(), two.particle_stress_Pa(), "particle stress");
}

// A step whose force loop also does the next step's kick and drift (Simulation::run between its steps) gives the
// bits of separate steps (run(1) each: its last step never drifts ahead), on one thread and on two.
TEST_P(EngineThreads, StepsDriftedAheadGiveTheBitsOfSeparateSteps) {
  const Case c = GetParam();
  for (const int threads : {1, 2}) {
    Simulation ahead, separate;
    ahead.series.every_n_steps = separate.series.every_n_steps = 100;  // sampled steps do not drift ahead
    run_case(ahead, c, threads);
    build(separate, c);
    separate.threads = threads;
    for (std::int64_t n = 0; n < kSettle; ++n) separate.run(1);
    shear(separate, c);
    for (std::int64_t n = 0; n < kShear; ++n) separate.run(1);
    EXPECT_EQ(separate.system.drifted_ahead_steps, 0) << threads << " threads";
    EXPECT_GT(ahead.system.drifted_ahead_steps, (kSettle + kShear) * 9 / 10) << threads << " threads";
    expect_identical(ahead, separate);
    if (::testing::Test::HasFailure()) return;
  }
}

// A controller between the steps (Simulation::run(steps, between), as the shear cell's servo and bars): driven
// particles (kDriven) whose velocity it sets from the step's contact force on them, and a wall it moves, give the
// bits of run(1) and the controller in turn, on one thread and on two. The largest free speed it reads
// (track_speed) is that after the step's second half kick; the driven particles are not in it.
TEST_P(EngineThreads, ControllerBetweenStepsGivesTheBitsOfSingleSteps) {
  const Case c = GetParam();
  for (const int threads : {1, 2}) {
    Simulation blocks, single;
    std::vector<double> seen_blocks, seen_single;  // the controller's readings, step by step
    for (Simulation* sim : {&blocks, &single}) {
      build(*sim, c);
      sim->series.every_n_steps = 100;
      sim->threads = threads;
      sim->run(kSettle);
      System& s = sim->system;
      for (std::size_t i = 0; i < s.particles.size(); ++i)
        if (s.particles.id[i] % 25 == 3) s.particles.flags[i] = kFrozen | kDriven;
      s.track_speed = true;
      shear(*sim, c);
    }
    // Each driven particle moves up or down by the sum of their vertical contact forces (a servo on them), and the
    // floor's speed follows the largest free speed: both must be read after the step and used in the next.
    auto control = [](Simulation& sim, std::vector<double>& seen) {
      System& s = sim.system;
      double load_N = 0.0;
      for (std::size_t i = 0; i < s.particles.size(); ++i)
        if (s.particles.flags[i] & kDriven) load_N += s.particles.force_N[i].z() - s.particles.mass_kg[i] * s.settings.gravity_m_s2.z();
      seen.push_back(load_N);
      seen.push_back(s.max_speed2_m2_s2);
      seen.push_back(s.walls[0].force_N.z());
      const double v = std::clamp(0.01 - 2.0 * load_N, -0.05, 0.05);
      for (std::size_t i = 0; i < s.particles.size(); ++i)
        if (s.particles.flags[i] & kDriven) s.particles.velocity_m_s[i] = Vec3(0, 0, v);
      s.walls[0].velocity_m_s.y() = 1e-2 * std::sqrt(s.max_speed2_m2_s2);
    };
    control(blocks, seen_blocks);
    blocks.run(kShear, [&] { control(blocks, seen_blocks); });
    control(blocks, seen_blocks);
    control(single, seen_single);
    std::vector<Vec3> start(single.system.particles.size());  // by id
    for (std::size_t i = 0; i < start.size(); ++i)
      start[static_cast<std::size_t>(single.system.particles.id[i])] = single.system.particles.position_m[i];
    std::int64_t speeds_checked = 0;
    for (std::int64_t n = 0; n < kShear; ++n) {
      single.run(1);
      const Particles& p = single.system.particles;
      double free_speed2 = 0.0;
      for (std::size_t i = 0; i < p.size(); ++i)
        if (!(p.flags[i] & kDriven)) free_speed2 = std::max(free_speed2, p.velocity_m_s[i].squaredNorm());
      EXPECT_DOUBLE_EQ(single.system.max_speed2_m2_s2, free_speed2) << "step " << n << ", " << threads << " threads";
      speeds_checked += free_speed2 > 0.0;
      control(single, seen_single);
    }
    EXPECT_EQ(speeds_checked, kShear);
    EXPECT_GT(blocks.system.drifted_ahead_steps, kShear * 9 / 10) << "the steps in between drifted ahead";
    expect_identical(blocks, single);
    expect_same(seen_blocks, seen_single, "controller readings");
    // the controller had something to do: loads on the driven particles, which moved them
    double largest_load = 0.0, moved = 0.0;
    for (std::size_t k = 0; k < seen_single.size(); k += 3) largest_load = std::max(largest_load, std::abs(seen_single[k]));
    const Particles& p = single.system.particles;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.flags[i] & kDriven) moved = std::max(moved, std::abs(p.position_m[i].z() - start[static_cast<std::size_t>(p.id[i])].z()));
    EXPECT_GT(largest_load, 1e-4);
    EXPECT_GT(moved, 1e-6);
    if (::testing::Test::HasFailure()) return;
  }
}

// An exception from the controller ends the run at that step, also from inside the threads' region.
TEST(EngineThreadsController, AnExceptionBetweenStepsEndsTheRun) {
  for (const int threads : {1, 2}) {
    Simulation sim;
    build(sim, Case::HertzBox);
    sim.threads = threads;
    sim.record_every_n_steps = 0;  // one region for the whole run with threads
    sim.run(100);
    int calls = 0;
    EXPECT_THROW(sim.run(200, [&] {
      if (++calls == 40) throw std::runtime_error("controller failed");
    }), std::runtime_error);
    EXPECT_EQ(calls, 40) << threads << " threads";
    EXPECT_EQ(sim.system.step, 140) << threads << " threads";
  }
}

// The threads' shares of the work follow their measured speeds (unequal cores); any split must give the bits of one
// thread, including very uneven ones, and the pair chunks must really follow the shares asked for.
TEST_P(EngineThreads, UnevenThreadSharesGiveTheBitsOfOne) {
  const Case c = GetParam();
  Simulation one;
  run_case(one, c, 1);
  for (const std::vector<double>& share : {std::vector<double>{0.2, 0.8}, std::vector<double>{0.85, 0.15}}) {
    SCOPED_TRACE("shares " + std::to_string(share[0]) + " / " + std::to_string(share[1]));
    Simulation two;
    two.system.force_scratch.fixed_thread_share = share;
    run_case(two, c, 2);
    expect_identical(one, two);
    const ForceScratch& fs = two.system.force_scratch;
    ASSERT_EQ(fs.thread_share, share);
    ASSERT_EQ(fs.chunk_work.size(), 2u);
    const double first = static_cast<double>(fs.chunk_work[0]) / static_cast<double>(fs.chunk_work[0] + fs.chunk_work[1]);
    EXPECT_NEAR(first, share[0], 0.03) << "the first chunk's part of the pair work";
    // A particle's wall contacts go to the thread of its pair chunk (its force is finished, and kicked, there).
    const WallList& WL = two.system.wall_contacts;
    ASSERT_EQ(fs.wall_chunk.size(), 3u);
    EXPECT_EQ(fs.wall_chunk[0], 0u);
    EXPECT_EQ(fs.wall_chunk[2], WL.size());
    ASSERT_GT(WL.size(), 0u);
    for (std::size_t t = 0; t < 2; ++t)
      for (std::size_t c = fs.wall_chunk[t]; c < fs.wall_chunk[t + 1]; ++c) {
        const auto i = static_cast<std::size_t>(WL.particle[c]);
        ASSERT_TRUE(i >= fs.pair_chunk[t] && i < fs.pair_chunk[t + 1]) << "wall contact " << c << " of particle " << i;
      }
    // The mixed particles after the barrier by their pair chunk's thread; their own sums zeroed by the gather for the
    // next step.
    const std::size_t nm = fs.mixed_particles.size();
    ASSERT_GT(nm, 0u);
    ASSERT_EQ(fs.mixed_chunk.size(), 3u);
    EXPECT_EQ(fs.mixed_chunk[0], 0u);
    EXPECT_EQ(fs.mixed_chunk[2], nm);
    for (std::size_t t = 0; t < 2; ++t)
      for (std::size_t m = fs.mixed_chunk[t]; m < fs.mixed_chunk[t + 1]; ++m) {
        const auto p = static_cast<std::size_t>(fs.mixed_particles[m]);
        ASSERT_TRUE(p >= fs.pair_chunk[t] && p < fs.pair_chunk[t + 1]) << "mixed particle " << p << " on thread " << t;
      }
    // The late kicks: every mixed particle among them, each by the thread of its chunk.
    ASSERT_EQ(fs.late_chunk.size(), 3u);
    EXPECT_EQ(fs.late_chunk[2], fs.late_particles.size());
    for (std::size_t t = 0; t < 2; ++t)
      for (std::size_t m = fs.late_chunk[t]; m < fs.late_chunk[t + 1]; ++m) {
        const auto p = static_cast<std::size_t>(fs.late_particles[m]);
        ASSERT_TRUE(p >= fs.pair_chunk[t] && p < fs.pair_chunk[t + 1]) << "late particle " << p << " on thread " << t;
      }
    EXPECT_GT(fs.late_particles.size(), nm);
    for (const std::int32_t p : fs.mixed_particles) ASSERT_TRUE(fs.late[static_cast<std::size_t>(p)]) << "mixed particle " << p;
    for (const std::int32_t p : fs.mixed_particles) {
      ASSERT_EQ(fs.own_force_N[static_cast<std::size_t>(p)], Vec3::Zero()) << "mixed particle " << p;
      ASSERT_EQ(fs.own_torque_Nm[static_cast<std::size_t>(p)], Vec3::Zero()) << "mixed particle " << p;
    }
  }
}

// A particle without own entries whose pairs all belong to another thread's chunk is mixed: its own chunk's thread
// adds its walls and kicks it, so the other thread must not write it directly. Particles 0-3, chunks [0, 2) and
// [2, 4); pairs (0, 3) and (1, 2), both owned in chunk 0; particles 2 and 3 own nothing.
TEST(ThreadChunks, AParticleFedOnlyByAnotherChunkIsMixed) {
  System s;
  for (std::int64_t id = 0; id < 4; ++id) s.particles.id.push_back(id);
  s.pairs.first = {0, 1, 2, 2, 2};
  s.pairs.j = {3, 2};
  s.force_scratch.pair_chunk = {0, 2, 4};
  s.force_scratch.thread_share = {0.5, 0.5};
  detail::mark_mixed(s, 2);
  const ForceScratch& fs = s.force_scratch;
  EXPECT_EQ(fs.mixed, (std::vector<std::uint8_t>{0, 0, 1, 1}));
  EXPECT_EQ(fs.mixed_particles, (std::vector<std::int32_t>{2, 3}));
  EXPECT_EQ(fs.mixed_chunk, (std::vector<std::size_t>{0, 0, 2})) << "both go to the thread of their chunk [2, 4)";
  // An isolated particle (no pairs at all) is not mixed: only its own chunk touches it.
  s.pairs.first = {0, 1, 1, 1, 1};
  s.pairs.j = {1};
  detail::mark_mixed(s, 2);
  EXPECT_EQ(s.force_scratch.mixed, (std::vector<std::uint8_t>{0, 0, 0, 0}));
  EXPECT_TRUE(s.force_scratch.late_particles.empty()) << "nothing mixed, nothing waits for the barrier";
}

// The particles within ForceScratch::kLateReach (2) in index of a mixed one share its cache lines of position, velocity
// and spin: they are kicked after the barrier too ("late"), each by its own chunk's thread. Particles 0-9, chunks
// [0, 5) and [5, 10); pair (4, 8) owned in chunk 0 makes 8 mixed; pair (1, 2) stays within chunk 0.
TEST(ThreadChunks, TheNeighboursInIndexOfAMixedParticleAreKickedLate) {
  System s;
  for (std::int64_t id = 0; id < 10; ++id) s.particles.id.push_back(id);
  s.pairs.first = {0, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2};
  s.pairs.j = {2, 8};
  s.force_scratch.pair_chunk = {0, 5, 10};
  detail::mark_mixed(s, 2);
  const ForceScratch& fs = s.force_scratch;
  EXPECT_EQ(fs.mixed_particles, (std::vector<std::int32_t>{8}));
  EXPECT_EQ(fs.late, (std::vector<std::uint8_t>{0, 0, 0, 0, 0, 0, 1, 1, 1, 1})) << "6 to 9, the list's end included";
  EXPECT_EQ(fs.late_particles, (std::vector<std::int32_t>{6, 7, 8, 9}));
  EXPECT_EQ(fs.late_chunk, (std::vector<std::size_t>{0, 0, 4}));
  // A mixed particle at a chunk's border: its neighbours below are kicked late by the other chunk's thread.
  s.pairs.j = {2, 5};
  detail::mark_mixed(s, 2);
  EXPECT_EQ(fs.mixed_particles, (std::vector<std::int32_t>{5}));
  EXPECT_EQ(fs.late_particles, (std::vector<std::int32_t>{3, 4, 5, 6, 7}));
  EXPECT_EQ(fs.late_chunk, (std::vector<std::size_t>{0, 2, 5})) << "3 and 4 by thread 0, 5 to 7 by thread 1";
  // The first particle mixed: no neighbours below it.
  s.pairs.first = {0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1};
  s.pairs.j = {0};
  s.force_scratch.pair_chunk = {0, 5, 10};
  detail::mark_mixed(s, 2);
  EXPECT_EQ(fs.mixed_particles, (std::vector<std::int32_t>{0}));
  EXPECT_EQ(fs.late_particles, (std::vector<std::int32_t>{0, 1, 2}));
}

// Every fifth particle "late" (ForceScratch::late and the list: kicked apart from the ranges), for the split-kick
// tests.
void mark_every_fifth_late(System& s) {
  s.force_scratch.late.assign(s.particles.size(), 0);
  s.force_scratch.late_particles.clear();
  for (std::size_t i = 0; i < s.particles.size(); i += 5) {
    s.force_scratch.late[i] = 1;
    s.force_scratch.late_particles.push_back(static_cast<std::int32_t>(i));
  }
}

// The threaded kick helpers give kick()'s bits for any split: by range (skipping the mixed ones) plus the list.
TEST(ThreadChunks, SplitHalfKicksGiveTheBitsOfKick) {
  Simulation a, b;
  build(a, Case::HertzBox);
  build(b, Case::HertzBox);
  for (Simulation* sim : {&a, &b}) {
    System& s = sim->system;
    for (std::size_t i = 0; i < s.particles.size(); ++i) {  // forces that differ per particle and component
      s.particles.force_N[i] = Vec3(1e-3 * static_cast<double>(i % 7) - 2e-3, 3e-4, -1e-3 * static_cast<double>(i % 5));
      s.particles.torque_Nm[i] = Vec3(1e-9, -2e-9 * static_cast<double>(i % 3), 5e-10);
    }
    mark_every_fifth_late(s);
  }
  const std::vector<Vec3> before = a.system.particles.velocity_m_s;
  a.system.kick();
  System& s = b.system;
  const std::size_t n = s.particles.size(), half = n / 3;
  s.kick_range(0, half, true);
  s.kick_range(half, n, true);
  s.kick_particles(s.force_scratch.late_particles.data(), s.force_scratch.late_particles.data() + s.force_scratch.late_particles.size());
  expect_same(a.system.particles.velocity_m_s, s.particles.velocity_m_s, "velocity");
  expect_same(a.system.particles.angular_velocity_rad_s, s.particles.angular_velocity_rad_s, "angular velocity");
  std::size_t kicked = 0;
  for (std::size_t i = 0; i < n; ++i) kicked += a.system.particles.velocity_m_s[i] != before[i];
  EXPECT_GT(kicked, n / 2) << "the kick changed the velocities";
}

// The same with the next step's kick and drift fused in (kick(true), the force loop's drift_ahead): the bits of
// kick() then kick_drift(), and the same rebuild decision from the largest displacement of the split.
TEST(ThreadChunks, SplitKicksDriftedAheadGiveTheBitsOfKickThenKickDrift) {
  for (const double push_m : {0.0, 1e-3}) {  // without, and with one particle moved beyond half the skin
    Simulation a, b;
    build(a, Case::HertzBox);
    build(b, Case::HertzBox);
    for (Simulation* sim : {&a, &b}) {
      sim->run(10);  // lists built, a bed in motion
      System& s = sim->system;
      s.particles.velocity_m_s[17].x() += push_m / s.settings.dt_s;
      mark_every_fifth_late(s);
    }
    const std::vector<Vec3> before = a.system.particles.position_m;
    a.system.kick();
    a.system.kick_drift();
    System& s = b.system;
    const std::size_t n = s.particles.size(), third = n / 3;
    KickMaxima maxima = s.kick_range(0, third, true, true);
    maxima.merge(s.kick_range(third, n, true, true));
    const std::int32_t* late = s.force_scratch.late_particles.data();
    maxima.merge(s.kick_particles(late, late + s.force_scratch.late_particles.size(), true));
    s.drifted_ahead(maxima.displacement2_m2);
    s.kick_drift();  // the walls only
    expect_same(a.system.particles.position_m, s.particles.position_m, "position");
    expect_same(a.system.particles.velocity_m_s, s.particles.velocity_m_s, "velocity");
    expect_same(a.system.particles.angular_velocity_rad_s, s.particles.angular_velocity_rad_s, "angular velocity");
    expect_same(a.system.particles.force_N, s.particles.force_N, "force reset");
    expect_same(a.system.particles.torque_Nm, s.particles.torque_Nm, "torque reset");
    EXPECT_EQ(a.system.walls[1].point_m, s.walls[1].point_m) << "the servo lid moved alike";
    EXPECT_EQ(a.system.needs_rebuild(), push_m > 0.0);
    EXPECT_EQ(a.system.needs_rebuild(), s.needs_rebuild());
    EXPECT_NE(a.system.particles.position_m[3], before[3]) << "the drift moved the particles";
  }
}

// The transpose built on owner ranges in parallel (PairList::build_incoming(threads)) is the serial counting sort:
// checked against the definition (slot of entry k = in_first[j] + the entries before k with the same j; in_split[p]
// = in_first[p] + those of them owned below p), for a settled bed's list and a small list with empty owners, also
// when the runtime starts fewer threads than asked.
TEST(ThreadChunks, ThreadedTransposeGivesTheSerialSlots) {
  Simulation sim;
  build(sim, Case::HertzBox);
  sim.run(50);
  PairList small;
  small.first = {0, 0, 3, 3, 4, 6, 6};
  small.j = {5, 3, 4, 5, 5, 4};
  for (const PairList* list : {&sim.system.pairs, &small}) {
    const std::size_t n = list->first.size() - 1, m = list->j.size();
    ASSERT_GT(m, 0u);
    std::vector<std::int32_t> count(n, 0), in_first(n + 1, 0), slot(m), split(n), owner(m);
    for (std::int32_t jj : list->j) ++count[static_cast<std::size_t>(jj)];
    for (std::size_t p = 0; p < n; ++p) in_first[p + 1] = in_first[p] + count[p];
    for (std::size_t p = 0; p < n; ++p) {
      split[p] = in_first[p];
      for (std::int32_t k = 0; k < list->first[p]; ++k) split[p] += list->j[static_cast<std::size_t>(k)] == static_cast<std::int32_t>(p);
    }
    for (std::size_t i = 0; i < n; ++i)
      for (std::int32_t k = list->first[i]; k < list->first[i + 1]; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        owner[kk] = static_cast<std::int32_t>(i);
        slot[kk] = in_first[static_cast<std::size_t>(list->j[kk])];
        for (std::size_t q = 0; q < kk; ++q) slot[kk] += list->j[q] == list->j[kk];
      }
    for (const int threads : {1, 2, 3}) {
      PairList L = *list;
      L.build_incoming(threads);
      EXPECT_EQ(L.in_first, in_first) << threads << " threads";
      EXPECT_EQ(L.in_split, split) << threads << " threads";
      EXPECT_EQ(L.in_slot, slot) << threads << " threads";
      EXPECT_EQ(L.owner, owner) << threads << " threads";
      // Fewer threads than asked (a call inside a parallel region, where the runtime starts one): the same result.
      PairList nested = *list;
      const int levels = omp_get_max_active_levels();
      omp_set_max_active_levels(1);
#pragma omp parallel num_threads(2)
      {
#pragma omp single
        nested.build_incoming(threads);
      }
      omp_set_max_active_levels(levels);
      EXPECT_EQ(nested.in_first, in_first) << threads << " threads asked, nested";
      EXPECT_EQ(nested.in_slot, slot) << threads << " threads asked, nested";
      EXPECT_EQ(nested.in_split, split) << threads << " threads asked, nested";
    }
  }
}

// Without fixed shares the measured ones are used: one entry per thread, summing to 1, none starved.
TEST_P(EngineThreads, MeasuredThreadSharesAreUsed) {
  Simulation two;
  run_case(two, GetParam(), 2);
  const ForceScratch& fs = two.system.force_scratch;
  ASSERT_EQ(fs.thread_share.size(), 2u);
  EXPECT_NEAR(fs.thread_share[0] + fs.thread_share[1], 1.0, 1e-12);
  EXPECT_GE(std::min(fs.thread_share[0], fs.thread_share[1]), 0.1);
  constexpr std::size_t K = ForceScratch::kBusyStride;
  ASSERT_EQ(fs.thread_busy_ns.size(), 2 * K);
  EXPECT_GT(fs.thread_busy_ns[ForceScratch::kBusyPairs], 0);
  EXPECT_GT(fs.thread_busy_ns[K + ForceScratch::kBusyPairs], 0);
  EXPECT_GT(fs.thread_busy_ns[ForceScratch::kBusyKick] + fs.thread_busy_ns[K + ForceScratch::kBusyKick], 0)
      << "the half kick runs in the threaded force loop";
  EXPECT_GT(fs.thread_busy_ns[ForceScratch::kBusyBarrier] + fs.thread_busy_ns[K + ForceScratch::kBusyBarrier], 0)
      << "the wait at the mid-step barrier is recorded";
  EXPECT_EQ(fs.thread_busy_ns[ForceScratch::kBusyPhases], 0) << "thread 0's padding is never written";
}

// The contact lanes (contact/lanes.hpp: the law evaluated for a batch of pairs in SIMD lanes) against the same law
// one contact at a time, through a whole settle + shear with walls, images and recording steps.
TEST_P(EngineThreads, ContactLanesGiveTheBitsOfTheOneContactPath) {
  const Case c = GetParam();
  Simulation lanes, one;
  lanes.series.every_n_steps = one.series.every_n_steps = 100;
  const bool aged = c == Case::EepaSector;  // and through the ageing wrapper's lanes
  run_case(lanes, c, 1, false, aged);
  run_case(one, c, 1, true, aged);
  expect_busy(lanes, c);
  expect_identical(lanes, one);
  ASSERT_TRUE(lanes.system.record_valid && one.system.record_valid);
  expect_same(lanes.system.record.normal_force_N, one.system.record.normal_force_N, "recorded normal force");
  expect_same(lanes.system.record.tangential_force_N, one.system.record.tangential_force_N, "recorded tangential force");
}

#ifdef RSTDEM_LANES_AVX2_DISPATCH
// The portable build compiles the pair loop and the lane law twice, for the baseline and for AVX2, the lane law and
// the lane kinematics a third time for AVX-512, and picks at run time (force_loop.hpp): all copies must give the
// same bits (no FMA).
TEST_P(EngineThreads, BaselineAndAvx2CopiesGiveTheSameBits) {
  const Case c = GetParam();
  bool& avx2 = detail::avx2_copies_enabled();
  bool& avx512 = detail::avx512_law_enabled();
  if (!avx2) GTEST_SKIP() << "this CPU has no AVX2: only the baseline copy can run";
  const bool had_avx512 = avx512;
  Simulation wide, avx2_only, baseline;
  wide.series.every_n_steps = avx2_only.series.every_n_steps = baseline.series.every_n_steps = 100;
  const bool aged = c == Case::EepaSector;
  run_case(wide, c, 1, false, aged);  // with the AVX-512 lane law where the CPU has it
  avx512 = false;
  run_case(avx2_only, c, 1, false, aged);
  avx2 = false;
  run_case(baseline, c, 1, false, aged);
  avx2 = true;
  avx512 = had_avx512;
  expect_busy(wide, c);
  expect_identical(wide, baseline);
  expect_identical(avx2_only, baseline);
  if (!had_avx512) std::cout << "[ note ] this CPU has no AVX-512: its lane law copy was not run\n";
}
#endif

TEST_P(EngineThreads, CheckpointResumeAcrossThreadCounts) {
  const Case c = GetParam();
  Simulation ref;
  run_case(ref, c, 1);
  const auto path = rstdem::test::scratch_path("threads_" + std::to_string(static_cast<int>(c)) + ".h5");
  // 3 threads (uneven chunks) only for the second half: oversubscribed barriers are slow on a loaded machine.
  for (int pair : {0, 1}) {
    const int before = pair == 0 ? 2 : 1, after = pair == 0 ? 1 : 3;
    SCOPED_TRACE("threads " + std::to_string(before) + " then resumed with " + std::to_string(after));
    Simulation a;
    build(a, c);
    a.threads = before;
    a.run(kSettle);
    shear(a, c);
    a.run(kShear / 2);
    a.save_checkpoint(path);
    Simulation b;
    build(b, c);  // law and settings; the state comes from the checkpoint
    b.load_checkpoint(path);
    b.threads = after;
    b.run(kShear - kShear / 2);
    expect_identical(ref, b);
  }
  std::filesystem::remove(path);
}

INSTANTIATE_TEST_SUITE_P(Laws, EngineThreads, ::testing::Values(Case::HertzBox, Case::EepaSector),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           return std::string(i.param == Case::HertzBox ? "HertzBox" : "EepaSector");
                         });

TEST(ThreadShares, SpeedsFromWorkOverTime) {
  std::vector<double> share;
  estimate_thread_shares({100, 300}, {1000, 1000}, share);  // thread 1 did three times the work in the same time
  ASSERT_EQ(share.size(), 2u);
  EXPECT_DOUBLE_EQ(share[0], 0.25);
  EXPECT_DOUBLE_EQ(share[1], 0.75);
  estimate_thread_shares({100, 100}, {1000, 2000}, share);  // thread 1 half as fast
  EXPECT_DOUBLE_EQ(share[0], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(share[1], 1.0 / 3.0);
}

TEST(ThreadShares, APreemptedThreadIsNotStarved) {
  std::vector<double> share;
  estimate_thread_shares({100, 100}, {1000, 1000000000}, share);
  ASSERT_EQ(share.size(), 2u);
  EXPECT_GT(share[1], 0.1);
  EXPECT_NEAR(share[0] + share[1], 1.0, 1e-12);
}

TEST(ThreadShares, NoMeasurementKeepsTheShares) {
  std::vector<double> share{0.4, 0.6};
  estimate_thread_shares({100, 0}, {1000, 1000}, share);  // a thread without work
  EXPECT_EQ(share, (std::vector<double>{0.4, 0.6}));
  estimate_thread_shares({100, 100}, {1000, 0}, share);   // or without time
  EXPECT_EQ(share, (std::vector<double>{0.4, 0.6}));
  estimate_thread_shares({100, 100}, {1000}, share);      // sizes differ
  EXPECT_EQ(share, (std::vector<double>{0.4, 0.6}));
}

TEST(ThreadShares, RangesFollowTheShares) {
  const std::vector<double> share{0.25, 0.75};
  EXPECT_EQ(thread_range_begin(100, share, 0, 2), 0u);
  EXPECT_EQ(thread_range_begin(100, share, 1, 2), 25u);
  EXPECT_EQ(thread_range_begin(100, share, 2, 2), 100u);
  // shares for another thread count: equal parts
  EXPECT_EQ(thread_range_begin(99, share, 1, 3), 33u);
  EXPECT_EQ(thread_range_begin(99, share, 2, 3), 66u);
  EXPECT_EQ(thread_range_begin(99, share, 3, 3), 99u);
}

TEST(EngineThreadsConfig, ZeroThreadsIsAnError) {
  Simulation sim;
  build(sim, Case::HertzBox);
  sim.threads = 0;
  EXPECT_THROW(sim.run(1), std::invalid_argument);
}

}  // namespace
}  // namespace rstdem::dem
