#pragma once
// The diagnose stage (`rstdem diagnose`, and `rstdem run`'s diagnosis): which registered effect the misfit points
// to, written to out/diagnosis.json with each proposed test as a plan in out/next-tests/ (docs/calibration.md).
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/diagnose/diagnose.hpp"
#include "rstdem/pipeline/model/model_spec.hpp"

namespace rstdem::pipeline {

struct DiagnoseStageOptions {
  std::filesystem::path measured;  ///< folder of `rstdem analyse` (summary.json)
  std::filesystem::path out;       ///< diagnosis.json, next-tests/
  std::string calibrator;          ///< lm | gp; empty: gp for the DEM, lm for the analytic stand-in
  DiagnoseOptions diagnose;        ///< use_gp and gp.max_evaluations are set from calibrator and the model's budget
};

/// Runs diagnose(), prints the verdict, the ranking and the next tests, writes out/diagnosis.json atomically
/// (after the plans it names) and returns it.
nlohmann::json diagnose_stage(ModelSpec& m, const DiagnoseStageOptions& o);

}  // namespace rstdem::pipeline
