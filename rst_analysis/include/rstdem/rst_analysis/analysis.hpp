#pragma once
// From trials (or a points table) to yield loci, time yield loci, replicate statistics and QC; and the result
// files of docs/results-format.md (summary.json, points.csv, qc.csv, analysis.h5).
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rstdem/rst_analysis/io.hpp"
#include "rstdem/rst_analysis/statistics.hpp"
#include "rstdem/rst_analysis/trial.hpp"
#include "rstdem/rst_analysis/yield_locus.hpp"

namespace rstdem::rst {

/// Preshear steady state: over the last `window_samples` preshear samples, the relative standard deviation of
/// tau and its relative drift (least-squares slope x window duration / mean) must both stay below the limits.
struct SteadyStateCriterion {
  int window_samples = 30;
  double max_rel_std = 0.01;
  double max_rel_drift = 0.01;
};
/// Shear-to-failure peak: maximum of tau smoothed by a centred moving average of `smoothing_samples`; a peak
/// counts only if the smoothed tau later falls at least `min_drop_fraction` below it (else: end of travel).
struct PeakCriterion {
  int smoothing_samples = 5;
  double min_drop_fraction = 0.02;
};

struct TrialReduction {
  std::optional<double> sigma_pre_Pa, tau_pre_Pa;   ///< steady-state window means
  std::optional<double> sigma_sh_Pa, tau_sh_Pa;     ///< at the smoothed peak
  std::optional<double> time_peak_s;
  std::vector<std::string> failures;  ///< detector failures (the trial is then excluded)
  std::vector<std::string> notes;     ///< informational (e.g. record has no preshear step)
};
TrialReduction reduce_trial(const Trial& trial, const SteadyStateCriterion& steady, const PeakCriterion& peak);

struct QcRules {
  double defect_threshold_Pa = 2000.0;        ///< time-consolidated tau_sh below this are defects; <= 0 disables
  std::vector<double> exclude_sigma_sh_Pa;    ///< normal-stress levels left out (nominal, matched within 1 %)
};

struct AnalysisSettings {
  SteadyStateCriterion steady;
  PeakCriterion peak;
  QcRules qc;
  std::vector<double> ci_levels{0.8, 0.95};
  std::optional<double> bulk_density_kg_m3;   ///< overrides the files' value for ff_rho
  std::string reference_table;                ///< CSV like data/tables/table_3_2.csv; empty: from file headers
  double reference_tolerance = 0.02;
};

/// One shear point: a reduced trial or a points-table row, with its QC status.
struct PointRecord {
  std::string trial_id, file, locus_id;
  long line = 0;                      ///< points-table line (0 for trials)
  int trial_index = -1;               ///< into AnalysisInput::trials, -1 for table rows
  double consolidation_time_h = 0.0;
  int replicate = 0;                  ///< 0 = not given
  double sigma_pre_nominal_Pa = 0.0, sigma_sh_nominal_Pa = 0.0;
  std::optional<double> sigma_pre_Pa, tau_pre_Pa, sigma_sh_Pa, tau_sh_Pa, bulk_density_kg_m3;
  std::optional<double> moisture_wt_pct;  ///< test condition (wt%); empty = not given (its own level)
  std::vector<std::string> exclusions;  ///< empty = kept
  std::vector<std::string> notes;
  bool kept() const { return exclusions.empty(); }
};

struct LocusResult {
  std::string locus_id;
  double consolidation_time_h = 0.0, sigma_pre_nominal_Pa = 0.0;
  int replicate = 0;
  std::optional<double> moisture_wt_pct;  ///< shared by all its points; empty = not given
  std::optional<double> sigma_pre_Pa, tau_pre_Pa, bulk_density_kg_m3;
  std::vector<double> sigma_sh_Pa, tau_sh_Pa;
  std::vector<std::string> trial_ids;
  std::string sigma_1_source;
  LocusQuantities q;
};

/// Replicate group: (consolidation time, nominal sigma_pre, moisture); trials at different moisture levels (and
/// "not given") are never pooled.
struct GroupResult {
  double consolidation_time_h = 0.0, sigma_pre_Pa = 0.0;
  std::optional<double> moisture_wt_pct;
  std::vector<std::string> locus_ids;
  std::map<std::string, std::optional<ReplicateStats>> quantities;  ///< nullopt: no replicate had a value
  std::optional<std::string> flow_class;
  std::vector<std::string> warnings;
};

struct ShearPointGroup {
  double consolidation_time_h = 0.0, sigma_pre_Pa = 0.0, sigma_sh_Pa = 0.0;
  ReplicateStats tau_sh_Pa;
  std::optional<double> moisture_wt_pct;
};

struct AnalysisInput {
  std::vector<std::string> inputs;       ///< as named by the user
  std::vector<Trial> trials;
  std::vector<PointRow> table_rows;
  std::vector<std::string> table_files;  ///< parallel to table_rows
};
/// Reads every input (files, folders; kind detected by content). RST-01.pc files need `rst01`.
AnalysisInput load_inputs(const std::vector<std::filesystem::path>& inputs,
                          const std::optional<Rst01Parameters>& rst01 = std::nullopt);

struct AnalysisResult {
  AnalysisSettings settings;
  std::vector<std::string> inputs;
  std::vector<PointRecord> points;        ///< every trial / table row, kept or excluded
  std::vector<LocusResult> loci;
  std::vector<GroupResult> groups;
  std::vector<ShearPointGroup> shear_points;
  nlohmann::json reference_check;         ///< null when no reference table applies
  std::vector<std::string> warnings;
};

AnalysisResult analyse(const AnalysisInput& input, const AnalysisSettings& settings);

/// Checks a result against a reference table (columns consolidation_time_h, cohesion_Pa, sigma_1_Pa,
/// sigma_c_Pa, ff_c, phi_lin_deg), including each reference row's own consistency sigma_c = 2c(1+sin)/cos.
nlohmann::json reference_check(const AnalysisResult& result, const std::filesystem::path& table, double tolerance);

nlohmann::json summary_json(const AnalysisResult& result);
/// Writes DIR/summary.json, points.csv, qc.csv, analysis.h5 (with the trial curves).
void write_results(const std::filesystem::path& dir, const AnalysisResult& result, const AnalysisInput& input);
/// The short table printed by `rstdem analyse`.
std::string human_summary(const AnalysisResult& result);

}  // namespace rstdem::rst
