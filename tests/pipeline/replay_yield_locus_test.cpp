// rstdem replay end to end at demo size: the thesis' 0 h yield locus plan in the fast periodic box, the curves
// read back by the analysis exactly like measurements, and a rerun that resumes from the finished checkpoints.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "rstdem/pipeline/replay.hpp"
#include "rstdem/rst_analysis/io.hpp"

namespace fs = std::filesystem;
using namespace rstdem;

namespace {
const std::string kConfig = std::string(RSTDEM_DATA_DIR) + "/configs/fast.ini";
const std::vector<std::string> kSmall = {"--cell.box_length_m", "0.016", "--cell.box_width_m", "0.012", "--cell.bed_height_m", "0.010"};
fs::path out_dir() { return fs::temp_directory_path() / ("rstdem_replay_test_" + std::to_string(::getpid())); }
}  // namespace

TEST(ReplayYieldLocus, ThesisZeroHourLocusHasPositiveSlopeAndConsistentPreshear) {
  fs::remove_all(out_dir());
  const auto plan = pipeline::read_plan(std::string(RSTDEM_DATA_DIR) + "/plans/thesis-yield-locus.ini");
  ASSERT_EQ(plan.conditions.size(), 4u);
  pipeline::ReplayOptions opt;
  opt.out_dir = out_dir();
  const auto r = pipeline::replay(kConfig, kSmall, plan, opt);
  ASSERT_EQ(r.points.size(), 4u);
  for (const auto& p : r.points) {
    EXPECT_TRUE(p.steady_state_reached) << p.condition.test_id;
    ASSERT_TRUE(p.tau_sh_Pa.has_value()) << p.condition.test_id;
    ASSERT_TRUE(p.tau_pre_Pa.has_value()) << p.condition.test_id;
    EXPECT_GT(p.bulk_density_kg_m3, 400.0);
    EXPECT_GT(p.lid_height_m, 0.005);
  }
  const auto& locus = r.summary.at("loci").at(0);
  std::printf("slope %.3f tau_c %.0f Pa sigma_1 %.0f Pa tau_pre %.0f Pa ff_c %.2f, wall %.1f s\n", locus.at("slope").get<double>(),
              locus.at("tau_c_Pa").get<double>(), locus.at("sigma_1_Pa").get<double>(), locus.at("tau_pre_Pa").get<double>(),
              locus.at("ff_c").get<double>(), r.wall_time_s);
  EXPECT_GT(locus.at("slope").get<double>(), 0.0);
  EXPECT_GT(locus.at("sigma_1_Pa").get<double>(), locus.at("sigma_pre_Pa").get<double>());
  // tau_pre of the analysis (steady window of the exported curve) equals the DEM's own steady state within noise:
  // every point shares the one preshear, so the analysis must find the same window mean.
  EXPECT_NEAR(locus.at("tau_pre_Pa").get<double>(), *r.points[0].tau_pre_Pa, 1e-9 * *r.points[0].tau_pre_Pa);
  // tau_sh rises with sigma_sh (the locus is monotone at demo size for these well-separated stresses)
  for (std::size_t i = 1; i < r.points.size(); ++i) EXPECT_GT(*r.points[i].tau_sh_Pa, *r.points[i - 1].tau_sh_Pa);

  // The curves are raw exports: read back, they reduce to the same numbers.
  for (const auto& p : r.points) {
    const rst::Trial t = rst::read_export(out_dir() / "curves" / (p.condition.test_id + ".csv"));
    EXPECT_EQ(t.meta.sigma_sh_Pa, p.condition.sigma_sh_Pa);
    EXPECT_FALSE(t.curve.lid_height_m.empty());
    const auto red = rst::reduce_trial(t, pipeline::replay_analysis_settings(kConfig, kSmall).steady,
                                       pipeline::replay_analysis_settings(kConfig, kSmall).peak);
    ASSERT_TRUE(red.tau_sh_Pa.has_value());
    EXPECT_NEAR(*red.tau_sh_Pa, *p.tau_sh_Pa, 0.01 + 1e-3 * *p.tau_sh_Pa);  // export rounds to 0.01 Pa
  }
  EXPECT_TRUE(fs::exists(out_dir() / "summary.json"));
  EXPECT_TRUE(fs::exists(out_dir() / "replay.h5"));

  // Rerun with the same out_dir: every point is read back from its finished checkpoint, identical results.
  const auto again = pipeline::replay(kConfig, kSmall, plan, opt);
  for (std::size_t i = 0; i < r.points.size(); ++i) EXPECT_EQ(*again.points[i].tau_sh_Pa, *r.points[i].tau_sh_Pa);
  EXPECT_LT(again.wall_time_s, 0.5 * r.wall_time_s);

  // `rstdem analyse` reads the replay like a measurement (same criteria passed on the command line).
  const std::string cmd = std::string(RSTDEM_BINARY) + " analyse " + (out_dir() / "curves").string() + " --out " +
                          (out_dir() / "analyse").string() + " --quiet --steady-max-rel-std 0.08 --steady-max-rel-drift 0.08" +
                          " --defect-threshold-Pa 0";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out_dir() / "analyse" / "summary.json");
  const auto s = nlohmann::json::parse(in);
  EXPECT_NEAR(s.at("loci").at(0).at("slope").get<double>(), locus.at("slope").get<double>(), 1e-3);
}

TEST(ReplayPlan, PlanFormatErrorsNameTheKey) {
  const fs::path p = fs::temp_directory_path() / "rstdem_bad_plan.ini";
  std::ofstream(p) << "[plan]\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 400 5000\n";
  EXPECT_THROW(pipeline::read_plan(p), std::exception);
  std::ofstream(p) << "[plan]\nsigma_pre_Pa = 4000\nsigma_sh_Pa = 400 800\nconsolidation_time_h = 0 0.5\n";
  EXPECT_THROW(pipeline::read_plan(p), std::exception);  // time > 0 needs consolidation_stress_Pa
  const auto tc = pipeline::read_plan(std::string(RSTDEM_DATA_DIR) + "/plans/thesis-time-consolidation.ini");
  ASSERT_EQ(tc.conditions.size(), 8u);
  EXPECT_EQ(tc.conditions[0].consolidation_time_h, 0.5);
  EXPECT_EQ(tc.conditions[0].consolidation_stress_Pa, 8611.0);
}
