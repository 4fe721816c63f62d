// rstdem sweep --plan PLAN --out DIR [--jobs N] [--retry-failed] (--model analytic:FILE | --config C) --test TESTPLAN:
// many runs on a local thread pool, or on MPI ranks under mpirun/srun; resumable (docs/sweep.md).
#include <mpi.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include <boost/program_options.hpp>

#include "rstdem/pipeline/model/analytic_evaluator.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/common/leak_check.hpp"
#include "rstdem/pipeline/sweep/sweep.hpp"
#include "rstdem/pipeline/sweep/tasks.hpp"

namespace rstdem::pipeline {
namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace {
std::atomic<bool> g_sweep_interrupt{false};
extern "C" void sweep_on_signal(int) { g_sweep_interrupt.store(true); }

// Launchers that start ranks: OpenMPI's mpirun (OMPI_*), PMI/PMIx (srun, MPICH hydra).
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

int sweep_main(int argc, char** argv, int rank) {
  std::string plan_path, out, model, config;
  std::vector<std::string> tests;
  unsigned jobs = 0;
  bool retry = false, quiet = false;
  po::options_description opts(
      "rstdem sweep --plan PLAN --out DIR [--jobs N] [--retry-failed]\n"
      "             (--model analytic:FILE | --config C [--section.key VALUE ...]) --test TESTPLAN...\n"
      "Runs every parameter set of PLAN (CSV: one column per canonical key, one row per run; INI: [vary] key =\n"
      "v1, v2, ... full factorial, [fixed] key = v) at the test conditions of TESTPLAN, on a local thread pool or,\n"
      "under mpirun/srun with > 1 ranks, on MPI ranks (rank 0 writes the store). Writes DIR/sweep.h5 (resumable:\n"
      "rerun the same command after a crash) and DIR/sweep.csv. Exit 0: all ok; 3: some runs failed;\n"
      "130: interrupted. See docs/sweep.md");
  opts.add_options()("help,h", "this help")("plan,p", po::value(&plan_path), "sweep plan (CSV or INI)")(
      "out,o", po::value(&out), "output folder (sweep.h5, sweep.csv; DEM: work/<run_id>/)")(
      "jobs,j", po::value(&jobs), "local worker threads (default: the cores this process may use, or RSTDEM_CORES; ignored under MPI)")(
      "retry-failed", po::bool_switch(&retry), "rerun runs stored as failed")(
      "model,m", po::value(&model), "analytic:FILE: the analytic stand-in evaluator (docs/calibration.md)")(
      "config,c", po::value(&config), "DEM scenario config: each run is a DEM replay (docs/replay.md)")(
      "test,t", po::value(&tests)->multitoken(), "test plan INI(s) or raw exports: the conditions of every run")(
      "mpi", "initialise MPI even when no launcher is detected")("quiet,q", "no progress line");
  po::variables_map vm;
  const std::vector<std::string> overrides = ini::parse_tool_command_line(argc, argv, opts, vm);
  if (vm.count("help")) {
    if (rank == 0) std::cout << opts << "\n";
    return 0;
  }
  quiet = vm.count("quiet") > 0;
  if (plan_path.empty() || out.empty() || tests.empty() || model.empty() == config.empty())
    throw std::runtime_error("need --plan, --out, --test and exactly one of --model analytic:FILE or --config C");
  SweepOptions opt;
  opt.jobs = jobs;
  opt.retry_failed = retry;
  opt.progress = !quiet;
  opt.interrupt = &g_sweep_interrupt;
  SweepJob job;
  if (!model.empty()) {
    const std::string prefix = "analytic:";
    if (model.rfind(prefix, 0) != 0) throw std::runtime_error("--model: expected analytic:FILE");
    if (!overrides.empty()) throw std::runtime_error("unknown option " + overrides.front() + " (overrides need --config)");
    job = analytic_sweep_job(model.substr(prefix.size()), tests);
    if (rank == 0 && !quiet) std::cerr << "model: analytic stand-in (" << AnalyticCellEvaluator().description() << ")\n";
  } else {
    job = dem_sweep_job(config, overrides, tests, fs::path(out) / "work", &g_sweep_interrupt);
  }
  opt.task_description = job.description;
  const SweepPlan plan = read_sweep_plan(plan_path, job.conditions);
  std::signal(SIGINT, sweep_on_signal);
  std::signal(SIGTERM, sweep_on_signal);
  const SweepSummary s = run_sweep(plan, fs::path(out) / "sweep.h5", job.task, opt);
  if (!s.is_master) return 0;
  write_sweep_csv(plan, s, fs::path(out) / "sweep.csv");
  std::printf("sweep %s: %zu runs, %zu computed now, %zu already stored, %zu failed; %s/{sweep.h5,sweep.csv}\n",
              plan.name.c_str(), s.n_planned, s.n_computed, s.n_skipped, s.n_failed, out.c_str());
  for (const auto& [id, r] : s.results)
    if (r.status == RunStatus::failed) std::printf("failed %s: %s\n", id.c_str(), r.error.c_str());
  if (s.interrupted) {
    std::fprintf(stderr, "sweep interrupted; rerun the same command to resume\n");
    return 130;
  }
  return s.n_failed > 0 ? 3 : 0;
}
}  // namespace

int cmd_sweep(int argc, char** argv) {
  bool want_mpi = launched_by_mpi();
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--mpi") want_mpi = true;
  if (!want_mpi) return sweep_main(argc, argv, 0);
  check_leaks_now_not_at_exit();  // the sanitizer build: an MPI rank's leaks are Open MPI's (common/leak_check.hpp)
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  int rc = 1;
  try {
    rc = sweep_main(argc, argv, rank);
  } catch (const std::exception& e) {
    std::cerr << "rstdem sweep (rank " << rank << "): error: " << e.what() << "\n";
    // Other ranks may be blocked waiting for this one; a clean MPI_Finalize could hang.
    if (size > 1) MPI_Abort(MPI_COMM_WORLD, 1);
    rc = 1;
  }
  MPI_Finalize();
  return rc;
}

}  // namespace rstdem::pipeline
