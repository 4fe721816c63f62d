#pragma once
// The DEM replay of the shear cell as a ModelEvaluator (docs/calibration.md, "The DEM model"): compare, calibrate,
// diagnose and synth run against it exactly as against the analytic stand-in.
//
//   DemEvaluatorOptions o;
//   o.config_path = "data/configs/fast.ini";
//   o.work_dir = "out/calib/dem-runs";          // one folder per (parameter set, replay group): cached, resumable
//   DemReplayEvaluator ev(o);
//   auto tau = ev.evaluate({{"material.static_friction", 0.3}}, conditions);
//
// Parameters are DEM config keys ([material], [contact], [consolidation] ...), given as `--section.key VALUE`
// overrides to the replay: any key the scenario config knows can be calibrated, and an effect registered with
// its config keys is picked up without code here. An effect that is on applies the settings it declares it needs
// (EffectDeclaration::requires_when_on: material.rolling_friction > 0 selects contact.rolling_model = type_c,
// ageing selects consolidation.method = during) unless the user set them, and a test condition's moisture sets
// contact.liquid_bridge.moisture_wt_pct for its replay group.
#include <atomic>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "rstdem/pipeline/diagnose/effects.hpp"
#include "rstdem/pipeline/model/evaluator.hpp"
#include "rstdem/pipeline/replay/replay.hpp"

namespace rstdem::pipeline {

struct DemEvaluatorOptions {
  std::string config_path;                 ///< scenario config (data/configs/*.ini)
  std::vector<std::string> overrides;      ///< `--section.key VALUE` pairs applied to every run
  std::filesystem::path work_dir;          ///< required: work_dir/<run id>/ holds each replay (checkpoints, resume)
  /// Cores for the replay groups (0 = available_cores(), common/cores.hpp): groups run concurrently when they fill whole waves, else
  /// one at a time with the engine's threads on every core (same results either way).
  unsigned jobs = 0;
  bool progress = true;                    ///< one line per finished replay on stderr
  const std::atomic<bool>* interrupt = nullptr;
  /// Secant step of sensitivities in the unit box (ModelEvaluator::jacobian_step): large, because the replay is
  /// chaotic at packing scale (measured: mu 0.24 -> 0.2401 moves tau_sh by up to 13 % in fast.ini).
  double jacobian_step = 0.25;
  /// The engine of the runs: rstdem's own, or LIGGGHTS on an exported deck per run (`--model liggghts:`,
  /// pipeline/liggghts/deck.hpp) with this many MPI ranks.
  bool liggghts = false;
  int liggghts_ranks = 1;
  /// Adaptive preshear: a replay group whose preshear did not reach steady state within the config's travel
  /// limit (`procedure.preshear_max_displacement_m`) is replayed once more with the limit times this factor (the
  /// same trajectory continued: the stage ends on travel, so the rerun repeats the first run bit for bit up to
  /// the old limit). A group that still does not settle is excluded from fits (Evaluation::excluded, with the
  /// travel in the reason). 1 = no rerun.
  /// A replay still unsettled after the rerun (or with factor 1) is used in the fits, counted in
  /// runs_preshear_not_steady() and warned about, instead of excluded: for a cell whose tau fluctuates more than
  /// the steady-state criterion allows at any travel (a few hundred grains at high friction), where a rerun
  /// costs its travel again without settling (docs/calibration.md, "Settled beds").
  bool keep_unsettled = false;
  double settle_travel_factor = 3.0;
};

class DemReplayEvaluator : public ModelEvaluator {
 public:
  explicit DemReplayEvaluator(DemEvaluatorOptions options);
  std::string description() const override;
  /// The config's values (after the overrides) of the default free parameters and of every key of the effect
  /// table (dem/effect.hpp).
  ParameterSet defaults() const override;
  double jacobian_step() const override { return opt_.jacobian_step; }

  /// The built-in registry without the effects whose keys this build's scenario config does not know (each left
  /// out with a line on stderr).
  EffectRegistry registry() const;
  /// Default free parameters of the current model: sliding friction and surface energy (real scale).
  static ParameterSpace default_free();

  /// The `--key value` overrides of one replay group (base overrides, then the parameter set, then the
  /// condition's moisture and the model switches described in the file comment).
  std::vector<std::string> overrides_for(const ParameterSet& full, const TestCondition& group) const;
  /// Relative packing scatter of the model: tau_sh over `seeds` seeds (simulation.seed 1..seeds, each a full
  /// replay) at `p`, pooled over the conditions as sqrt(mean((s_i / mean_i)^2)). Counts as seeds evaluations.
  double relative_seed_scatter(const ParameterSet& p, const std::vector<TestCondition>& conditions, int seeds);

  /// The replayed points (curve, reduction, diagnostics) of `p` (over the defaults) at the conditions, in
  /// condition order; the same runs and cache as evaluate(), which also counts them. Used by `rstdem synth`.
  std::vector<ReplayPoint> replay_points(const ParameterSet& p, const std::vector<TestCondition>& conditions);

  std::size_t particles() const { return particles_; }
  const std::string& config_path() const { return opt_.config_path; }
  /// Distinct replay runs (cache ids) used so far; those replayed with the longer travel limit (adaptive
  /// preshear); and those whose preshear did not reach steady state even then: their tau_sh is the strength of an
  /// unsettled bed (e.g. tiny.ini at surface energies of ~3 J/m2, where neighbouring parameter sets gave tau_sh
  /// differing by 2x), so their evaluations are excluded from fits.
  std::size_t distinct_runs() const { return run_ids_.size(); }
  std::size_t runs_preshear_rerun() const { return rerun_ids_.size(); }
  std::size_t runs_preshear_not_steady() const { return unsteady_ids_.size(); }
  /// The preshear travel limit of the config (after the overrides) [m].
  double preshear_travel_limit_m() const { return travel_limit_m_; }
  double settle_travel_factor() const { return opt_.settle_travel_factor; }
  bool keeps_unsettled() const { return opt_.keep_unsettled; }
  /// Distinct runs in which the lid servo did not hold a target normal stress within the procedure's tolerance
  /// where tau is read (the replay's warnings): their tau belongs to another normal stress.
  std::size_t runs_stress_off_target() const { return off_target_ids_.size(); }
  /// Distinct runs with a point whose shear reached no peak within its travel: its tau_sh is the largest smoothed
  /// tau of the shear step (ReplayPoint::max_shear_tau_Pa), a lower bound of the model's strength.
  std::size_t runs_without_peak() const { return no_peak_ids_.size(); }

 protected:
  Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) override;

 private:
  /// The points of every condition; `excluded` (when given) gets per condition the reason it must not be fitted.
  std::vector<ReplayPoint> run(const ParameterSet& full, const std::vector<TestCondition>& conditions,
                               std::vector<std::string>* excluded = nullptr);
  struct Group;  ///< one replay group of an evaluation (dem_evaluator.cpp)
  std::vector<Group> make_groups_(const ParameterSet& full, const std::vector<TestCondition>& conditions,
                                  const std::string& config_hash) const;
  void assign_dir_(Group& g, const std::string& config_hash) const;
  void run_group_(Group& g, bool rerun, int threads, std::mutex& log_mutex);
  /// Runs groups[which[*]] concurrently (opt_.jobs), then rethrows the first failure.
  void run_groups_(std::vector<Group>& groups, const std::vector<std::size_t>& which, bool rerun);
  DemEvaluatorOptions opt_;
  ParameterSet defaults_;
  std::map<std::string, std::string> config_text_;
  std::vector<std::string> config_files_;  ///< the config and the files it is based_on  ///< config values of the keys effects require when on
  std::size_t particles_ = 0;
  double travel_limit_m_ = 0.0;
  int config_threads_ = 1;  ///< simulation.threads of the config (after the overrides)
  std::string config_method_ = "after";  ///< consolidation.method of the config (after the overrides)
  std::set<std::string> run_ids_, rerun_ids_, unsteady_ids_, off_target_ids_, no_peak_ids_;
};

}  // namespace rstdem::pipeline
