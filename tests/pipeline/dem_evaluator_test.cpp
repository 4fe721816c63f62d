// The DEM evaluator's adaptive preshear (DemEvaluatorOptions::settle_travel_factor): a replay group whose preshear
// does not settle within the travel limit is replayed with a longer one, and one that still does not settle is
// excluded from fits with its reason (Evaluation::excluded). On data/configs/tiny.ini (about 390 particles).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "render_fixtures.hpp"
#include "rstdem/pipeline/calibrate/design.hpp"
#include "rstdem/pipeline/model/dem_evaluator.hpp"

namespace {
namespace fs = std::filesystem;
using namespace rstdem::pipeline;

const std::string kModel = std::string(RSTDEM_DATA_DIR) + "/configs/tiny.ini";

// 800 / 1600 / 3200 Pa at 4 kPa preshear (calibrate/design.hpp)
std::vector<TestCondition> locus() { return locus_design({0.0}, {4000.0}, {0.2, 0.4, 0.8}); }

DemEvaluatorOptions options(const fs::path& dir, double travel_m, double factor) {
  DemEvaluatorOptions o;
  o.config_path = kModel;
  o.overrides = {"--consolidation.method", "during", "--material.pull_off_force_N", "0",
                 "--procedure.preshear_max_displacement_m", std::to_string(travel_m)};
  o.work_dir = dir / "dem-runs";
  o.progress = false;
  o.jobs = 1;
  o.settle_travel_factor = factor;
  return o;
}
}  // namespace

// A preshear cut at 6 mm of travel (the steady-state window alone is 6 mm at 0.1 m/s) does not settle; without the
// adaptive preshear its evaluation is flagged with the travel, with it (factor 5) the group is replayed at the
// config's own 30 mm and settles.
TEST(DemEvaluator, APreshearCutShortIsReplayedWithTheLongerTravelAndSettles) {
  const fs::path d = rstdem::test::fresh_dir("dem_eval_settle");
  DemReplayEvaluator off(options(d, 0.006, 1.0));
  const Evaluation e0 = off.evaluate_full({}, locus());
  EXPECT_EQ(off.runs_preshear_not_steady(), 1u);
  EXPECT_EQ(off.runs_preshear_rerun(), 0u);
  ASSERT_EQ(e0.excluded.size(), 3u);
  EXPECT_NE(e0.exclusion().find("not steady within 0.006 m travel"), std::string::npos) << e0.exclusion();

  // kept (a small cell's choice): the same run, used, still counted
  DemEvaluatorOptions keep = options(d, 0.006, 1.0);
  keep.keep_unsettled = true;
  DemReplayEvaluator kept(keep);
  const Evaluation ek = kept.evaluate_full({}, locus());
  EXPECT_EQ(ek.exclusion(), "");
  EXPECT_EQ(kept.runs_preshear_not_steady(), 1u);
  EXPECT_EQ(ek.tau_sh_Pa, e0.tau_sh_Pa) << "the same cached run";

  DemReplayEvaluator on(options(d, 0.006, 5.0));
  const Evaluation e1 = on.evaluate_full({}, locus());
  EXPECT_EQ(on.runs_preshear_rerun(), 1u);
  EXPECT_EQ(on.runs_preshear_not_steady(), 0u) << e1.exclusion();
  EXPECT_EQ(e1.exclusion(), "");
  EXPECT_EQ(on.distinct_runs(), 2u) << "the cut run and its longer replay";
  // the longer replay is a run of its own (cached): evaluating again runs nothing new
  on.evaluate_full({}, locus());
  EXPECT_EQ(on.distinct_runs(), 2u);
}

// A corner of the default ranges (friction 0.6, surface energy 3.1 J/m2) whose preshear does not settle within
// the config's 30 mm (ReplaysWithoutSteadyPreshearAreCounted): replayed at 90 mm it settles (measured; the run is
// deterministic), so the evaluation is usable.
TEST(DemEvaluator, AnUnsettledCornerOfTheDefaultRangesSettlesWithTheLongerTravel) {
  const fs::path d = rstdem::test::fresh_dir("dem_eval_corner");
  DemReplayEvaluator ev(options(d, 0.03, 3.0));
  const ParameterSet wild{{"material.static_friction", 0.6}, {"material.surface_energy_J_m2", 3.122222222222222}};
  const Evaluation e = ev.evaluate_full(wild, locus());
  EXPECT_EQ(ev.runs_preshear_rerun(), 1u) << "it does not settle within 30 mm";
  EXPECT_EQ(ev.runs_preshear_not_steady(), 0u) << e.exclusion();
  EXPECT_EQ(e.exclusion(), "");
}

// A lone replay group runs with the engine's threads on every core (DemEvaluatorOptions::jobs): the same bits as
// one group on one thread, and the same cache entry (the thread count is not in the run's key).
TEST(DemEvaluator, ALoneGroupOnTwoCoresRunsThreadedWithTheSameBitsAndCacheEntry) {
  const fs::path d = rstdem::test::fresh_dir("dem_eval_threads");
  DemEvaluatorOptions one = options(d / "one", 0.03, 3.0), two = options(d / "two", 0.03, 3.0);
  two.jobs = 2;
  DemReplayEvaluator a(one), b(two);
  const Evaluation ea = a.evaluate_full({}, locus()), eb = b.evaluate_full({}, locus());
  ASSERT_EQ(ea.tau_sh_Pa.size(), eb.tau_sh_Pa.size());
  for (std::size_t i = 0; i < ea.tau_sh_Pa.size(); ++i) EXPECT_EQ(ea.tau_sh_Pa[i], eb.tau_sh_Pa[i]) << i;
  std::vector<std::string> ids_a, ids_b;
  for (const auto& e : fs::directory_iterator(d / "one" / "dem-runs")) ids_a.push_back(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(d / "two" / "dem-runs")) ids_b.push_back(e.path().filename().string());
  EXPECT_EQ(ids_a, ids_b);
}

// With consolidation.method = during the storage times of a preshear stress branch from one preshear: a time yield
// locus (0 h and 0.5 h at 8611 Pa) is one run, not one per storage time, and its values are bit for bit those of
// the times evaluated one at a time (docs/replay.md, "Branching"). With "after" each time is a run of its own.
TEST(DemEvaluator, StorageTimesOfOnePreshearShareOneRunWithTheBitsOfSeparateRuns) {
  const fs::path d = rstdem::test::fresh_dir("dem_eval_shared_preshear");
  std::vector<TestCondition> both;
  for (double t : {0.0, 0.5})
    for (TestCondition c : locus()) {
      c.consolidation_time_h = t;
      c.storage_stress_Pa = 8611.0;
      both.push_back(c);
    }
  const ParameterSet ageing{{"consolidation.ageing_gain", 0.5}};
  DemReplayEvaluator shared(options(d / "shared", 0.03, 1.0));
  const Evaluation all = shared.evaluate_full(ageing, both);
  EXPECT_EQ(shared.distinct_runs(), 1u);
  EXPECT_EQ(shared.n_runs(), 2u) << "the cost unit still counts a run per consolidation time";
  DemReplayEvaluator apart(options(d / "apart", 0.03, 1.0));
  const std::vector<TestCondition> now(both.begin(), both.begin() + 3), stored(both.begin() + 3, both.end());
  const Evaluation e0 = apart.evaluate_full(ageing, now), e1 = apart.evaluate_full(ageing, stored);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(all.tau_sh_Pa[i], e0.tau_sh_Pa[i]) << both[i].label();
    EXPECT_EQ(all.tau_sh_Pa[3 + i], e1.tau_sh_Pa[i]) << both[3 + i].label();
  }
  EXPECT_GT(all.tau_sh_Pa[4], all.tau_sh_Pa[1]) << "the ageing raised the stored strength";

  DemEvaluatorOptions o = options(d / "after", 0.03, 1.0);
  o.overrides[1] = "after";
  DemReplayEvaluator after(o);
  after.evaluate_full({}, both);
  EXPECT_EQ(after.distinct_runs(), 2u);
}
