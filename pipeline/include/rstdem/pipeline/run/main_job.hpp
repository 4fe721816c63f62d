#pragma once
// The main job (`rstdem run`, docs/run.md): analyse -> calibrate -> replay -> compare -> diagnose -> report, each
// the same stage function as its own command, outputs in out/<stage>/. DEM replays are cached in out/dem-runs,
// shared by the stages, so a rerun after an interruption only computes what is missing.
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "rstdem/pipeline/measured/analyse.hpp"
#include "rstdem/pipeline/model/model_spec.hpp"

namespace rstdem::pipeline {

struct MainJobOptions {
  std::filesystem::path out;
  AnalyseStageOptions analyse;                  ///< its out is set to out/analysis
  std::filesystem::path model_config;           ///< the DEM scenario config
  std::vector<std::string> model_overrides;     ///< `--section.key VALUE` for every replay
  ModelArgs model;                              ///< free, budget, model_seeds (model and cache set from the above)
  std::string calibration = "gp";               ///< gp | lm (forced through the DEM) | none
  std::vector<std::filesystem::path> tests;     ///< plans replayed for the comparison and the report
  int vtk_every = 0;                            ///< VTK frames of the final replay every N samples (0: none)
  bool diagnose = true;
  std::size_t max_changes = 2;                  ///< diagnose: changes accepted one after the other
  /// With both: SIGINT / SIGTERM call on_signal during the replay stage (which sets *interrupt; the replay stops at
  /// a checkpoint); the other stages keep the signals' previous handling (a DEM cache entry is written atomically).
  const std::atomic<bool>* interrupt = nullptr;
  void (*on_signal)(int) = nullptr;
};

/// Runs the stages in order; the report is the last. Throws dem::scenarios::Interrupted when the replay was
/// interrupted (rerunning resumes), otherwise whatever a stage throws.
void run_main_job(const MainJobOptions& o);

}  // namespace rstdem::pipeline
