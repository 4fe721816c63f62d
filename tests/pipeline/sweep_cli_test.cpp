// `rstdem sweep` end to end: local pool, resume, singleton MPI init, and mpirun -np 2 giving the same sweep.csv.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include "scratch.hpp"

namespace {
namespace fs = std::filesystem;

const std::string kTests = std::string(RSTDEM_DATA_DIR) + "/plans/thesis-time-consolidation.ini";

struct Fixture {
  fs::path dir;
  std::string args;  // everything except --out
  Fixture() {
    dir = rstdem::test::fresh_scratch_dir("sweep_cli");
    std::ofstream(dir / "plan.ini") << "[sweep]\nname = cli\n[fixed]\nmaterial.pull_off_force_N = -4e-5\n[vary]\n"
                                       "material.static_friction = 0.2, 0.45, 0.7\n"
                                       "material.surface_energy_J_m2 = 2, 5\n"
                                       "consolidation.ageing_gain = 0, 0.05\n";
    std::ofstream(dir / "model.json") << R"({"parameters": {"material.plasticity_ratio": 0.3}})";
    args = " sweep --plan " + (dir / "plan.ini").string() + " --model analytic:" + (dir / "model.json").string() +
           " --test " + kTests;
  }
  ~Fixture() { fs::remove_all(dir); }
};

int sh(const std::string& cmd, std::string* out = nullptr) {
  const std::string log = rstdem::test::scratch_path("sweep_cli.log").string();
  const int rc = std::system((cmd + " > " + log + " 2>&1").c_str());
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  if (out) *out = ss.str();
  fs::remove(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

using rstdem::test::slurp;

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::stringstream ss(s);
  for (std::string l; std::getline(ss, l);) v.push_back(l);
  return v;
}

TEST(SweepCli, LocalPoolWritesStoreAndCsvAndResumes) {
  Fixture f;
  std::string out;
  ASSERT_EQ(sh(std::string(RSTDEM_BINARY) + f.args + " --out " + (f.dir / "a").string() + " --jobs 2", &out), 0) << out;
  const auto csv = lines(slurp(f.dir / "a" / "sweep.csv"));
  ASSERT_EQ(csv.size(), 13u);  // header + 3 x 2 x 2
  EXPECT_EQ(csv[0].rfind("run_id,status,consolidation.ageing_gain,material.pull_off_force_N,"
                         "material.static_friction,material.surface_energy_J_m2,tau_pre_Pa:",
                         0),
            0u)
      << csv[0];
  EXPECT_NE(csv[0].find("tau_sh_Pa:t1h_pre4000Pa_sh400Pa"), std::string::npos) << csv[0];
  for (std::size_t i = 1; i < csv.size(); ++i) EXPECT_NE(csv[i].find(",ok,"), std::string::npos) << csv[i];
  EXPECT_TRUE(fs::exists(f.dir / "a" / "sweep.h5"));
  // Rerun: nothing is computed again, the CSV is unchanged.
  ASSERT_EQ(sh(std::string(RSTDEM_BINARY) + f.args + " --out " + (f.dir / "a").string(), &out), 0) << out;
  EXPECT_NE(out.find("0 computed now, 12 already stored"), std::string::npos) << out;
  EXPECT_EQ(lines(slurp(f.dir / "a" / "sweep.csv")), csv);
  // Serial run gives the identical file.
  ASSERT_EQ(sh(std::string(RSTDEM_BINARY) + f.args + " --out " + (f.dir / "b").string() + " --jobs 1 -q", &out), 0) << out;
  EXPECT_EQ(slurp(f.dir / "b" / "sweep.csv"), slurp(f.dir / "a" / "sweep.csv"));
  // Bad plan: error with file and line, non-zero exit.
  std::ofstream(f.dir / "bad.csv") << "material.static_friction\nabc\n";
  const std::string bad = std::string(RSTDEM_BINARY) + " sweep --plan " + (f.dir / "bad.csv").string() +
                          " --model analytic: --test " + kTests + " --out " + (f.dir / "c").string();
  EXPECT_EQ(sh(bad, &out), 1);
  EXPECT_NE(out.find("bad.csv:2"), std::string::npos) << out;
}

// A plan's moisture levels are conditions of their own (the analytic stand-in's liquid bridges depend on them):
// a dried and a humid locus give two columns each, with different strengths at the same stresses.
TEST(SweepCli, TheMoistureLevelsOfATestPlanAreSweptAsConditionsOfTheirOwn) {
  Fixture f;
  std::ofstream(f.dir / "w.ini") << "[plan]\nname = w\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 1600\nmoisture_wt_pct = 0 3\n";
  std::ofstream(f.dir / "one.ini") << "[sweep]\nname = one\n[vary]\ncontact.liquid_bridge.surface_tension_N_m = 0.07\n";
  std::string out;
  ASSERT_EQ(sh(std::string(RSTDEM_BINARY) + " sweep --plan " + (f.dir / "one.ini").string() + " --model analytic: --test " +
                   (f.dir / "w.ini").string() + " --out " + (f.dir / "w").string() + " -q", &out), 0) << out;
  const auto csv = lines(slurp(f.dir / "w" / "sweep.csv"));
  ASSERT_EQ(csv.size(), 2u) << slurp(f.dir / "w" / "sweep.csv");
  auto cells = [](const std::string& line) {  // every cell, the empty error column at the end too
    std::vector<std::string> v(1);
    for (char ch : line)
      if (ch == ',') v.emplace_back();
      else v.back().push_back(ch);
    return v;
  };
  const auto head = cells(csv[0]), row = cells(csv[1]);
  ASSERT_EQ(head.size(), row.size()) << csv[0] << "\n" << csv[1];
  std::vector<double> tau_sh;
  for (std::size_t k = 0; k < head.size(); ++k)
    if (head[k].rfind("tau_sh_Pa:", 0) == 0) tau_sh.push_back(std::stod(row[k]));
  ASSERT_EQ(tau_sh.size(), 2u) << csv[0];
  EXPECT_NE(csv[0].find("_w0wt"), std::string::npos) << csv[0];
  EXPECT_NE(csv[0].find("_w3wt"), std::string::npos) << csv[0];
  EXPECT_NE(tau_sh[0], tau_sh[1]) << "dried and humid at the same stresses\n" << csv[1];
}

TEST(SweepCli, MpiRunWithTwoRanksGivesTheLocalCsv) {
  if (sh("command -v mpirun") != 0) GTEST_SKIP() << "mpirun not on PATH (scripts/setup installs openmpi-bin)";
  Fixture f;
  std::string out;
  ASSERT_EQ(sh(std::string(RSTDEM_BINARY) + f.args + " --out " + (f.dir / "local").string() + " --jobs 2 -q", &out), 0)
      << out;
  const std::string mpirun = "timeout 120 mpirun --allow-run-as-root --oversubscribe -np 2 ";
  ASSERT_EQ(sh(mpirun + RSTDEM_BINARY + f.args + " --out " + (f.dir / "mpi").string(), &out), 0) << out;
  EXPECT_NE(out.find("12 computed now"), std::string::npos) << out;
  EXPECT_EQ(slurp(f.dir / "mpi" / "sweep.csv"), slurp(f.dir / "local" / "sweep.csv"));
  // Resume under MPI: a finished store is not recomputed.
  ASSERT_EQ(sh(mpirun + RSTDEM_BINARY + f.args + " --out " + (f.dir / "mpi").string(), &out), 0) << out;
  EXPECT_NE(out.find("0 computed now, 12 already stored"), std::string::npos) << out;
  // Started without mpirun but with --mpi: OpenMPI singleton init, local pool.
  ASSERT_EQ(sh("timeout 120 " + std::string(RSTDEM_BINARY) +
                   f.args + " --mpi -q --out " + (f.dir / "single").string(),
               &out),
            0)
      << out;
  EXPECT_EQ(slurp(f.dir / "single" / "sweep.csv"), slurp(f.dir / "local" / "sweep.csv"));
}

TEST(SweepCli, DemReplayTaskRunsTheShearCell) {
  // One short DEM replay (fast.ini, one shear point; about 10 s): the --config path end to end.
  Fixture f;
  std::ofstream(f.dir / "tests.ini") << "[plan]\nname = one\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 1600\nconsolidation_time_h = 0\n";
  std::ofstream(f.dir / "dem.csv") << "material.static_friction\n0.3\n";
  const std::string cmd = std::string(RSTDEM_BINARY) + " sweep -q --plan " + (f.dir / "dem.csv").string() + " --config " +
                          RSTDEM_DATA_DIR + "/configs/fast.ini --test " + (f.dir / "tests.ini").string() + " --out " +
                          (f.dir / "dem").string() + " --jobs 1";
  std::string out;
  ASSERT_EQ(sh(cmd, &out), 0) << out;
  const auto csv = lines(slurp(f.dir / "dem" / "sweep.csv"));
  ASSERT_EQ(csv.size(), 2u);
  EXPECT_EQ(csv[0], "run_id,status,material.static_friction,peak_found:one_t0h_pre4000Pa_sh1600Pa_r1,"
                    "steady_state_reached:one_t0h_pre4000Pa_sh1600Pa_r1,tau_pre_Pa:one_t0h_pre4000Pa_sh1600Pa_r1,"
                    "tau_sh_Pa:one_t0h_pre4000Pa_sh1600Pa_r1,error");
  std::vector<std::string> cells;
  std::stringstream ss(csv[1]);
  for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
  ASSERT_GE(cells.size(), 7u) << csv[1];
  EXPECT_EQ(cells[1], "ok");
  const double tau_pre = std::stod(cells[5]), tau_sh = std::stod(cells[6]);
  // Below the preshear stress and above the pure-friction bound mu * sigma_sh (cohesive powder).
  EXPECT_GT(tau_sh, 0.3 * 1600);
  EXPECT_LT(tau_sh, tau_pre);
  EXPECT_TRUE(fs::exists(f.dir / "dem" / "work" / cells[0] / "curves"));
  ASSERT_EQ(sh(cmd, &out), 0) << out;
  EXPECT_NE(out.find("0 computed now, 1 already stored"), std::string::npos) << out;
}

}  // namespace
