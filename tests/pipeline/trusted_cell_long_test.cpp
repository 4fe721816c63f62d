// Issue 35: the trusted diagnosis cell (data/configs/trusted.ini) keeps the packing scatter a fit can trust: 5 seeds
// (plan replicates from seed 6: packings other than the 1-5 of bench/diagnosis.sh, whose figures are in
// docs/validation.md "The diagnosis cells") at every sigma_sh of the thesis plans (400 / 800 / 1600 / 3200 Pa after
// 4 kPa), each preshear settled, and tau_sh's relative std between the seeds at most 3 % at every level. About 3
// minutes on 2 threads; the engine's threads are this test process' share of the cores (scripts/test).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "rstdem/common/cores.hpp"
#include "rstdem/pipeline/replay/replay.hpp"
#include "scratch.hpp"

namespace {
namespace fs = std::filesystem;
namespace pipeline = rstdem::pipeline;

TEST(TrustedCell, PackingScatterIsAtMostThreePercentAtEverySigmaShOfTheThesisPlans) {
  const fs::path d = rstdem::test::fresh_scratch_dir("trusted_cell");
  std::ofstream(d / "plan.ini") << "[plan]\nname = trusted\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 400 800 1600 3200\n"
                                   "replicates = 5\n";
  pipeline::ReplayOptions opt;
  opt.out_dir = d / "replay";
  opt.progress = false;
  const auto r = pipeline::replay(std::string(RSTDEM_DATA_DIR) + "/configs/trusted.ini", {"--simulation.threads", std::to_string(rstdem::available_cores()), "--simulation.seed", "6"},
                                  pipeline::read_plan(d / "plan.ini"), opt);
  ASSERT_EQ(r.points.size(), 20u);
  std::map<double, std::vector<double>> tau;
  std::vector<double> pre;
  for (const auto& p : r.points) {
    EXPECT_TRUE(p.steady_state_reached) << p.condition.test_id;
    ASSERT_TRUE(p.tau_sh_Pa.has_value()) << p.condition.test_id;
    tau[p.condition.sigma_sh_Pa].push_back(*p.tau_sh_Pa);
  }
  ASSERT_EQ(tau.size(), 4u);
  for (const auto& [sh, v] : tau) {
    ASSERT_EQ(v.size(), 5u) << sh;
    double m = 0, ss = 0;
    for (double x : v) m += x / 5.0;
    for (double x : v) ss += (x - m) * (x - m);
    const double rel = std::sqrt(ss / 4.0) / m;
    std::printf("trusted cell, sigma_sh %.0f Pa: tau_sh %.0f Pa, %.2f %% between 5 seeds\n", sh, m, 100 * rel);
    EXPECT_LE(rel, 0.03) << "sigma_sh " << sh << " Pa";
  }
}

}  // namespace
