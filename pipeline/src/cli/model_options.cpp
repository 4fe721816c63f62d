#include "model_options.hpp"

namespace rstdem::pipeline::cli {
namespace po = boost::program_options;

void add_model_options(po::options_description& opts, ModelArgs& a) {
  opts.add_options()("model", po::value(&a.model),
                     "analytic:FILE (closed-form stand-in) | dem:CONFIG or CONFIG.ini (DEM replay; `--section.key VALUE` "
                     "overrides apply to every replay) | liggghts:CONFIG_OR_DECK (each run an exported LIGGGHTS deck, "
                     "docs/liggghts.md; DECK = a folder of rstdem export liggghts: its config and overrides)")(
      "liggghts-ranks", po::value(&a.liggghts_ranks)->default_value(1),
      "liggghts model: MPI ranks per LIGGGHTS run (mpirun -np N)")(
      "free", po::value(&a.free)->composing(), "free parameter KEY:LOWER:UPPER[:log] (repeatable; default: friction "
                                                "and surface energy)")(
      "jobs,j", po::value(&a.jobs), "DEM: replay groups run concurrently (default: the cores this process may use, or RSTDEM_CORES)")(
      "settle-travel-factor", po::value(&a.settle_travel_factor)->default_value(3.0),
      "DEM: a replay whose preshear does not settle within procedure.preshear_max_displacement_m is replayed with "
      "the limit times this factor; one that still does not settle is left out of the fits with its reason (1 = no "
      "rerun)")(
      "keep-unsettled", po::bool_switch(&a.keep_unsettled),
      "DEM: use a replay that did not settle (after the rerun) in the fits, counted and warned about, instead of "
      "leaving it out (for small cells whose tau fluctuates beyond the steady-state criterion at any travel)")(
      "model-seeds", po::value(&a.model_seeds),
      "DEM: seeds used to measure the model's packing scatter, added to the weights (default 3; 0 = none)")(
      "budget", po::value(&a.budget), "GP calibration: model evaluations per fit (default: analytic 40, DEM 14)")(
      "force-lm", po::bool_switch(&a.force_lm), "allow least squares (lm) through the DEM replay, whose chaotic "
                                                 "response defeats finite differences (refused otherwise)");
}

}  // namespace rstdem::pipeline::cli
