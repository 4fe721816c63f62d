// Issue 6, "data with a hidden effect", with the DEM replay as the model (data/configs/tiny.ini, about 390
// particles): rstdem synth -> rstdem analyse -> rstdem diagnose / rstdem calibrate --with, end to end through the
// CLI. The base model: the thesis' NaBH4 RR parameters with the storage stage ("during") and without the constant
// pull-off force, so that ageing, liquid_bridge, rolling_resistance and pull_off are candidates.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "render_fixtures.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using rstdem::test::fresh_dir;
using rstdem::test::run_rstdem;
using rstdem::test::slurp;

const std::string kModel = std::string(RSTDEM_DATA_DIR) + "/configs/tiny.ini";
const std::string kBase = " --consolidation.method during --material.pull_off_force_N 0";
// storage time and stress as in the thesis' time-consolidation tests, a short locus (3 sigma_sh) per time
const std::string kTimePlan =
    "[plan]\nname = tc\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 800 1600 3200\nconsolidation_time_h = 0 1\n"
    "consolidation_stress_Pa = 8611\n";
// a dried and a humid sample (3 wt%), one locus each
const std::string kMoisturePlan = "[plan]\nname = w\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 800 1600 3200\nmoisture_wt_pct = 0 3\n";
// DEM-size fits: 2 seeds for the packing scatter, 12 GP evaluations per fit
const std::string kFit = " --model-seeds 2 --budget 12";

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// synth (15 % replicate noise, 3 replicates) + analyse with the DEM criteria synth prints; returns the analysis dir.
fs::path measured_with(const fs::path& d, const std::string& effects, const std::string& plan = kTimePlan) {
  std::ofstream(d / "plan.ini") << plan;
  const std::string synth = "synth --config " + kModel + kBase + " --test " + (d / "plan.ini").string() + effects +
                            " --noise 15% --replicates 3 --seed 7 --out " + (d / "synth").string();
  EXPECT_EQ(run_rstdem(synth, d / "synth.log"), 0) << slurp(d / "synth.log");
  const json s = read_json(d / "synth" / "synth.json");
  std::string args;
  for (const auto& a : s.at("analyse_args")) args += " " + a.get<std::string>();
  EXPECT_EQ(run_rstdem("analyse " + (d / "synth").string() + " --out " + (d / "analysis").string() + args + " -q", d / "analyse.log"), 0)
      << slurp(d / "analyse.log");
  return d / "analysis";
}

TEST(DiagnoseDem, HiddenLiquidBridgesRankedFirstAndCalibrateWithThemCutsTheErrorThreefold) {
  const fs::path d = fresh_dir("diag_dem_bridges");
  ::setenv("RSTDEM_DEM_CACHE", (d / "dem-runs").c_str(), 1);  // calibrate reuses diagnose's replays
  const fs::path an = measured_with(d, " --effect liquid_bridge=0.5", kMoisturePlan);
  ASSERT_EQ(run_rstdem("diagnose --measured " + an.string() + " --model " + kModel + kBase + kFit + " --out " + (d / "diag").string(),
                       d / "diag.log"), 0) << slurp(d / "diag.log");
  const json j = read_json(d / "diag" / "diagnosis.json");
  ASSERT_GE(j.at("ranking").size(), 4u) << j.dump(2);  // ageing, liquid_bridge, rolling_resistance, pull_off
  EXPECT_EQ(j["ranking"][0]["effect"], "liquid_bridge") << j.dump(2);
  EXPECT_EQ(j["verdict"], "missing_effect") << j.dump(2);
  const double noise = j.at("noise_nrmse").get<double>();

  ASSERT_EQ(run_rstdem("calibrate --measured " + an.string() + " --model " + kModel + kBase + kFit +
                           " --with liquid_bridge --out " + (d / "cal").string(), d / "cal.log"), 0) << slurp(d / "cal.log");
  const json c = read_json(d / "cal" / "calibration.json");
  for (const char* k : {"effects", "parameters", "nrmse_before", "nrmse_after", "n_dem_runs"}) EXPECT_TRUE(c.contains(k)) << k;
  EXPECT_EQ(c["effects"], json::array({"liquid_bridge"}));
  const double before = c["nrmse_before"].get<double>(), after = c["nrmse_after"].get<double>();
  EXPECT_GE(before / after, 3.0) << c.dump(2);
  EXPECT_LE(after, 1.5 * noise) << "noise level " << noise << "\n" << c.dump(2);
  ::unsetenv("RSTDEM_DEM_CACHE");
}

TEST(DiagnoseDem, DataFromTheBaseModelItselfHaveNothingMissing) {
  const fs::path d = fresh_dir("diag_dem_none");
  const fs::path an = measured_with(d, "");
  ASSERT_EQ(run_rstdem("diagnose --measured " + an.string() + " --model " + kModel + kBase + kFit + " --out " + (d / "diag").string(),
                       d / "diag.log"), 0) << slurp(d / "diag.log");
  const json j = read_json(d / "diag" / "diagnosis.json");
  EXPECT_EQ(j["verdict"], "none_missing") << j.dump(2);
}

}  // namespace
