#pragma once
// --model for calibrate, diagnose, synth and run (private to the CLI): the analytic stand-in or the DEM replay.
//   --model analytic:FILE     FILE = {"parameters": {key: value}, "free": [{"name", "unit", "lower", "upper", "log_scale"}]}
//   --model dem:CONFIG        (or just CONFIG.ini) the DEM replay of the scenario config; `--section.key VALUE`
//                             overrides on the command line apply to every replay
//   --model liggghts:CONFIG_OR_DECK  the same runs in LIGGGHTS (an exported deck per run, --liggghts-ranks N)
//   --free KEY:LOWER:UPPER[:log]   free parameters (repeatable; default: the model's own default set)
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "rstdem/pipeline/compare/compare.hpp"
#include "rstdem/pipeline/model/dem_evaluator.hpp"
#include "rstdem/pipeline/diagnose/effects.hpp"
#include "rstdem/pipeline/model/evaluator.hpp"

namespace rstdem::pipeline::cli {

struct ModelArgs {
  std::string model;
  std::vector<std::string> free;
  unsigned jobs = 0;
  int model_seeds = -1;     // -1: model default (DEM 3, analytic 0)
  int budget = 0;           // 0: model default GP budget
  bool force_lm = false;    // allow least squares through the DEM (refused by default: require_smooth_model)
  int liggghts_ranks = 1;   // --model liggghts:...: MPI ranks per LIGGGHTS run
  double settle_travel_factor = 3.0;  // DEM: adaptive preshear (DemEvaluatorOptions::settle_travel_factor)
};

void add_model_options(boost::program_options::options_description& opts, ModelArgs& a);

struct ModelSpec {
  std::unique_ptr<ModelEvaluator> ev;
  DemReplayEvaluator* dem = nullptr;   // non-null for the DEM replay
  ParameterSet params;                 // base values over the evaluator defaults (analytic file "parameters")
  ParameterSpace free;
  EffectRegistry registry;             // in the model's keys
  std::string label;
  int model_seeds = 0;
  std::size_t gp_budget = 40;
};

/// Least squares (LM) on finite differences needs a smooth response; a DEM replay's response is chaotic at the
/// packing scale (a 1e-4 change of friction moved tau_sh by 13 % in fast.ini, docs/calibration.md), so LM through
/// the DEM is refused unless --force-lm. `what` names the option, e.g. "--method lm".
void require_smooth_model(const ModelSpec& spec, const ModelArgs& a, const std::string& what);

/// `out` hosts the DEM run cache (out/dem-runs) unless RSTDEM_DEM_CACHE names a shared one.
ModelSpec load_model(const ModelArgs& a, const std::vector<std::string>& overrides, const std::filesystem::path& out);

/// DEM: estimates the model's relative packing scatter over `spec.model_seeds` seeds at the base parameters and
/// sets model_std_Pa = scatter x mean on every point (no-op for the analytic model or seeds < 2). Returns it.
double apply_model_scatter(ModelSpec& spec, std::vector<MeasuredPoint>& pts);

}  // namespace rstdem::pipeline::cli
