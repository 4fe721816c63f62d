// Reduction criteria, QC bookkeeping, time-locus sigma_1 sources, points-table input and the result files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rstdem/common/h5.hpp"
#include "rstdem/rst_analysis/analysis.hpp"
#include "rstdem/rst_analysis/synth.hpp"

using namespace rstdem::rst;
namespace fs = std::filesystem;

namespace {
Trial synthetic_trial(double tau_pre, double tau_peak, bool drop_after_peak, double preshear_creep = 0.0) {
  Trial t;
  t.meta.test_id = "x";
  t.meta.sigma_pre_Pa = 4000;
  t.meta.sigma_sh_Pa = 1600;
  double time = 0;
  for (int i = 0; i < 100; ++i, time += 1) {
    t.curve.time_s.push_back(time);
    t.curve.step.push_back(Step::preshear);
    t.curve.sigma_Pa.push_back(4000);
    t.curve.tau_Pa.push_back(tau_pre * (1 - std::exp(-(i + 1) / 10.0)) + preshear_creep * i);
  }
  for (int i = 0; i < 60; ++i, time += 1) {
    t.curve.time_s.push_back(time);
    t.curve.step.push_back(Step::shear);
    t.curve.sigma_Pa.push_back(1600);
    const double rise = tau_peak * std::min(1.0, (i + 1) / 30.0);
    t.curve.tau_Pa.push_back(i < 30 || !drop_after_peak ? rise : tau_peak * (1 - 0.005 * (i - 29)));
  }
  return t;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST(Reduction, SteadyStateAndPeak) {
  const auto r = reduce_trial(synthetic_trial(3000, 2000, true), {}, {});
  ASSERT_TRUE(r.failures.empty());
  EXPECT_NEAR(*r.tau_pre_Pa, 3000, 3000 * 1e-3);
  EXPECT_NEAR(*r.sigma_pre_Pa, 4000, 1e-9);
  EXPECT_NEAR(*r.tau_sh_Pa, 2000, 2000 * 0.01);
  EXPECT_NEAR(*r.sigma_sh_Pa, 1600, 1e-9);
}

TEST(Reduction, FlagsPreshearThatNeverSteadies) {
  const auto r = reduce_trial(synthetic_trial(3000, 2000, true, 5.0), {}, {});  // 5 Pa/s creep: 5 % drift over 30 s
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_NE(r.failures[0].find("steady state"), std::string::npos);
  EXPECT_FALSE(r.tau_pre_Pa);
}

TEST(Reduction, FlagsShearWithoutPeak) {
  const auto r = reduce_trial(synthetic_trial(3000, 2000, false), {}, {});
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_NE(r.failures[0].find("no peak"), std::string::npos);
  EXPECT_FALSE(r.tau_sh_Pa);
}

TEST(Analysis, PointsTableTimeLociTakeSigma1FromTheInstantaneousLocus) {
  const auto dir = fs::temp_directory_path() / "rstdem_analysis_test";
  fs::create_directories(dir);
  const auto table = dir / "points.csv";
  std::ofstream(table) << "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa,replicate\n"
                          "B,0,5000,3250,1000,1150,1\nB,0,5000,3250,2500,1980,1\nB,0,5000,3250,4000,2790,1\n"
                          "D,0.5,5000,3250,1000,1450,1\nD,0.5,5000,3250,2500,2290,1\nD,0.5,5000,3250,4000,3110,1\n"
                          "D2,0.5,5000,3250,1000,1450,2\nD2,0.5,5000,3250,2500,2290,2\nD2,0.5,5000,3250,4000,3110,2\n";
  const auto in = load_inputs({table});
  AnalysisSettings st;
  st.qc.defect_threshold_Pa = 0.0;  // vector D's 1450 Pa point is no bench-transfer defect
  const auto r = analyse(in, st);
  ASSERT_EQ(r.loci.size(), 3u);
  const auto& b = r.loci[0];
  const auto& d = r.loci[1];
  const auto& d2 = r.loci[2];
  EXPECT_EQ(b.sigma_1_source, "own preshear");
  EXPECT_EQ(d.sigma_1_source, "instantaneous locus B");
  EXPECT_EQ(d2.sigma_1_source.rfind("instantaneous group mean", 0), 0u);  // no replicate 2 at t = 0
  EXPECT_NEAR(*d.q.sigma_c_Pa, 3053.1864, 1e-3) << *d.q.sigma_1_Pa << " " << d.q.fit->tau_c_Pa;
  EXPECT_NEAR(*d.q.ff_c, 3.0570, 5e-5);                                   // test vector D
  EXPECT_NEAR(*d2.q.sigma_1_Pa, 9333.6626, 1e-3);
  // Results: files exist, JSON has no NaN, every row is in qc.csv, points.csv reads back.
  const auto out = dir / "out";
  write_results(out, r, in);
  const std::string summary = slurp(out / "summary.json");
  EXPECT_EQ(summary.find("NaN"), std::string::npos);
  const auto j = nlohmann::json::parse(summary);
  EXPECT_EQ(j["qc"]["n_trials"], 9);
  EXPECT_EQ(j["loci"][1]["sigma_1_source"], "instantaneous locus B");
  EXPECT_TRUE(j["groups"][0]["quantities"]["ff_c"].contains("ci80"));
  const auto back = analyse(load_inputs({out / "points.csv"}), st);
  EXPECT_EQ(analyse(in, {}).points[3].exclusions.size(), 1u);  // with the default 2000 Pa rule it is excluded
  EXPECT_NEAR(*back.loci[1].q.ff_c, *d.q.ff_c, 1e-9);
  std::istringstream qc(slurp(out / "qc.csv"));
  std::string line;
  int rows = -1;
  while (std::getline(qc, line)) ++rows;
  EXPECT_EQ(rows, 9);
  auto f = rstdem::h5::open_file(out / "analysis.h5", false);
  EXPECT_TRUE(rstdem::h5::exists(f, "summary/summary_json"));
  EXPECT_EQ(rstdem::h5::read_strings(f, "summary/loci/locus_id").size(), 3u);
}

TEST(Analysis, EveryTrialIsReportedWithItsReason) {
  SynthSettings s;
  s.seed = 3;
  s.replicates = 2;
  AnalysisInput in;
  in.trials = generate_rst_set(s);
  // Damage one record: cut its shear step before the peak, so the detector must flag it.
  auto& c = in.trials[5].curve;
  std::size_t keep = c.size();
  while (keep > 0 && c.step[keep - 1] == Step::shear) --keep;
  keep += 30;
  for (auto* v : {&c.time_s, &c.sigma_Pa, &c.tau_Pa, &c.displacement_m, &c.lid_height_m}) v->resize(keep);
  c.step.resize(keep);
  AnalysisSettings st;
  st.qc.exclude_sigma_sh_Pa = {400};
  const auto r = analyse(in, st);
  ASSERT_EQ(r.points.size(), in.trials.size());
  int excluded = 0;
  for (const auto& p : r.points) {
    if (!p.kept()) {
      ++excluded;
      EXPECT_FALSE(p.exclusions.front().empty());
    }
    if (p.sigma_sh_nominal_Pa == 400.0) EXPECT_FALSE(p.kept());
  }
  EXPECT_NE(r.points[5].exclusions.front().find("no peak"), std::string::npos);
  const auto j = summary_json(r);
  EXPECT_EQ(j["qc"]["n_excluded"].get<int>(), excluded);
  EXPECT_EQ(j["qc"]["n_kept"].get<int>() + excluded, static_cast<int>(in.trials.size()));
  for (const auto& L : j["loci"]) EXPECT_FALSE(L["sigma_1_Pa"].is_number() && std::isnan(L["sigma_1_Pa"].get<double>()));
}

TEST(Analysis, ExtraConfidenceLevelAndDefectThresholdSwitch) {
  SynthSettings s;
  AnalysisInput in;
  in.trials = generate_rst_set(s);
  AnalysisSettings st;
  st.ci_levels = {0.8, 0.95, 0.9};
  st.qc.defect_threshold_Pa = 0.0;  // disabled: the defect trials stay in
  const auto r = analyse(in, st);
  int kept = 0;
  for (const auto& p : r.points) kept += p.kept();
  EXPECT_EQ(kept, 36);
  const auto j = summary_json(r);
  const auto& q = j["groups"][1]["quantities"]["tau_c_Pa"];
  ASSERT_TRUE(q.contains("ci90"));
  EXPECT_LT(q["ci90"][0].get<double>(), q["ci80"][0].get<double>());
  EXPECT_GT(q["ci90"][0].get<double>(), q["ci95"][0].get<double>());
}

TEST(Analysis, StoreHoldsTheTrialCurves) {
  SynthSettings s;
  s.replicates = 1;
  AnalysisInput in;
  in.trials = generate_rst_set(s);
  const auto r = analyse(in, {});
  const auto out = fs::temp_directory_path() / "rstdem_analysis_test" / "store";
  write_results(out, r, in);
  auto f = rstdem::h5::open_file(out / "analysis.h5", false);
  auto g = rstdem::h5::open_group(f, "trials/t0.5h_s1600Pa_r1");
  EXPECT_EQ(rstdem::h5::read_doubles(g, "tau_Pa").size(), in.trials[6].curve.size());
  EXPECT_EQ(rstdem::h5::attr_string(g, "status"), "kept");
  EXPECT_DOUBLE_EQ(rstdem::h5::attr_double(g, "consolidation_time_h"), 0.5);
}
