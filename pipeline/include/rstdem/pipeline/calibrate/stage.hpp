#pragma once
// The calibrate stage (`rstdem calibrate`, and `rstdem run`'s calibration): a fit of the model's free parameters
// to the measured shear points, written to out/calibration.json (docs/results-format.md, docs/calibration.md).
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/calibrate/calibrate.hpp"
#include "rstdem/pipeline/model/model_spec.hpp"

namespace rstdem::pipeline {

struct CalibrateStageOptions {
  std::filesystem::path measured;        ///< folder of `rstdem analyse` (summary.json)
  std::filesystem::path out;             ///< calibration.json (grid: contour.json) go here
  std::string method = "gp";             ///< gp | grid | lm
  bool per_time = false;                 ///< gp / lm: one parameter set per consolidation time
  std::vector<std::string> with;         ///< effects refitted with their parameters free (gp / lm)
  std::vector<double> kpi_sigma_sh_Pa = {1600, 3200};  ///< grid: the two iso-line stresses
  std::vector<double> x_levels = {0.1, 0.2, 0.4, 0.6, 0.8, 1.0}, y_levels = {2, 4, 6, 8, 10};  ///< grid levels
};

/// Runs the fit, prints its parameters and errors, writes out/calibration.json atomically and returns it.
nlohmann::json calibrate_stage(ModelSpec& m, const CalibrateStageOptions& o);

/// "name = value +- Laplace std unit" and the surrogate's posterior where the GP gives one (console line).
void print_parameter(const CalibratedParameter& p);
/// `j` pretty-printed, written atomically (parent folders created).
void write_json_file(const std::filesystem::path& p, const nlohmann::json& j);

}  // namespace rstdem::pipeline
