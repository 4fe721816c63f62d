#pragma once
// What `rstdem sweep` runs for each parameter set: the analytic stand-in or a DEM replay of the test plans
// (docs/sweep.md). The command only parses options; these build the task, the conditions that name its outputs and
// the store's task description.
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "rstdem/pipeline/sweep/sweep.hpp"

namespace rstdem::pipeline {

struct SweepJob {
  SweepTask task;
  std::vector<TestCondition> conditions;  ///< the plan's columns ("tau_sh_Pa:<label>", ...)
  /// Fingerprints of the model/config and test files: a store made with other contents is refused (run_sweep).
  std::string description;
};

/// "PATH#<16 hex digits of FNV-1a of the file's bytes>"; throws naming the file when it cannot be read.
std::string file_fingerprint(const std::string& path);

/// The analytic stand-in, its base parameters from a JSON model file's "parameters" (empty path: the defaults;
/// the plan's values win), evaluated at each distinct condition of the tests (it is deterministic: replicates
/// collapse).
SweepJob analytic_sweep_job(const std::string& model_file, const std::vector<std::string>& tests);

/// A DEM replay of every test condition per run (replay(), one folder per run under work_dir, whose checkpoints
/// resume a run that was in flight); `interrupt` stops the replays. A run without tau_sh at some condition fails,
/// naming the conditions and their first failure.
SweepJob dem_sweep_job(const std::string& config, const std::vector<std::string>& overrides,
                       const std::vector<std::string>& tests, const std::filesystem::path& work_dir,
                       const std::atomic<bool>* interrupt);

}  // namespace rstdem::pipeline
