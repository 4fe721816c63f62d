#pragma once
// DEM replay of ring shear tests (docs/replay.md): plan -> runs -> curves in the raw export format -> analysis.
//
//   rstdem::pipeline::ReplayOptions opt;
//   opt.out_dir = "out/replay";                                   // curves/, summary.json, replay.h5, work/
//   const auto plan = rstdem::pipeline::read_plan("data/plans/thesis-yield-locus.ini");
//   const auto r = rstdem::pipeline::replay("data/configs/fast.ini", {"--material.static_friction", "0.3"}, plan, opt);
//   for (const auto& p : r.points) std::cout << p.condition.test_id << " " << *p.tau_sh_Pa << " " << *p.tau_pre_Pa << "\n";
//
// One preshear per replay group (sigma_pre, and for the "after" method the consolidation time, whose parameters
// apply from the filling on, as in the thesis); every shear point branches from the group's checkpoint after
// shear back. Rerunning with the same out_dir resumes: finished points are read back, a point in progress
// continues from its last checkpoint.
#include <atomic>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rstdem/dem/scenarios/shear_cell.hpp"
#include "rstdem/pipeline/model/evaluator.hpp"
#include "rstdem/rst_analysis/analysis.hpp"
#include "rstdem/rst_analysis/trial.hpp"

namespace rstdem::pipeline {

/// One replayed test: the set points of a measured trial or of a plan entry.
struct ReplayCondition {
  std::string test_id;
  double sigma_pre_Pa = 0.0;
  double sigma_sh_Pa = 0.0;
  double consolidation_time_h = 0.0;
  double consolidation_stress_Pa = 0.0;   ///< 0: none (yield locus)
  int replicate = 1;
  /// Sample moisture content (wt%); empty = not given (the config's own value). Applied to the DEM as the override
  /// --contact.liquid_bridge.moisture_wt_pct, and part of the replay group (no shared preshear across levels).
  std::optional<double> moisture_wt_pct;
  std::string sample;                     ///< sample name of the curve; "" = the config file's name
  std::string source;                     ///< export file or plan file it came from
};

struct ReplayPlan {
  std::string name;
  std::vector<ReplayCondition> conditions;
};

/// Test plan INI ([plan] name, sigma_pre_Pa = list, sigma_sh_Pa = list, consolidation_time_h = list (default 0),
/// consolidation_stress_Pa (required when a time > 0), moisture_wt_pct = list (optional), replicates, sample
/// (optional name of the curves' sample)); format in
/// docs/replay.md. Conditions: every (sigma_pre, sigma_sh) pair with sigma_sh < sigma_pre, for every moisture, time
/// and replicate.
ReplayPlan read_plan(const std::filesystem::path& path);
/// Plans and/or measured raw exports (detected by content: a plan has a [plan] section); exports contribute their
/// sigma_pre, sigma_sh, consolidation time and stress, moisture content, and their test id (prefixed "dem_").
ReplayPlan load_tests(const std::vector<std::filesystem::path>& inputs);
/// A plan's conditions as the evaluators take them (time, stresses, storage stress, moisture): with `distinct`
/// each label once (replicates collapse into one point of a design), else one per plan condition.
std::vector<TestCondition> test_conditions(const ReplayPlan& plan, bool distinct);

struct ReplayOptions {
  std::filesystem::path out_dir;          ///< required: checkpoints live in out_dir/work
  bool progress = false;                  ///< stage / simulated time / ETA lines on stderr
  const std::atomic<bool>* interrupt = nullptr;
  int vtk_every_samples = 0;              ///< > 0: VTK particle frames every N curve samples (out_dir/vtk)
  bool write_outputs = true;              ///< curves/, summary.json (+ points.csv, qc.csv, analysis.h5), replay.h5
};

struct ReplayPoint {
  ReplayCondition condition;
  std::optional<double> tau_sh_Pa, sigma_sh_Pa, tau_pre_Pa, sigma_pre_Pa;  ///< reduced as `rstdem analyse` does
  /// The largest smoothed tau of the shear step, also when it is no peak (the curve still rising at the travel
  /// limit): a lower bound of the strength, which the DEM evaluator uses where tau_sh is missing.
  std::optional<double> max_shear_tau_Pa;
  bool steady_state_reached = false;     ///< the DEM preshear met the [procedure] steady-state criterion
  bool peak_found = false;               ///< the DEM shear stopped on the peak criterion (not the travel limit)
  double bulk_density_kg_m3 = 0.0;       ///< at the end of preshear
  double lid_height_m = 0.0;             ///< at the end of preshear
  double inertial_number_preshear = 0.0, inertial_number_shear = 0.0;
  double rms_stress_error_preshear_Pa = 0.0;
  /// The largest bed-particle speed in the preshear / in the shear to failure (StageReport::max_particle_speed_m_s).
  double max_particle_speed_preshear_m_s = 0.0, max_particle_speed_shear_m_s = 0.0;
  std::size_t particles = 0;
  /// With threads, when the branch ran in this call: the shares of all particles (bed and bars) mixed (summed
  /// through the thread slots) and kicked after the barrier, for the branch's last neighbour list (docs/dem-engine.md,
  /// "Determinism and threads"); 0 otherwise. Not in summary.json: the results do not depend on the thread count.
  double mixed_fraction = 0.0, late_fraction = 0.0;
  /// The shear band of the shear to failure (dem/scenarios/shear_cell.hpp ShearBand; invalid when not recorded) and
  /// the bed's mean grain diameter, its unit in summary.json "shear_bands".
  dem::scenarios::ShearBand shear_band;
  double mean_diameter_m = 0.0;
  std::vector<std::string> failures;     ///< reduction failures (analysis)
  rst::Trial trial;                      ///< the curve, as written to curves/<test_id>.csv
};

struct ReplayResult {
  std::vector<ReplayPoint> points;       ///< in plan order
  nlohmann::json summary;                ///< the analysis summary (summary.json)
  /// What the replay found suspect, also in summary.json "warnings" (prefixed "replay: "): so far the speed check.
  std::vector<std::string> warnings;
  double wall_time_s = 0.0;              ///< of this call (resumed parts excluded)
  std::string config_path;
};

/// Replays every condition; see the file comment. Throws dem::scenarios::Interrupted when `interrupt` is raised.
ReplayResult replay(const std::string& config_path, const std::vector<std::string>& overrides, const ReplayPlan& plan,
                    const ReplayOptions& options);
/// The console table of a replay (test id, sigma_sh, tau_sh, tau_pre, rho_b, inertial number, steady, peak), the
/// threads' mixing shares, the warnings (stderr) and where the results are.
void print_replay_table(const ReplayResult& r, const std::filesystem::path& out_dir);

/// The config override a condition's moisture content becomes (the liquid-bridge model's water content).
inline constexpr const char* kMoistureOverride = "--contact.liquid_bridge.moisture_wt_pct";
/// `overrides` plus, when the condition has a moisture content, {kMoistureOverride, value}: the overrides the
/// scenario config of that condition is loaded with.
std::vector<std::string> condition_overrides(const std::vector<std::string>& overrides, const ReplayCondition& c);
/// The replay group of a condition (one fill + preshear checkpoint, work/<key>_presheared.h5): sigma_pre, moisture
/// (when set), replicate and, when `time_changes_parameters` (consolidation method "after"), the consolidation time.
std::string replay_group_key(const ReplayCondition& c, bool time_changes_parameters);

/// The point's reduced values (tau_sh, sigma_sh, tau_pre, sigma_pre, failures) from its curve, as `rstdem analyse`
/// reduces it with `settings`; returns the reduction (for checks on where it read them).
rst::TrialReduction reduce_point(ReplayPoint& p, const rst::AnalysisSettings& settings);

/// summary.json "shear_bands" of the points (docs/results-format.md).
nlohmann::json shear_bands_json(const std::vector<ReplayPoint>& points);

/// The analysis settings that match the DEM's own criteria ([procedure] steady/peak keys), used for summary.json.
rst::AnalysisSettings replay_analysis_settings(const std::string& config_path, const std::vector<std::string>& overrides);

}  // namespace rstdem::pipeline
