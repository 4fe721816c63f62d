#pragma once
// Model vs measurement, point by point (issue 6): reads two `rstdem analyse` outputs (docs/results-format.md),
// matches shear points by (consolidation_time_h, sigma_pre_Pa, moisture, sigma_sh_Pa) and groups by (time,
// sigma_pre, moisture) (a moisture "not given" only matches "not given"),
// and reports residuals, CI coverage and error metrics (definitions: docs/calibration.md, "Compare").
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/measured/summary.hpp"
#include "rstdem/pipeline/model/evaluator.hpp"

namespace rstdem::pipeline {

struct PointComparison {
  std::string label;
  double consolidation_time_h = 0, sigma_pre_Pa = 0, sigma_sh_Pa = 0;
  std::optional<double> moisture_wt_pct;  // of the measured point / group; empty = not given
  std::string quantity = "tau_sh_Pa";  // for derived rows: the quantity name
  double measured = 0.0;
  std::optional<double> measured_std;
  std::optional<Interval> ci80, ci95;
  std::optional<double> model;           // empty = unmatched
  std::optional<double> model_std;
  double residual = 0.0;                 // measured - model
  double normalised_residual = 0.0;      // residual / s_i
  double s_norm = 0.0;                   // the s_i used
  std::optional<bool> outside_ci80, outside_ci95;  // empty when the CI is unknown
};

/// Error metrics over the matched rows:
///  rmse = sqrt(mean(r_i^2)); nrmse = sqrt(mean((r_i/s_i)^2)) with s_i = normalising_std(); fraction_outside_ci80 =
///  share of rows with a known 80 % CI whose model value lies outside it.
struct ErrorMetrics {
  std::size_t n = 0;
  double rmse = 0.0;
  double nrmse = 0.0;
  std::size_t n_ci80 = 0, n_outside_ci80 = 0, n_ci95 = 0, n_outside_ci95 = 0;
  double fraction_outside_ci80 = 0.0;
  double fraction_outside_ci95 = 0.0;
};

struct Comparison {
  std::vector<PointComparison> points;   // measured shear points, matched or not (model empty)
  std::vector<PointComparison> derived;  // per-group quantities
  ErrorMetrics shear;
  std::map<std::string, ErrorMetrics> derived_metrics;
  std::vector<std::string> unmatched_measured;  // measured labels without a model value
  std::vector<std::string> unmatched_model;     // model labels without a measurement
  std::vector<std::string> warnings;
};

/// The derived quantities compared (those the calibration literature targets).
const std::vector<std::string>& compared_quantities();  // tau_c_Pa, phi_lin_deg, sigma_c_Pa, ff_c

Comparison compare_summaries(const AnalysisSummary& measured, const AnalysisSummary& model);
/// Measured points vs model values in the same order (empty optional = no model value).
Comparison compare_points(const std::vector<MeasuredPoint>& measured, const std::vector<std::optional<double>>& model);
ErrorMetrics metrics(const std::vector<PointComparison>& rows);
/// nrmse of model values against measured points (definition as ErrorMetrics::nrmse, Pa floor).
double nrmse(const std::vector<MeasuredPoint>& measured, const std::vector<double>& model);

nlohmann::json to_json(const Comparison& c);
/// Writes DIR/comparison.json and DIR/comparison.csv (columns: docs/calibration.md; the last, moisture_wt_pct, is
/// empty when not given).
void write_comparison(const Comparison& c, const std::filesystem::path& out_dir, const nlohmann::json& provenance = {});

/// The compare stage (`rstdem compare`, `rstdem run`): both analysis folders' summary.json compared point by point,
/// written to out_dir, and the headline (matched points, RMSE, NRMSE, outside the 80 % CI) printed.
Comparison compare_stage(const std::filesystem::path& measured, const std::filesystem::path& model,
                         const std::filesystem::path& out_dir);

/// Condition label used in comparison.csv, e.g. "t0.5h_pre4000Pa_sh1600Pa".
std::string condition_label(double t_h, double sigma_pre_Pa, double sigma_sh_Pa);

}  // namespace rstdem::pipeline
