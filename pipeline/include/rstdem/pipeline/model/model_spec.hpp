#pragma once
// The model a fit runs against (calibrate, diagnose, synth, run; the --model option, cli/model_options.hpp): the
// analytic stand-in or the DEM replay.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/compare/compare.hpp"
#include "rstdem/pipeline/model/dem_evaluator.hpp"
#include "rstdem/pipeline/diagnose/effects.hpp"
#include "rstdem/pipeline/model/evaluator.hpp"

namespace rstdem::pipeline {

/// What --model, --free, --budget, ... said (cli/model_options.hpp).
struct ModelArgs {
  std::string model;
  std::vector<std::string> free;
  unsigned jobs = 0;
  int model_seeds = -1;     // -1: model default (DEM 3, analytic 0)
  int budget = 0;           // 0: model default GP budget
  bool force_lm = false;    // allow least squares through the DEM (refused by default: require_smooth_model)
  int liggghts_ranks = 1;   // --model liggghts:...: MPI ranks per LIGGGHTS run
  double settle_travel_factor = 3.0;  // DEM: adaptive preshear (DemEvaluatorOptions::settle_travel_factor)
  bool keep_unsettled = false;        // DEM: DemEvaluatorOptions::keep_unsettled
  std::filesystem::path cache_dir;    // DEM run cache shared by stages (empty: RSTDEM_DEM_CACHE, else out/dem-runs)
};

struct ModelSpec {
  std::unique_ptr<ModelEvaluator> ev;
  DemReplayEvaluator* dem = nullptr;   // non-null for the DEM replay
  ParameterSet params;                 // base values over the evaluator defaults (analytic file "parameters")
  ParameterSpace free;
  EffectRegistry registry;             // in the model's keys
  std::string label;
  int model_seeds = 0;
  std::size_t gp_budget = 40;
  bool force_lm = false;               // --force-lm: least squares through the DEM allowed
};

/// Least squares (LM) on finite differences needs a smooth response; a DEM replay's response is chaotic at the
/// packing scale (a 1e-4 change of friction moved tau_sh by 13 % in fast.ini, docs/calibration.md), so LM through
/// the DEM is refused unless --force-lm. `what` names the option, e.g. "--method lm".
void require_smooth_model(const ModelSpec& spec, const std::string& what);

/// `out` hosts the DEM run cache (out/dem-runs) unless a.cache_dir or RSTDEM_DEM_CACHE names a shared one.
ModelSpec load_model(const ModelArgs& a, const std::vector<std::string>& overrides, const std::filesystem::path& out);

/// DEM: estimates the model's relative packing scatter over `spec.model_seeds` seeds at the base parameters and
/// sets model_std_Pa = scatter x mean on every point (no-op for the analytic model or seeds < 2). Returns it.
double apply_model_scatter(ModelSpec& spec, std::vector<MeasuredPoint>& pts);

/// DEM run health for calibration.json / diagnosis.json ("dem_runs": distinct replays, reruns with the longer
/// preshear travel, still unsettled ones, stress stages off target, replays without a peak), with a warning on
/// stderr for the unsettled and off-target ones. No-op for the analytic model.
void add_dem_runs(const ModelSpec& m, nlohmann::json& j);

}  // namespace rstdem::pipeline
