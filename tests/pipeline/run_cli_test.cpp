// `rstdem run`: the whole chain on the thesis' 0 h exports with the DEM model at diagnosis-sweep size and tiny
// fit budgets (the numbers are not the point here; docs/run.md). Checks every stage's output, the report
// sections, and that a rerun is served from the DEM cache.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "render_fixtures.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using rstdem::test::fresh_dir;
using rstdem::test::run_rstdem;
using rstdem::test::slurp;

TEST(RunCli, ChainsAnalyseCalibrateReplayCompareDiagnoseReport) {
  const fs::path d = fresh_dir("run_cli");
  fs::create_directories(d / "measured");
  for (const auto& e : fs::directory_iterator(fs::path(RSTDEM_DATA_DIR) / "thesis"))
    if (e.path().filename().string().rfind("t0h_", 0) == 0) fs::copy_file(e.path(), d / "measured" / e.path().filename());
  std::ofstream(d / "plan.ini") << "[plan]\nname = p\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 800 1600 3200\n";
  std::ofstream(d / "run.ini") << "[run]\nmeasured = measured\nanalyse_args = --exclude-sigma-sh-Pa 400\n"
                               << "model = " << RSTDEM_DATA_DIR << "/configs/tiny.ini\n"
                               << "tests = plan.ini\ncalibration = gp\nbudget = 3\nmodel_seeds = 0\ndiagnose = true\n";
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run_rstdem("run --config " + (d / "run.ini").string() + " --out " + (d / "out").string(), d / "run.log"), 0)
      << slurp(d / "run.log");
  const double first = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const char* f : {"analysis/summary.json", "calibration/calibration.json", "replay/summary.json",
                        "compare/comparison.csv", "diagnosis/diagnosis.json", "report/report.html"})
    EXPECT_TRUE(fs::exists(d / "out" / f)) << f;
  std::ifstream cin(d / "out" / "calibration" / "calibration.json");
  const json cal = json::parse(cin);
  EXPECT_NE(cal.at("evaluator").get<std::string>().find("DEM replay"), std::string::npos);
  EXPECT_EQ(cal.at("parameters").size(), 2u);
  std::ifstream din(d / "out" / "diagnosis" / "diagnosis.json");
  const json dg = json::parse(din);
  EXPECT_TRUE(dg.contains("verdict") && dg.contains("ranking")) << dg.dump(2);
  const std::string page = slurp(d / "out" / "report" / "report.html");
  EXPECT_NE(page.find("Verdict: "), std::string::npos);
  EXPECT_NE(page.find("class=\"calibration\""), std::string::npos);
  EXPECT_NE(page.find("class=\"comparison\""), std::string::npos);

  const std::string cal_text = slurp(d / "out" / "calibration" / "calibration.json");
  // the rerun is served from DIR/dem-runs
  ASSERT_EQ(run_rstdem("run --config " + (d / "run.ini").string() + " --out " + (d / "out").string(), d / "rerun.log"), 0)
      << slurp(d / "rerun.log");
  std::ifstream din2(d / "out" / "diagnosis" / "diagnosis.json");
  EXPECT_EQ(json::parse(din2).at("verdict"), dg.at("verdict"));
  // same inputs, same cache: the calibration is reproduced exactly (deterministic GP, cached replays)
  EXPECT_EQ(slurp(d / "out" / "calibration" / "calibration.json"), cal_text);
  std::cout << "first run " << first << " s\n";
}

// analyse_args are `rstdem analyse` options read by analyse's own parser: a wrong one is refused before any stage
// runs, naming the run config's file, line and key, and nothing is written.
TEST(RunCli, AnUnknownAnalyseOptionNamesTheRunConfigLineAndKey) {
  const fs::path d = fresh_dir("run_cli_bad_args");
  std::ofstream(d / "run.ini") << "[run]\nmeasured = " << RSTDEM_DATA_DIR << "/thesis\n"
                               << "analyse_args = --exclude-sigma-sh-Pa 400 --no-such-option 1\n"
                               << "model = " << RSTDEM_DATA_DIR << "/configs/tiny.ini\n";
  EXPECT_NE(run_rstdem("run --config " + (d / "run.ini").string() + " --out " + (d / "out").string(), d / "run.log"), 0);
  const std::string log = slurp(d / "run.log");
  EXPECT_NE(log.find("run.ini"), std::string::npos) << log;
  EXPECT_NE(log.find("analyse_args"), std::string::npos) << log;
  EXPECT_NE(log.find("no-such-option"), std::string::npos) << log;
  EXPECT_NE(log.find(":3"), std::string::npos) << "line 3 of the config: " << log;
  EXPECT_FALSE(fs::exists(d / "out" / "analysis")) << "no stage ran";
}

}  // namespace
