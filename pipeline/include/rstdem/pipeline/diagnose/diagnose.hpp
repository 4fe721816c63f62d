#pragma once
// Model-discrepancy diagnosis: which registered physical effect does the misfit point to, and is an effect of the
// model too strong? (calibration-and-diagnosis.md section 3; docs/calibration.md "Diagnose").
//  1. calibrate the free parameters (weighted least squares, the model's packing scatter in the weights);
//  2. screen: each candidate's secant signature at its on-value, projected orthogonal to the free parameters
//     (Plumlee 2017): a candidate that does not change the model's response, or whose change the free
//     parameters absorb entirely, is not refitted;
//  3. refit every other candidate with its amplitude free over its registry range (its shape parameters too where
//     the design constrains them), and every effect already in the model with its amplitude free towards off
//     ("weaker"); the signature is then measured at the refitted amplitude, with its chi2 against the scatter;
//  4. rank by the evidence after refit, Delta BIC = chi2(before) - chi2(after) - k ln n (Gaussian likelihood,
//     measurement and model scatter in the weights; Kass & Raftery 1995);
//  5. verdict: none_missing if chi2 <= chi2 quantile(level, n - p); else the best change if its Delta BIC exceeds
//     the margin and no other change is within tie_delta_bic of it or, when the best refit fits within the
//     scatter, fits within the scatter too (missing_effect, or effect_too_strong for a weaker included effect); ambiguous for a tie (next tests proposed); unexplained otherwise, with the reasons
//     and the test that would best reveal an effect. Up to max_changes changes are accepted, one after the other.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "rstdem/pipeline/calibrate/calibrate.hpp"
#include "rstdem/pipeline/calibrate/refit.hpp"
#include "rstdem/pipeline/diagnose/effects.hpp"
#include "rstdem/pipeline/measured/summary.hpp"
#include "rstdem/pipeline/model/evaluator.hpp"

namespace rstdem::pipeline {

struct DiagnoseOptions {
  double chi2_level = 0.95;           // none_missing when chi2 <= this quantile of chi2(n - p)
  double bic_margin = 2.0;            // a change must lower BIC by more than this (Kass & Raftery 1995: "positive")
  double tie_delta_bic = 2.0;         // changes whose Delta BIC is within this of the best are not separable
  double resolve_delta_rss = 6.0;     // expected chi2 separation at which a proposed test resolves a pair
  double detectable_chi2 = 4.0;       // a signature with chi2 below this is undetectable on the design
  bool pooled_std = true;             // weight with the pooled replicate std (see with_pooled_std)
  bool propose_next_tests = true;     // for ties and for an unexplained misfit
  bool test_included = true;          // also refit the effects of the model towards off ("weaker")
  std::size_t max_changes = 2;        // changes accepted one after the other (each must pass the margin)
  std::vector<double> moisture_levels_wt_pct = {0.0, 4.0, 6.0};  // proposed when a candidate responds to moisture
  int refit_starts = 2;
  /// On a model with packing scatter (the DEM), evaluate the best fits with and without each change again on this
  /// packing seed, which no fit uses, and compare them there (against the winner's curse of comparing best draws);
  /// 0 = off, the default: one held-out packing is a single draw of the scatter, and on the tiny cell it moved the
  /// baseline chi2 from 54 to 130 and split a tie of two refits that each fit within the scatter (docs/calibration.md).
  int held_out_seed = 0;
  /// Held-out packings per side: seeds held_out_seed .. held_out_seed + held_out_seeds - 1, the model's tau the mean
  /// over them (its scatter falls as 1/sqrt(K)), so that one unlucky packing does not decide.
  int held_out_seeds = 1;
  /// Calibrate and refit with the GP surrogate (calibrate_gp) instead of LM through the evaluator: tens instead of
  /// thousands of runs, the setting for the DEM replay.
  bool use_gp = false;
  GpCalibrationOptions gp;
};

struct CandidateResult {
  std::string effect;
  std::string direction = "missing";  // "missing" (switched on) | "weaker" (an included effect freed towards off)
  // screen: secant signature at the on-value (missing) or of switching off (weaker)
  double explained_fraction = 0;      // 1 - ||r_perp - c s_perp||^2 / ||r_perp||^2
  double coefficient = 0;             // c in units of the screening signature
  double signature_norm = 0;          // ||s|| (weighted)
  double orthogonal_norm = 0;         // ||s_perp||: what survives the free parameters
  bool screened_out = false;          // no response on this design, or absorbed by the free parameters
  // refit
  bool refitted = false;
  double refit_value = 0;             // fitted primary parameter
  double refit_nrmse = 0;
  double refit_chi2 = 0;             // with held_out: on the held-out seed (what delta_bic uses)
  double refit_chi2_selected = 0;    // with held_out: the refit's best draw, which chose its parameters
  bool held_out = false;
  double delta_bic = 0;               // BIC(without) - BIC(with)
  std::size_t refit_parameters = 0;   // parameters the refit added
  /// ||s/se||^2 of the screening signature (at the on-value, or of switching off for weaker)
  double screen_signature_chi2 = 0;
  /// The signature at the refitted amplitude: model(refit) - model(refit with the change undone), weighted
  double signature_chi2 = 0;
  /// rms of that signature over rms of the model's packing scatter (infinite when the model has none)
  double signature_to_scatter = 0;
  /// max(screen_signature_chi2, signature_chi2) >= detectable_chi2: at its on-value or where the data put it, the
  /// effect changes the model by more than the scatter of measurement and model
  bool detectable = true;
  bool refit_at_off = false;          // the refit put the amplitude at (within 1 % of the range from) its off value
  std::vector<std::string> at_bounds;
  std::vector<HeldParameter> held;
  std::vector<std::string> compensations;
  std::vector<CalibratedParameter> parameters;  // the refit's parameters with their std
  ParameterSet refit_params;
  std::string sentence;
};

struct Tie {
  std::vector<std::string> effects;
  double similarity = 0;             // min |cos| between the refitted signatures of the members
  double delta_chi2 = 0;             // largest Delta BIC gap to the best member
};

struct NextTest {
  std::string kind;                  // "preshear" | "sigma_sh" | "storage_time" | "moisture" | "storage_stress"
  std::vector<TestCondition> conditions;
  std::vector<std::array<std::string, 2>> separates;  // tied pairs it resolves
  std::vector<std::string> reveals;  // (unexplained) candidates whose signature it would make detectable
  double score = 0;
  std::size_t n_dem_runs = 0;        // replay groups it needs
  std::string sentence;
};

/// A change diagnose accepted, in order, with the error after it.
struct AcceptedChange {
  std::string effect;
  std::string direction;
  double delta_bic = 0;
  double nrmse_after = 0;
  std::string sentence;
};

struct Diagnosis {
  std::string verdict;               // missing_effect | effect_too_strong | none_missing | unexplained | ambiguous
  std::optional<std::string> effect; // the first accepted change's effect
  std::vector<AcceptedChange> changes;  // every accepted change, in order
  std::vector<std::string> included; // effects on in the current model (tested as "weaker", not as candidates)
  std::vector<std::string> at_bounds; // free parameters fitted at a bound (not projected out)
  std::vector<std::string> reasons;  // why the verdict (numbers), one sentence each
  double chi2 = 0, chi2_threshold = 0, p_value = 1;
  std::size_t dof = 0;
  double r_perp_chi2 = 0;            // ||r_perp||^2
  double credited_chi2 = 0;          // the baseline chi2 the first round's changes are credited against (held out on the DEM)
  double nrmse_free = 0;             // after calibrating the free parameters only (compare definition)
  double nrmse_with_effect = 0;      // after the accepted changes, else = nrmse_free
  double noise_nrmse = 0;            // nrmse expected from noise alone: sqrt(mean(1/n_i)) (means of n_i replicates)
  double model_scatter_rel = 0;      // the model's packing scatter in the weights (relative to tau), 0 = none
  CalibrationResult calibration;     // the free-parameter fit
  std::vector<CandidateResult> ranking;  // by Delta BIC after refit, best first; screened-out ones last
  /// after an accepted change, the next round's refits over it (each candidate's Delta BIC relative to it)
  std::vector<std::vector<CandidateResult>> later_rounds;
  std::vector<std::vector<double>> similarity;  // |cos| between the screening s_perp, in ranking order
  std::vector<Tie> ties;
  std::vector<NextTest> next_tests;  // best first
  ParameterSet refit_params;         // after the accepted changes
  std::size_t n_dem_runs = 0;
};

Diagnosis diagnose(ModelEvaluator& ev, const std::vector<MeasuredPoint>& measured, const ParameterSpace& free,
                   const ParameterSet& base, const EffectRegistry& registry, const DiagnoseOptions& opt = {});
nlohmann::json to_json(const Diagnosis& d);

/// The conditions as a test plan file (data/README.md "Test plans") that `rstdem replay --test` / `rstdem synth
/// --test` read, when they form the plan's product (preshear x moisture x time x sigma_sh, one storage stress);
/// empty otherwise. diagnose writes one per proposed next test, so the proposal can be run or measured as is.
std::optional<std::string> plan_text(const std::vector<TestCondition>& conditions, const std::string& name);

}  // namespace rstdem::pipeline
