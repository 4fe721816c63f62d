#pragma once
// The model-evaluator abstraction: a parameter set + a list of test conditions -> simulated shear stresses.
// Compare, calibrate and diagnose are written against ModelEvaluator only, so the DEM replay of the shear cell
// plugs in by deriving from it (docs/calibration.md, "Plugging in the DEM replay").
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace rstdem::pipeline {

/// One shear point of a ring shear test programme (Schulze procedure: preshear at sigma_pre, optional time
/// consolidation at storage_stress for consolidation_time_h, then shear to failure at sigma_sh).
struct TestCondition {
  double consolidation_time_h = 0.0;
  double sigma_pre_Pa = 4000.0;
  double sigma_sh_Pa = 0.0;
  /// Normal stress during time consolidation (the bench); Kalpoe (2024) consolidates at sigma_1 = 8611 Pa.
  double storage_stress_Pa = 8611.0;
  /// Moisture content of the sample (wt%); empty = ambient/unknown (the evaluator uses its own default).
  std::optional<double> moisture_wt_pct;
  /// The sample's name ("" = not given): keeps two samples' points apart in comparisons; a model that does not
  /// know samples gives both the same value (not part of label() or group_key()).
  std::string sample;

  /// Short, unique, human-readable label, e.g. "t0.5h_pre4000Pa_sh1600Pa" (+ "_w4wt%" when moisture is set).
  std::string label() const;
  /// The replay group this point belongs to (see ModelEvaluator::n_runs): everything except sigma_sh.
  std::string group_key() const;
};

/// A named model parameter (a canonical config key such as "material.static_friction").
struct ParameterSpec {
  std::string name;
  std::string unit;  // "-" for dimensionless
  double lower = 0.0;
  double upper = 1.0;
  bool log_scale = false;  // search/sample uniformly in log10 (surface energies, pull-off forces span decades)
};

/// Values by config key. Keys the evaluator does not receive take the evaluator's defaults.
using ParameterSet = std::map<std::string, double>;

/// An ordered list of free parameters with a map to/from the unit cube (log-scaled where flagged); optimisers,
/// surrogates and designs work in the unit cube so that parameters of very different scale are comparable.
class ParameterSpace {
 public:
  ParameterSpace() = default;
  explicit ParameterSpace(std::vector<ParameterSpec> specs);
  std::size_t size() const { return specs_.size(); }
  const ParameterSpec& operator[](std::size_t i) const { return specs_[i]; }
  const std::vector<ParameterSpec>& specs() const { return specs_; }
  std::size_t index(const std::string& name) const;  // throws if absent
  double to_unit(std::size_t i, double value) const;
  double from_unit(std::size_t i, double u) const;
  std::vector<double> to_unit(const ParameterSet& p) const;
  /// Writes the free parameters (from unit coordinates, clamped to [0,1]) over a copy of `base`.
  ParameterSet from_unit(const std::vector<double>& u, const ParameterSet& base = {}) const;
  void push_back(ParameterSpec s) { specs_.push_back(std::move(s)); }

 private:
  std::vector<ParameterSpec> specs_;
};

/// What one evaluation returns: tau_sh per condition, and tau_pre (steady-state preshear stress) per condition
/// when the evaluator provides it (empty otherwise). `excluded`, when not empty, has per condition the reason its
/// value must not be fitted ("" = usable): e.g. a DEM preshear that did not settle within the travel limit, whose
/// tau_sh is the strength of an unsettled bed. A fit leaves such an evaluation out and lists it with the reason.
struct Evaluation {
  std::vector<double> tau_sh_Pa;
  std::vector<double> tau_pre_Pa;
  std::vector<std::string> excluded;
  /// The first reason of `excluded`, "" when every value is usable.
  std::string exclusion() const {
    for (const auto& r : excluded)
      if (!r.empty()) return r;
    return {};
  }
};

/// A model of the shear cell. Derived classes implement do_evaluate(); evaluate() counts the cost.
///
/// Cost unit, n_runs(): one *DEM-equivalent run* = one replay of (parameter set, replay group), where a replay
/// group is a distinct (consolidation_time_h, sigma_pre_Pa, storage_stress_Pa, moisture) combination. The DEM
/// replay fills and preshears the cell to steady state (and ages it) once per group, checkpoints, and shears each
/// sigma_sh level from that checkpoint: the preshear + consolidation dominates the cost, so a whole yield locus
/// counts as one run. (Kalpoe 2024 counts every sigma_sh separately: multiply by the number of sigma_sh levels to
/// compare with her 30 simulations per stress.)
class ModelEvaluator {
 public:
  virtual ~ModelEvaluator() = default;
  /// tau_sh per condition. Throws std::runtime_error with the reason when a value is missing (an excluded
  /// condition without a value); an excluded value that exists is returned (evaluate_full() tells which).
  std::vector<double> evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions);
  Evaluation evaluate_full(const ParameterSet& p, const std::vector<TestCondition>& conditions);
  std::size_t n_runs() const { return n_runs_; }
  std::size_t n_calls() const { return n_calls_; }
  void reset_counters() { n_runs_ = n_calls_ = 0; }
  /// Human-readable identification, written into result files (e.g. "analytic reference cell (test stand-in)").
  virtual std::string description() const = 0;
  /// Values used for keys absent from a ParameterSet (the "current model").
  virtual ParameterSet defaults() const = 0;
  /// Finite-difference step for sensitivities, in unit-box coordinates of the free parameters. A smooth model
  /// (the analytic stand-in) takes a small step; a DEM replay is chaotic (any change of a parameter re-draws the
  /// packing-scale fluctuation), so its sensitivities are secants over a large fraction of the range.
  virtual double jacobian_step() const { return 1e-4; }

  static std::size_t count_groups(const std::vector<TestCondition>& conditions);

 protected:
  virtual Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) = 0;

 private:
  std::size_t n_runs_ = 0;
  std::size_t n_calls_ = 0;
};

}  // namespace rstdem::pipeline
