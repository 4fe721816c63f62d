// GP-surrogate calibration vs the thesis grid on the analytic stand-in: accuracy and DEM-equivalent runs.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "rstdem/pipeline/model/analytic_evaluator.hpp"
#include "rstdem/pipeline/calibrate/calibrate.hpp"
#include "rstdem/pipeline/calibrate/design.hpp"

using namespace rstdem::pipeline;
using A = AnalyticCellEvaluator;

namespace {
const ParameterSpace kSpace({{A::kMu, "-", 0.1, 1.0, false}, {A::kGamma, "J/m2", 2.0, 10.0, false}});
std::vector<TestCondition> design() { return locus_design({0.0}, {4000.0}, {0.2, 0.4, 0.8}); }
// noise-free means with a 100 Pa replicate std (n = 3): the optimum is the truth
std::vector<MeasuredPoint> exact_points(ModelEvaluator& ev, const ParameterSet& truth) {
  auto pts = synthesize_measurements(ev, truth, design(), 0.0, 1, 1);
  for (auto& p : pts) {
    p.std_Pa = 100.0;
    p.n = 3;
  }
  return pts;
}
}  // namespace

TEST(GpCalibration, RecoversKnownParametersWithFewerRunsThanTheGrid) {
  A ev;
  const auto pts = exact_points(ev, {{A::kMu, 0.70}, {A::kGamma, 7.0}});
  ev.reset_counters();
  const auto r = calibrate_gp(ev, pts, kSpace, {{A::kMu, 0.3}, {A::kGamma, 4.0}});
  std::cout << "[gp] mu=" << r.params.at(A::kMu) << " gamma=" << r.params.at(A::kGamma) << " DEM-equivalent runs "
            << r.n_dem_runs << " (grid: 30 + 27 sensitivity), nrmse " << r.nrmse_before << " -> " << r.nrmse_after
            << ", collinearity index " << r.collinearity_index << ", corr " << r.correlation(0, 1) << "\n";
  RecordProperty("gp_dem_runs", int(r.n_dem_runs));
  EXPECT_NEAR(r.params.at(A::kMu), 0.70, 0.02);   // stated tolerance: 2 % of the mu range... 0.02
  EXPECT_NEAR(r.params.at(A::kGamma), 7.0, 0.2);  // ... and 0.2 J/m2
  EXPECT_LT(r.n_dem_runs, 30u);
  EXPECT_EQ(r.n_dem_runs, ev.n_runs());
  EXPECT_LT(r.nrmse_after, 0.1 * r.nrmse_before);
  ASSERT_EQ(r.correlation.rows(), 2);
  EXPECT_NEAR(r.correlation(0, 1), r.correlation(1, 0), 1e-12);
  EXPECT_GE(r.collinearity_index, 1.0);
  const auto j = to_json(r);
  for (const char* k : {"effects", "parameters", "nrmse_before", "nrmse_after", "n_dem_runs", "method", "correlation", "collinearity_index"})
    EXPECT_TRUE(j.contains(k)) << k;
}

TEST(GpCalibration, NoisyDataAgreesWithDirectLeastSquaresWithinUncertainty) {
  A ev;
  const ParameterSet truth{{A::kMu, 0.55}, {A::kGamma, 5.0}};
  const auto pts = synthesize_measurements(ev, truth, locus_design({0.0}, {4000.0, 8000.0}, {0.2, 0.4, 0.8}), 100.0, 3, 42);
  ev.reset_counters();
  const auto gp = calibrate_gp(ev, with_pooled_std(pts), kSpace, {});
  const std::size_t gp_runs = ev.n_runs();
  ev.reset_counters();
  const auto ls = calibrate_least_squares(ev, with_pooled_std(pts), kSpace, {});
  std::cout << "[gp noisy] runs " << gp_runs << ", direct LM runs " << ev.n_runs() << "; mu " << gp.params.at(A::kMu)
            << " +- " << *gp.parameters[0].std << " (LM " << ls.params.at(A::kMu) << "), gamma " << gp.params.at(A::kGamma)
            << " +- " << *gp.parameters[1].std << " (LM " << ls.params.at(A::kGamma) << ")\n";
  for (std::size_t j = 0; j < 2; ++j) {
    EXPECT_LT(std::abs(gp.parameters[j].value - ls.parameters[j].value), 0.5 * *ls.parameters[j].std) << j;
    EXPECT_LT(std::abs(gp.parameters[j].value - truth.at(kSpace[j].name)), 3.0 * *gp.parameters[j].std) << j;
    EXPECT_NEAR(*gp.parameters[j].std, *ls.parameters[j].std, 0.3 * *ls.parameters[j].std) << j;
  }
}

// The surrogate's posterior (CalibratedParameter::posterior_*): on the smooth stand-in with replicate noise it agrees
// with the Laplace width (both are the curvature of the same chi2; the Laplace one is inflated by chi2/dof >= 1, the
// posterior one not) and its mean holds the truth within a few of its widths.
TEST(GpCalibration, SurrogatePosteriorStdAgreesWithTheLaplaceWidthOnASmoothModel) {
  A ev;
  const ParameterSet truth{{A::kMu, 0.55}, {A::kGamma, 5.0}};
  const auto pts = synthesize_measurements(ev, truth, locus_design({0.0}, {4000.0, 8000.0}, {0.2, 0.4, 0.8}), 100.0, 3, 42);
  const auto gp = calibrate_gp(ev, with_pooled_std(pts), kSpace, {});
  for (std::size_t j = 0; j < 2; ++j) {
    const auto& q = gp.parameters[j];
    ASSERT_TRUE(q.posterior_std && q.posterior_mean && q.std) << q.name;
    std::cout << "[posterior] " << q.name << " " << *q.posterior_mean << " +- " << *q.posterior_std << " (Laplace "
              << q.value << " +- " << *q.std << ")\n";
    EXPECT_GT(*q.posterior_std, *q.std / 4) << q.name;
    EXPECT_LT(*q.posterior_std, *q.std * 4) << q.name;
    EXPECT_LT(std::abs(*q.posterior_mean - truth.at(q.name)), 4 * *q.posterior_std) << q.name;
  }
  EXPECT_GT(gp.extra.at("posterior_effective_samples").get<double>(), 20.0);
  EXPECT_TRUE(to_json(gp)["parameters"][0].contains("posterior_std"));
}

namespace {
// The stand-in with an "unsettled" corner: above a surface energy of 8 J/m2 it flags every value as excluded and
// returns half the strength (the strength of an unsettled bed is not the model's).
class UnsettledCorner : public A {
 protected:
  Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) override {
    Evaluation e = A::do_evaluate(p, conditions);
    if (p.at(A::kGamma) <= 8.0) return e;
    for (auto& t : e.tau_sh_Pa) t *= 0.5;
    e.excluded.assign(conditions.size(), "preshear not steady within 0.03 m travel (test)");
    return e;
  }
};
}  // namespace

// An evaluation the model flags (Evaluation::excluded) stays out of the surrogate and the samples, is listed with
// its reason in details.excluded_evaluations, and the fit still finds the truth from the usable ones.
TEST(GpCalibration, ExcludedEvaluationsStayOutOfTheSurrogateAndAreListedWithTheirReason) {
  UnsettledCorner ev;
  const auto pts = exact_points(ev, {{A::kMu, 0.70}, {A::kGamma, 7.0}});
  const auto r = calibrate_gp(ev, pts, kSpace, {{A::kMu, 0.3}, {A::kGamma, 4.0}});
  const auto& ex = r.extra.at("excluded_evaluations");
  ASSERT_FALSE(ex.empty()) << "the initial design reaches gamma > 8";
  for (const auto& h : ex) {
    EXPECT_GT(h.at(A::kGamma).get<double>(), 8.0);
    EXPECT_NE(h.at("excluded").get<std::string>().find("not steady"), std::string::npos);
  }
  for (const auto& s : r.samples) EXPECT_LE(s.params.at(A::kGamma), 8.0) << "an excluded evaluation became a sample";
  std::size_t flagged_in_history = 0;
  for (const auto& h : r.extra.at("history")) flagged_in_history += h.contains("excluded");
  EXPECT_EQ(flagged_in_history, ex.size());
  EXPECT_NEAR(r.params.at(A::kMu), 0.70, 0.03);
  EXPECT_NEAR(r.params.at(A::kGamma), 7.0, 0.3);
  EXPECT_TRUE(to_json(r)["details"].contains("excluded_evaluations"));
}

// Exclusions that leave the initial design too thin for a surrogate (a one-parameter design of 3 points, 2 of them
// where the bed does not settle) do not stop the fit: the space-filling sequence goes on until enough
// evaluations are usable, and the fit finds the truth in the settled part of the range.
TEST(GpCalibration, ExclusionsThatThinTheInitialDesignAreToppedUpFromTheSequence) {
  class UnsettledAboveMu : public A {
   protected:
    Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) override {
      Evaluation e = A::do_evaluate(p, conditions);
      if (p.at(A::kMu) <= 0.35) return e;
      e.excluded.assign(conditions.size(), "preshear not steady within 0.09 m travel (test)");
      return e;
    }
  } ev;
  const ParameterSpace mu_only({{A::kMu, "-", 0.1, 1.0, false}});
  const auto pts = exact_points(ev, {{A::kMu, 0.25}, {A::kGamma, 5.0}});
  GpCalibrationOptions o;
  o.max_evaluations = 14;
  const auto r = calibrate_gp(ev, pts, mu_only, {{A::kMu, 0.3}, {A::kGamma, 5.0}}, o);
  std::size_t initial = 0, excluded_initial = 0, topped_up = 0;
  for (const auto& h : r.extra.at("history")) {
    const std::string step = h.at("step").get<std::string>();
    if (step == "initial") ++initial, excluded_initial += h.contains("excluded");
    if (step == "initial (after exclusions)") topped_up += !h.contains("excluded");
  }
  EXPECT_EQ(initial, 3u);
  EXPECT_EQ(excluded_initial, 2u) << "the design this test is built on: mu 0.55 and 0.775 unsettled, 0.325 settled";
  EXPECT_GE(topped_up, 1u);
  EXPECT_NEAR(r.params.at(A::kMu), 0.25, 0.02);
  for (const auto& s : r.samples) EXPECT_LE(s.params.at(A::kMu), 0.35);
}

// A missing value (no tau_sh) with its reason: evaluate() throws naming the reason; evaluate_full() returns it.
TEST(ModelEvaluator, AMissingExcludedValueThrowsWithItsReasonFromEvaluate) {
  class NoValue : public A {
   protected:
    Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& c) override {
      Evaluation e = A::do_evaluate(p, c);
      e.tau_sh_Pa.back() = std::nan("");
      e.excluded.assign(c.size(), "");
      e.excluded.back() = "no tau_sh for the last point (no peak)";
      return e;
    }
  } ev;
  const auto full = ev.evaluate_full({}, design());
  EXPECT_EQ(full.exclusion(), "no tau_sh for the last point (no peak)");
  try {
    ev.evaluate({}, design());
    FAIL() << "evaluate() returned a missing value";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no peak"), std::string::npos) << e.what();
  }
}
