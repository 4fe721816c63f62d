// diagnose on synthetic "measurements" from the analytic stand-in with a hidden effect (seeded noise).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <random>
#include <filesystem>
#include <fstream>
#include <iostream>


#include <nlohmann/json.hpp>

#include "rstdem/pipeline/model/analytic_evaluator.hpp"
#include "rstdem/pipeline/calibrate/design.hpp"
#include "rstdem/pipeline/diagnose/diagnose.hpp"
#include "rstdem/pipeline/replay/replay.hpp"
#include "scratch.hpp"

using namespace rstdem::pipeline;
using A = AnalyticCellEvaluator;

namespace {
const ParameterSpace kFree({{A::kMu, "-", 0.1, 1.0, false}, {A::kGamma, "J/m2", 0.5, 30.0, false}});
const ParameterSet kTruthBase{{A::kMu, 0.55}, {A::kGamma, 5.0}};
constexpr double kNoise_Pa = 100.0;  // replicate std, of the order of the thesis' 80 % CIs

ParameterSet with(ParameterSet p, const char* key, double v) {
  p[key] = v;
  return p;
}
std::vector<MeasuredPoint> measure(const ParameterSet& truth, const std::vector<TestCondition>& design, std::uint64_t seed) {
  A ev;
  return synthesize_measurements(ev, truth, design, kNoise_Pa, 3, seed);
}
void print(const char* name, const Diagnosis& d) {
  std::cout << "[" << name << "] verdict " << d.verdict << (d.effect ? " (" + *d.effect + ")" : "") << ", chi2 " << d.chi2
            << " / " << d.chi2_threshold << ", nrmse " << d.nrmse_free << " -> " << d.nrmse_with_effect << " (noise "
            << d.noise_nrmse << "), runs " << d.n_dem_runs << "\n";
  for (const auto& c : d.ranking) std::cout << "    " << c.effect << " " << c.explained_fraction << ": " << c.sentence << "\n";
  for (const auto& t : d.ties) {
    std::cout << "    tie:";
    for (const auto& e : t.effects) std::cout << " " << e;
    std::cout << " (similarity " << t.similarity << ")\n";
  }
  for (const auto& t : d.next_tests) std::cout << "    next: " << t.sentence << "\n";
}
const std::vector<TestCondition> kTimeDesign = locus_design({0.0, 0.5, 1.0}, {4000.0}, {0.2, 0.4, 0.8});
// the same with a dried sample beside the humid one: load-driven ageing acts on both, moisture-driven caking (solid
// bridges) only on the humid one, so the two are told apart
const std::vector<TestCondition> kTimeMoistureDesign = locus_design({0.0, 0.5, 1.0}, {4000.0}, {0.2, 0.4, 0.8}, {0.0, 2.0});
}  // namespace

TEST(Diagnose, HiddenAgeingIsRankedFirstAndItsRefitReachesTheNoise) {
  A ev;
  const auto pts = measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeMoistureDesign, 11);
  const auto d = diagnose(ev, pts, kFree, {}, EffectRegistry::builtin());
  print("ageing", d);
  ASSERT_GE(d.ranking.size(), 4u);
  EXPECT_EQ(d.ranking[0].effect, "ageing");
  EXPECT_EQ(d.verdict, "missing_effect");
  ASSERT_TRUE(d.effect);
  EXPECT_EQ(*d.effect, "ageing");
  EXPECT_GE(d.nrmse_free / d.nrmse_with_effect, 3.0);
  EXPECT_LE(d.nrmse_with_effect, 1.5 * d.noise_nrmse);
  EXPECT_NEAR(d.refit_params.at(A::kAgeingGain), 0.15, 0.025);
  EXPECT_NE(d.ranking[0].sentence.find("storage time"), std::string::npos) << d.ranking[0].sentence;
  EXPECT_TRUE(d.ties.empty());
  const auto j = to_json(d);
  for (const char* k : {"ranking", "verdict", "ties", "next_tests"}) EXPECT_TRUE(j.contains(k)) << k;
}

TEST(Diagnose, GpCalibratedDiagnosisNeedsFarFewerRuns) {
  A ev;
  const auto pts = measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeMoistureDesign, 11);
  DiagnoseOptions opt;
  opt.use_gp = true;
  const auto d = diagnose(ev, pts, kFree, {}, EffectRegistry::builtin(), opt);
  print("ageing, GP", d);
  EXPECT_EQ(d.ranking[0].effect, "ageing");
  EXPECT_EQ(d.verdict, "missing_effect");
  EXPECT_LE(d.nrmse_with_effect, 1.5 * d.noise_nrmse);
  // every candidate with a signature is refitted (6 here) and the refits reuse the free fit's evaluations: ~1150 runs,
  // against ~32500 with LM through the evaluator (6 replay groups per evaluation)
  EXPECT_LT(d.n_dem_runs, 1500u);
}

TEST(Diagnose, HiddenPlasticityWithTwoPreshearLevelsRanksDifferently) {
  A ev;
  const auto design = locus_design({0.0}, {4000.0, 8000.0}, {0.1, 0.2, 0.4, 0.8});
  const auto d = diagnose(ev, measure(with(kTruthBase, A::kPlasticity, 0.2), design, 12), kFree, {}, EffectRegistry::builtin());
  print("plasticity", d);
  EXPECT_EQ(d.ranking[0].effect, "plasticity");
  EXPECT_EQ(d.verdict, "missing_effect");
  EXPECT_LE(d.nrmse_with_effect, 1.5 * d.noise_nrmse);
}

// The refit frees what the design constrains: on three storage times the ageing time constant is fitted too (its
// truth 0.6 h is not the registry's 0.3 h), and recovered within its stated uncertainty.
TEST(Diagnose, ThreeStorageTimesFreeTheAgeingTimeConstant) {
  A ev;
  const ParameterSet truth = with(with(kTruthBase, A::kAgeingGain, 0.15), A::kAgeingTime, 0.6);
  const auto d = diagnose(ev, measure(truth, locus_design({0.0, 0.25, 0.5, 1.0}, {4000.0}, {0.2, 0.4, 0.8}, {0.0, 2.0}), 21),
                          kFree, {}, EffectRegistry::builtin());
  print("ageing, tau 0.6 h", d);
  ASSERT_EQ(d.verdict, "missing_effect");
  ASSERT_EQ(*d.effect, "ageing");
  const auto& c = d.ranking[0];
  EXPECT_EQ(c.refit_parameters, 2u);  // gain and time constant
  EXPECT_TRUE(c.held.empty());
  EXPECT_LE(d.nrmse_with_effect, 1.5 * d.noise_nrmse);
  bool found = false;
  for (const auto& q : c.parameters)
    if (q.name == A::kAgeingTime) {
      found = true;
      ASSERT_TRUE(q.std);
      EXPECT_NEAR(q.value, 0.6, 3.0 * *q.std + 0.02) << "std " << *q.std;
    }
  EXPECT_TRUE(found);
  // with two storage times the time constant is held at the registry's value, and the output says why
  const auto d2 = diagnose(ev, measure(truth, locus_design({0.0, 1.0}, {4000.0}, {0.2, 0.4, 0.8}, {0.0, 2.0}), 21), kFree, {},
                           EffectRegistry::builtin());
  ASSERT_EQ(d2.ranking[0].effect, "ageing");
  ASSERT_EQ(d2.ranking[0].held.size(), 1u);
  EXPECT_EQ(d2.ranking[0].held[0].key, A::kAgeingTime);
  EXPECT_NE(d2.ranking[0].held[0].reason.find("2 level"), std::string::npos) << d2.ranking[0].held[0].reason;
}

// An effect of the model can be too strong: data made with half the model's pull-off force are diagnosed as
// "the constant pull-off force is too strong", the refit recovering the truth.
TEST(Diagnose, AnIncludedEffectThatIsTooStrongIsReportedAsWeaker) {
  A ev;
  const auto design = locus_design({0.0}, {4000.0, 8000.0}, {0.1, 0.2, 0.4, 0.8});
  const ParameterSet model{{A::kPullOff, -8e-4}};
  const auto d = diagnose(ev, measure(with(kTruthBase, A::kPullOff, -2e-4), design, 22), kFree, model, EffectRegistry::builtin());
  print("pull-off too strong", d);
  ASSERT_EQ(d.verdict, "effect_too_strong");
  ASSERT_TRUE(d.effect);
  EXPECT_EQ(*d.effect, "pull_off");
  EXPECT_EQ(d.ranking[0].direction, "weaker");
  // the truth within the refit's stated uncertainty (the surface energy is free and partly compensates)
  double sd = 0;
  for (const auto& q : d.ranking[0].parameters)
    if (q.name == A::kPullOff) sd = q.std.value_or(0);
  EXPECT_GT(sd, 0.0);
  EXPECT_NEAR(d.ranking[0].refit_value, -2e-4, 3 * sd);
  ASSERT_FALSE(d.changes.empty());
  EXPECT_NE(d.changes[0].sentence.find("too strong"), std::string::npos) << d.changes[0].sentence;
  EXPECT_LE(d.nrmse_with_effect, 1.5 * d.noise_nrmse);
  const auto j = to_json(d);
  EXPECT_EQ(j["ranking"][0]["direction"], "weaker");
  EXPECT_EQ(j["verdict"], "effect_too_strong");
}

// The null case does not depend on the noise draw: data from the model itself are none_missing for at least 4 of
// 5 noise seeds (at the 95 % level, 5 % false alarms per draw are expected).
TEST(Diagnose, DataFromTheModelItselfAreNoneMissingForMostNoiseDraws) {
  A ev;
  int none = 0;
  for (std::uint64_t seed = 31; seed < 36; ++seed) {
    const auto d = diagnose(ev, measure(kTruthBase, kTimeDesign, seed), kFree, {}, EffectRegistry::builtin());
    none += d.verdict == "none_missing";
    if (d.verdict != "none_missing") print("null case", d);
  }
  EXPECT_GE(none, 4);
}

// A candidate whose signature is far inside the scatter is reported as undetectable on the design, with the
// numbers, instead of "explains 0 %": here rolling resistance against a model scatter of 30 % of tau.
TEST(Diagnose, ACandidateInsideTheScatterIsUndetectableWithItsNumbers) {
  A ev;
  auto pts = measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeDesign, 23);
  for (auto& q : pts) q.model_std_Pa = 0.3 * q.mean_Pa;
  const auto d = diagnose(ev, pts, kFree, {}, EffectRegistry::builtin());
  print("inside the scatter", d);
  EXPECT_GT(d.model_scatter_rel, 0.25);
  const CandidateResult* roll = nullptr;
  for (const auto& c : d.ranking)
    if (c.effect == "rolling_resistance") roll = &c;
  ASSERT_TRUE(roll);
  EXPECT_FALSE(roll->detectable);
  EXPECT_LT(roll->screen_signature_chi2, 4.0);
  EXPECT_NE(roll->sentence.find("undetectable on this design"), std::string::npos) << roll->sentence;
  EXPECT_TRUE(to_json(d)["ranking"][0].contains("screen_signature_chi2"));
}

// Solid bridges (humidity caking) grow with storage time only when the sample holds moisture: on two moistures and
// two storage times diagnose tells them from ageing (time, any moisture) and liquid bridges (moisture, no time);
// with one moisture it cannot, and proposes the test that can (a dried sample).
TEST(Diagnose, SolidBridgesAreToldApartOnTwoMoisturesAndTwoStorageTimes) {
  A ev;
  const ParameterSet truth = with(kTruthBase, A::kSolidBridge, 3e4);
  const auto design = locus_design({0.0, 1.0}, {4000.0}, {0.2, 0.4, 0.8}, {0.5, 3.0});
  const auto d = diagnose(ev, measure(truth, design, 24), kFree, {}, EffectRegistry::builtin());
  print("solid bridges, 2 x 2", d);
  ASSERT_EQ(d.verdict, "missing_effect");
  EXPECT_EQ(*d.effect, "solid_bridge");
  EXPECT_TRUE(d.ties.empty());
  EXPECT_LE(d.nrmse_with_effect, 1.5 * d.noise_nrmse);
  const auto one = diagnose(ev, measure(truth, locus_design({0.0, 1.0}, {4000.0}, {0.2, 0.4, 0.8}, {3.0}), 25), kFree, {},
                            EffectRegistry::builtin());
  print("solid bridges, one moisture", one);
  ASSERT_EQ(one.verdict, "ambiguous");
  const auto& tied = one.ties[0].effects;
  EXPECT_NE(std::find(tied.begin(), tied.end(), "solid_bridge"), tied.end());
  EXPECT_NE(std::find(tied.begin(), tied.end(), "ageing"), tied.end());
  // the proposals include the missing design: the stored locus on a dried sample separates the two
  bool moisture = false;
  for (const auto& t : one.next_tests) moisture = moisture || (t.kind == "moisture" && !t.separates.empty());
  EXPECT_TRUE(moisture);
}

TEST(Diagnose, HiddenLiquidBridgeWithMoistureDesign) {
  A ev;
  const auto design = locus_design({0.0}, {4000.0}, {0.1, 0.2, 0.4, 0.8}, {1.0, 4.0, 8.0});
  const auto d = diagnose(ev, measure(with(kTruthBase, A::kSurfaceTension, 0.072), design, 13), kFree, {}, EffectRegistry::builtin());
  print("liquid_bridge", d);
  EXPECT_EQ(d.ranking[0].effect, "liquid_bridge");
  EXPECT_EQ(d.verdict, "missing_effect");
}

TEST(Diagnose, NoHiddenEffectGivesNoneMissing) {
  A ev;
  const auto d = diagnose(ev, measure(kTruthBase, kTimeDesign, 14), kFree, {}, EffectRegistry::builtin());
  print("none", d);
  EXPECT_EQ(d.verdict, "none_missing");
  EXPECT_FALSE(d.effect);
  EXPECT_LE(d.chi2, d.chi2_threshold);
}

TEST(Diagnose, OnePreshearLevelTiesPullOffWithLiquidBridgeAndProposesTheSeparatingTest) {
  A ev;
  const ParameterSet truth = with(kTruthBase, A::kPullOff, -6e-4);
  auto design = locus_design({0.0, 0.5, 1.0}, {4000.0}, {0.1, 0.2, 0.4, 0.8});
  auto pts = measure(truth, design, 15);
  auto d = diagnose(ev, pts, kFree, {}, EffectRegistry::builtin());
  print("tie round 0", d);
  ASSERT_EQ(d.verdict, "ambiguous");
  ASSERT_EQ(d.ties.size(), 1u);
  const auto& te = d.ties[0].effects;
  EXPECT_NE(std::find(te.begin(), te.end(), "pull_off"), te.end());
  EXPECT_NE(std::find(te.begin(), te.end(), "liquid_bridge"), te.end());
  EXPECT_GT(d.ties[0].similarity, 0.99);
  ASSERT_FALSE(d.next_tests.empty());
  EXPECT_FALSE(d.next_tests[0].separates.empty());
  // run the proposed tests (on the stand-in) until the effect is named
  for (int round = 1; round <= 3 && d.verdict == "ambiguous"; ++round) {
    ASSERT_FALSE(d.next_tests.empty());
    const auto extra = measure(truth, d.next_tests[0].conditions, 100 + round);
    pts.insert(pts.end(), extra.begin(), extra.end());
    d = diagnose(ev, pts, kFree, {}, EffectRegistry::builtin());
    print(("tie round " + std::to_string(round)).c_str(), d);
  }
  EXPECT_EQ(d.verdict, "missing_effect");
  ASSERT_TRUE(d.effect);
  EXPECT_EQ(*d.effect, "pull_off");
}

TEST(Diagnose, SeparableDesignGivesNoTie) {
  A ev;
  const auto design = locus_design({0.0}, {4000.0, 8000.0}, {0.1, 0.2, 0.4, 0.8}, {std::nullopt, 4.0, 6.0});
  const auto d = diagnose(ev, measure(with(kTruthBase, A::kPullOff, -6e-4), design, 16), kFree, {}, EffectRegistry::builtin());
  print("separable", d);
  EXPECT_TRUE(d.ties.empty());
  EXPECT_EQ(d.verdict, "missing_effect");
  ASSERT_TRUE(d.effect);
  EXPECT_EQ(*d.effect, "pull_off");
}

// A proposed next test is written as a plan file that replay/synth read back to the same conditions.
TEST(Diagnose, NextTestConditionsRoundTripThroughAPlanFile) {
  std::vector<TestCondition> cond;
  for (double t : {0.0, 1.0})
    for (double sh : {1600.0, 3200.0, 6400.0}) {
      TestCondition c;
      c.sigma_pre_Pa = 8000;
      c.sigma_sh_Pa = sh;
      c.consolidation_time_h = t;
      c.storage_stress_Pa = 4305.5;
      c.moisture_wt_pct = 3;
      cond.push_back(c);
    }
  const auto text = plan_text(cond, "next_test_1");
  ASSERT_TRUE(text.has_value());
  const auto path = rstdem::test::scratch_path("next_test.ini");
  std::ofstream(path) << *text;
  const auto plan = read_plan(path);
  ASSERT_EQ(plan.conditions.size(), cond.size()) << *text;
  std::multiset<std::string> want, got;
  for (const auto& c : cond) want.insert(c.label());
  for (const auto& c : plan.conditions) {
    TestCondition x;
    x.sigma_pre_Pa = c.sigma_pre_Pa;
    x.sigma_sh_Pa = c.sigma_sh_Pa;
    x.consolidation_time_h = c.consolidation_time_h;
    x.moisture_wt_pct = c.moisture_wt_pct;
    got.insert(x.label());
    if (c.consolidation_time_h > 0) {
      EXPECT_EQ(c.consolidation_stress_Pa, 4305.5);
    }
  }
  EXPECT_EQ(want, got) << *text;
  std::filesystem::remove(path);
  // not a product (a sigma_sh missing on one locus): no plan rather than a wrong one
  cond.pop_back();
  EXPECT_FALSE(plan_text(cond, "x").has_value());
}

TEST(Diagnose, UserRegisteredEffectIsTestedAutomatically) {
  A ev;
  EffectRegistry r;
  r.add(EffectRegistry::builtin().at("pull_off"));
  r.add({"creep_bonds", "creep bonds", {{A::kAgeingGain, "-", 0, 1, 0, 0.1, false}}, "user effect", "grows with storage time",
         {ConditionVariable::consolidation_time}, true});
  const auto d = diagnose(ev, measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeMoistureDesign, 17), kFree, {}, r);
  ASSERT_EQ(d.ranking.size(), 2u);
  EXPECT_EQ(d.ranking[0].effect, "creep_bonds");
  EXPECT_EQ(d.verdict, "missing_effect");
}

namespace {
// summary.json per docs/results-format.md from synthetic points (shear_points only; groups are optional there)
std::string write_summary(const std::vector<MeasuredPoint>& pts, const std::string& name) {
  nlohmann::json sp = nlohmann::json::array();
  for (const auto& p : pts)
    sp.push_back({{"consolidation_time_h", p.condition.consolidation_time_h}, {"sigma_pre_Pa", p.condition.sigma_pre_Pa},
                  {"sigma_sh_Pa", p.condition.sigma_sh_Pa}, {"n", p.n},
                  {"consolidation_stress_Pa", p.condition.consolidation_time_h > 0 ? nlohmann::json(p.condition.storage_stress_Pa) : nlohmann::json(nullptr)},
                  {"moisture_wt_pct", p.condition.moisture_wt_pct ? nlohmann::json(*p.condition.moisture_wt_pct) : nlohmann::json(nullptr)},
                  {"tau_sh_Pa", {{"mean", p.mean_Pa}, {"std", *p.std_Pa}, {"n", p.n},
                                 {"ci80", {p.ci80_Pa->low, p.ci80_Pa->high}}, {"ci95", {p.ci95_Pa->low, p.ci95_Pa->high}}}}});
  const auto dir = rstdem::test::scratch_path("diag_" + name);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "summary.json") << nlohmann::json{{"tool", "test"}, {"shear_points", sp}, {"groups", nlohmann::json::array()}}.dump();
  return dir.string();
}
}  // namespace

TEST(DiagnoseCli, AnalyticModelWritesDiagnosisAndCalibrationJson) {
  const auto dir = write_summary(measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeMoistureDesign, 11), "cli");
  {
    std::ofstream m(dir + "/model.json");
    m << R"({"parameters": {}, "free": [{"name": "material.static_friction", "unit": "-", "lower": 0.1, "upper": 1.0},
                                       {"name": "material.surface_energy_J_m2", "unit": "J/m2", "lower": 0.5, "upper": 30}]})";
  }
  const std::string bin = RSTDEM_BINARY;
  ASSERT_EQ(std::system((bin + " diagnose --calibrator gp --measured " + dir + " --model analytic:" + dir + "/model.json --out " + dir + "/diag > /dev/null").c_str()), 0);
  nlohmann::json d;
  std::ifstream(dir + "/diag/diagnosis.json") >> d;
  EXPECT_EQ(d["verdict"], "missing_effect");
  EXPECT_EQ(d["effect"], "ageing");
  EXPECT_NE(d["evaluator"].get<std::string>().find("analytic stand-in"), std::string::npos);
  // the thesis' per-time and grid methods on the thesis' design (one sample per time)
  const auto thesis = write_summary(measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeDesign, 11), "cli_thesis");
  std::filesystem::copy_file(dir + "/model.json", thesis + "/model.json");
  ASSERT_EQ(std::system((bin + " calibrate --method gp --per-time --measured " + thesis + " --model analytic:" + dir +
                         "/model.json --out " + dir + "/cal > /dev/null").c_str()), 0);
  nlohmann::json c;
  std::ifstream(dir + "/cal/calibration.json") >> c;
  EXPECT_EQ(c["per_time"].size(), 3u);
  EXPECT_GT(c["per_time"][2]["parameters"][1]["value"].get<double>(), c["per_time"][0]["parameters"][1]["value"].get<double>());
  ASSERT_EQ(std::system((bin + " calibrate --method grid --measured " + thesis + " --model analytic:" + dir +
                         "/model.json --kpi-sigma-sh 1600,3200 --y-levels 2,4,6,8,10,14,18,22 --out " + dir + "/grid > /dev/null").c_str()), 0);
  nlohmann::json g;
  std::ifstream(dir + "/grid/contour.json") >> g;
  EXPECT_EQ(g["by_time"].size(), 3u);
  EXPECT_EQ(g["kpi"]["1600"].size(), 8u);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(thesis);
}

namespace {
// The stand-in with a packing scatter: every value is multiplied by 1 + s z, z a standard normal drawn from a hash
// of the parameter set (simulation.seed included) and the condition, so that, as in the DEM, any change of a
// parameter or of the seed redraws the packing.
class PackingStandIn : public A {
 public:
  static constexpr double kScatter = 0.06;
 protected:
  Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& c) override {
    ParameterSet q = p;
    q.erase("simulation.seed");
    Evaluation e = A::do_evaluate(q, c);
    std::uint64_t h = 1469598103934665603ull;
    for (const auto& [k, v] : p) {
      for (char ch : k) h = (h ^ std::uint64_t(std::uint8_t(ch))) * 1099511628211ull;
      std::uint64_t bits;
      std::memcpy(&bits, &v, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
    }
    for (std::size_t i = 0; i < e.tau_sh_Pa.size(); ++i) {
      std::mt19937_64 rng(h + 7919 * i);
      e.tau_sh_Pa[i] *= 1.0 + kScatter * std::normal_distribution<double>(0.0, 1.0)(rng);
    }
    return e;
  }
};
}  // namespace

// Held-out packings (DiagnoseOptions::held_out_seed, held_out_seeds): on a model with packing scatter the best fits
// with and without each change are evaluated again on K seeds no fit used, tau averaged over them, and the changes
// credited there. With 4 seeds the hidden ageing is still named, every refit is held out, and each held-out chi2
// costs 4 evaluations (3 more per refit and for the baseline than with 1 seed).
TEST(Diagnose, HeldOutPackingsAveragedOverSeveralSeedsCreditTheHiddenAgeing) {
  auto pts = measure(with(kTruthBase, A::kAgeingGain, 0.15), kTimeMoistureDesign, 11);
  for (auto& p : pts) p.model_std_Pa = PackingStandIn::kScatter * std::abs(p.mean_Pa);
  auto run = [&](int seeds) {
    PackingStandIn ev;
    DiagnoseOptions opt;
    opt.use_gp = true;
    opt.gp.max_evaluations = 14;  // the DEM budget: seconds, not minutes, of GP fits
    opt.max_changes = 1;
    opt.propose_next_tests = false;
    opt.held_out_seed = 1000;
    opt.held_out_seeds = seeds;
    auto d = diagnose(ev, pts, kFree, {}, EffectRegistry::builtin(), opt);
    return std::make_pair(d, ev.n_calls());
  };
  const auto [one, calls1] = run(1);
  const auto [four, calls4] = run(4);
  print("ageing, packing stand-in, 4 held-out seeds", four);
  EXPECT_EQ(four.verdict, "missing_effect");
  ASSERT_TRUE(four.effect);
  EXPECT_EQ(*four.effect, "ageing");
  std::size_t refitted = 0;
  for (const auto& c : four.ranking)
    if (c.refitted) {
      ++refitted;
      EXPECT_TRUE(c.held_out) << c.effect;
    }
  ASSERT_GT(refitted, 0u);
  EXPECT_EQ(calls4 - calls1, 3 * (refitted + 1)) << "3 more held-out seeds for each refit and for the baseline";
  bool said = false;
  for (const auto& r : four.reasons) said = said || r.find("mean of packing seeds 1000-1003") != std::string::npos;
  EXPECT_TRUE(said);
}
