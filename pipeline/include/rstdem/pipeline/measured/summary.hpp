#pragma once
// Measured (or simulated) shear points as every later stage reads them: the one reader of summary.json
// (docs/results-format.md), the weights of a fit (standard errors with the model scatter) and the pooled
// replicate std, plus synthetic measurements from an evaluator for tests and demos.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "rstdem/pipeline/model/evaluator.hpp"

namespace rstdem::pipeline {

struct Interval {
  double low = 0.0;
  double high = 0.0;
  bool contains(double v) const { return v >= low && v <= high; }
};

/// A measured (or simulated) shear point: mean over replicates with its spread.
struct MeasuredPoint {
  TestCondition condition;
  double mean_Pa = 0.0;
  std::optional<double> std_Pa;  // replicate standard deviation (null when n = 1)
  int n = 1;
  std::optional<Interval> ci80_Pa;
  std::optional<Interval> ci95_Pa;
  /// Standard deviation of the MODEL at this condition (e.g. the packing scatter of a small DEM cell between
  /// seeds); added in quadrature to the standard error of the measured mean when weighting a fit
  /// (calibrate.hpp standard_errors), never to the nrmse, which stays normalised by the measurement alone.
  double model_std_Pa = 0.0;
  /// summary.json gave the storage stress (consolidation_stress_Pa) of this point; a stored point without it
  /// cannot be replayed as measured (require_replayable)
  bool storage_stress_given = false;
};

/// A derived per-group quantity (tau_c_Pa, phi_lin_deg, sigma_c_Pa, ff_c, ...).
struct GroupQuantity {
  double consolidation_time_h = 0.0;
  double sigma_pre_Pa = 0.0;
  std::optional<double> moisture_wt_pct;  ///< the group's moisture (summary.json "moisture_wt_pct"); empty = not given
  std::string quantity;
  std::optional<double> mean, std;
  int n = 0;
  std::optional<Interval> ci80, ci95;
};

/// A locus' bulk density (summary.json loci[].bulk_density_kg_m3; empty = null), keyed like its group.
struct LocusDensity {
  double consolidation_time_h = 0.0;
  double sigma_pre_Pa = 0.0;  ///< the locus' preshear level (sigma_pre_nominal_Pa, else sigma_pre_Pa)
  std::optional<double> moisture_wt_pct;
  std::optional<double> bulk_density_kg_m3;
};

struct AnalysisSummary {
  std::vector<MeasuredPoint> shear_points;
  std::vector<GroupQuantity> derived;
  std::vector<LocusDensity> loci;
  std::vector<std::string> warnings;
};

/// Refuses points a replay cannot honour: a stored point (consolidation_time_h > 0) whose storage stress the
/// analysis did not give. `source` names the summary in the message.
void require_replayable(const std::vector<MeasuredPoint>& pts, const std::string& source);
/// What a fit needs of the summary in `measured` (a folder of `rstdem analyse` or its summary.json): at least one
/// shear point (the message points at qc.csv when every trial was excluded), each replayable.
void require_fit_points(const std::vector<MeasuredPoint>& pts, const std::filesystem::path& measured);

/// Reads DIR/summary.json (or the file itself). Shear points whose mean is null are skipped with a warning.
AnalysisSummary read_summary(const std::filesystem::path& dir_or_file);
AnalysisSummary parse_summary(const nlohmann::json& j);

/// The normalising standard deviation s_i = max(std_i, relative * |mean_i|, absolute): a floor keeps points with
/// n = 1 or (by chance) near-identical replicates from dominating the normalised error.
struct StdFloor {
  double relative = 0.02;  // 2 % of the measured mean, the order of RST repeatability (Schulze)
  double absolute = 1.0;   // in the quantity's unit (Pa for stresses)
};
double normalising_std(double mean, std::optional<double> std, const StdFloor& floor);
StdFloor default_floor(const std::string& quantity);  // Pa: 1 Pa, deg: 0.1 deg, ff_c: 0.01

std::vector<TestCondition> conditions_of(const std::vector<MeasuredPoint>& pts);
Eigen::VectorXd measured_means(const std::vector<MeasuredPoint>& pts);
/// se_i = normalising_std(mean_i, std_i) / sqrt(n_i).
Eigen::VectorXd standard_errors(const std::vector<MeasuredPoint>& pts);
/// Replaces each point's std by a pooled replicate std: with n = 3 a single std is a chi2(2) draw (80 % range
/// 0.3x-1.5x the true value), too noisy to weight individual points. Pooled either as one absolute std
/// sqrt(sum (n_i-1) s_i^2 / sum (n_i-1)) or as one coefficient of variation (std proportional to the mean),
/// whichever makes the observed sample variances more likely (maximum likelihood, chi2 model).
std::vector<MeasuredPoint> with_pooled_std(std::vector<MeasuredPoint> pts);

/// Synthetic measurements from an evaluator (tests, demos): n_rep replicates per condition with Gaussian noise
/// of noise_std_Pa (std::mt19937_64 + Box-Muller, seeded), summarised like `rstdem analyse` does (mean, sample
/// std, Student-t 80 % and 95 % CIs).
std::vector<MeasuredPoint> synthesize_measurements(ModelEvaluator& ev, const ParameterSet& truth,
                                                   const std::vector<TestCondition>& design, double noise_std_Pa,
                                                   int n_rep, std::uint64_t seed);

}  // namespace rstdem::pipeline
