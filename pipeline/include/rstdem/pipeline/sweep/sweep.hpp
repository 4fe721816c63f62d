#pragma once
// Sweep runner (docs/sweep.md): many model runs (DOE points, calibration candidates, sensitivities) executed on a
// local thread pool or, under mpirun/srun, on MPI ranks; results go into one resumable HDF5 store per sweep.
//
//   using namespace rstdem::pipeline;
//   SweepPlan plan = SweepPlan::full_factorial({{"material.static_friction", {0.2, 0.5}},
//                                               {"material.surface_energy_J_m2", {2, 6}}}, conditions);
//   SweepOptions opt;                 // jobs = hardware threads, progress on stderr
//   const SweepSummary s = run_sweep(plan, "out/sweep.h5",
//       evaluator_task([] { return std::make_unique<AnalyticCellEvaluator>(); }), opt);
//   for (const auto& [id, r] : s.results) std::cout << id << " " << r.outputs.at("tau_sh_Pa:" + label) << "\n";
//
// Determinism: a run's result depends only on its RunSpec (each task is single-threaded and gets no shared state),
// results are keyed by run_id and the store and the CSV are sorted by run_id, so the outcome does not depend on
// the number of threads or ranks, nor on completion order.
#include <atomic>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rstdem/pipeline/model/evaluator.hpp"

namespace rstdem::pipeline {

/// One run: a parameter set (canonical config keys -> value, applied over the model's defaults) at the test
/// conditions. run_id is stable: by default a hash of the parameters and conditions (run_id_for), so reordering
/// or extending a plan does not change the ids of runs already in a store.
struct RunSpec {
  std::string run_id;
  ParameterSet parameters;
  std::vector<TestCondition> conditions;
};

/// "ok" runs are final; "failed" runs keep their error message and are retried only on request.
enum class RunStatus { ok, failed };
const char* to_string(RunStatus s);

/// What one run returns: named scalars (e.g. "tau_sh_Pa:t0h_pre4000Pa_sh1600Pa"), or failed + message.
struct RunResult {
  RunStatus status = RunStatus::ok;
  std::string error;
  std::map<std::string, double> outputs;
  double wall_time_s = 0.0;  ///< measured by the runner; in the store, not in the CSV (not deterministic)
};

/// Computes one run. Must be callable concurrently from several threads (one call per thread at a time).
/// Throwing records the run as failed with e.what().
using SweepTask = std::function<RunResult(const RunSpec&)>;

/// "p" + 16 hex digits of a 64-bit FNV-1a hash of the parameters (shortest round-trip text) and the condition labels/group keys.
std::string run_id_for(const ParameterSet& p, const std::vector<TestCondition>& conditions);

class SweepPlan {
 public:
  std::string name = "sweep";
  const std::vector<RunSpec>& runs() const { return runs_; }
  std::size_t size() const { return runs_.size(); }
  /// Appends a run; an empty run_id gets run_id_for(). Throws std::invalid_argument on a duplicate run_id.
  void add(RunSpec spec);

  /// One run per parameter set, all at `conditions`.
  static SweepPlan explicit_list(const std::vector<ParameterSet>& sets, const std::vector<TestCondition>& conditions);
  /// Every combination of the levels (keys in map order, last key varying fastest), over `base`.
  static SweepPlan full_factorial(const std::map<std::string, std::vector<double>>& levels,
                                  const std::vector<TestCondition>& conditions, const ParameterSet& base = {});

 private:
  std::vector<RunSpec> runs_;
};

/// Reads a plan file (format in docs/sweep.md), detected by content:
///  - INI: optional [sweep] name = ...; [fixed] key = value; [vary] key = v1, v2, ... (full factorial);
///  - CSV: header = canonical keys (optional column run_id), one row per run.
/// Every run gets `conditions`. Throws InputError with file and line on bad input.
SweepPlan read_sweep_plan(const std::filesystem::path& path, const std::vector<TestCondition>& conditions);

struct SweepOptions {
  unsigned jobs = 0;              ///< local worker threads; 0 = available_cores() (common/cores.hpp)
  bool retry_failed = false;      ///< rerun runs stored as failed (otherwise they are reported and kept)
  bool progress = true;           ///< progress line on stderr (rewritten in place on a TTY, sparse otherwise)
  /// Identifies what computes the runs (model file, config + test plan). Stored in the file; resuming a store
  /// written with a different task is refused, so results of different models never mix.
  std::string task_description;
  /// When raised (e.g. from a SIGINT handler), no new runs start; runs in flight finish and are stored.
  const std::atomic<bool>* interrupt = nullptr;
  /// MPI: use ranks when MPI is initialised with more than one rank (rank 0 = master, others compute).
  bool use_mpi = true;
};

struct SweepSummary {
  bool is_master = true;                   ///< false on MPI worker ranks (they hold no results)
  std::size_t n_planned = 0;
  std::size_t n_computed = 0;              ///< tasks run by this call
  std::size_t n_skipped = 0;               ///< already stored as ok (or failed without retry_failed)
  std::size_t n_failed = 0;                ///< planned runs whose stored status is failed at the end
  bool interrupted = false;                ///< stopped early; rerun to resume
  std::map<std::string, RunResult> results;  ///< every planned run that is in the store, by run_id
};

/// Runs every planned run not yet stored in `store_path` (created if absent), writing and flushing each result
/// as it arrives (one writer thread/rank). Local: a pool of `jobs` threads. Under MPI with > 1 ranks (and
/// use_mpi): every rank must call this with the same plan; rank 0 reads/writes the store and hands runs to the
/// other ranks on request, which run `task`.
SweepSummary run_sweep(const SweepPlan& plan, const std::filesystem::path& store_path, const SweepTask& task,
                       const SweepOptions& options = {});

/// All runs stored in a sweep store, by run_id (parameters are returned through `specs` when non-null).
std::map<std::string, RunResult> read_sweep_store(const std::filesystem::path& store_path,
                                                   std::map<std::string, ParameterSet>* specs = nullptr);

/// Summary CSV of the planned runs, sorted by run_id: run_id,status,<parameter keys>,<output names>,error.
/// Numbers are written as the shortest text that reads back exactly, so files compare bit for bit.
void write_sweep_csv(const SweepPlan& plan, const SweepSummary& summary, const std::filesystem::path& csv_path);

// --- model evaluators through the sweep runner ---------------------------------------------------------------

/// Makes a fresh evaluator; each task call builds its own, so threads share no evaluator state (counters).
using EvaluatorFactory = std::function<std::unique_ptr<ModelEvaluator>()>;

/// A task that evaluates spec.parameters at spec.conditions; outputs "tau_sh_Pa:<label>" (and "tau_pre_Pa:<label>"
/// when the evaluator gives it) per condition. Condition labels must be distinct.
SweepTask evaluator_task(EvaluatorFactory factory);

/// A ModelEvaluator backed by a sweep store: evaluate_batch() runs many parameter sets through run_sweep (in
/// parallel, resumable, cached in the store); evaluate() of a set already evaluated is a lookup, anything else
/// is a one-run sweep. Runs are counted as the wrapped evaluator would count them (one evaluate per set), so
/// n_runs() is comparable with serial calibration. Typical use: evaluate_batch(grid) first, then run the
/// calibration routine (evaluate_grid, factorial_sensitivity, ...) on this evaluator.
class SweepEvaluator : public ModelEvaluator {
 public:
  SweepEvaluator(EvaluatorFactory factory, std::filesystem::path store_path, SweepOptions options = {});
  std::string description() const override;
  ParameterSet defaults() const override;
  /// One Evaluation per set, in input order. Throws std::runtime_error naming the first failed run.
  std::vector<Evaluation> evaluate_batch(const std::vector<ParameterSet>& sets, const std::vector<TestCondition>& conditions);

 protected:
  Evaluation do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) override;

 private:
  std::optional<Evaluation> cached(const ParameterSet& full, const std::vector<TestCondition>& conditions) const;
  EvaluatorFactory factory_;
  std::unique_ptr<ModelEvaluator> prototype_;  // for description() and defaults()
  std::filesystem::path store_path_;
  SweepOptions options_;
  std::map<std::string, RunResult> cache_;
};

}  // namespace rstdem::pipeline
