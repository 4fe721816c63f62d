// rstdem calibrate / rstdem diagnose: the options of calibrate_stage (calibrate/stage.hpp) and diagnose_stage
// (diagnose/stage.hpp). The model is the DEM replay (--model dem:CONFIG) or the analytic stand-in
// (--model analytic:FILE), labelled in every output (model/model_spec.hpp).
#include <iostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "model_options.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/pipeline/calibrate/stage.hpp"
#include "rstdem/pipeline/diagnose/stage.hpp"

namespace rstdem::pipeline {

namespace {
namespace po = boost::program_options;

std::vector<double> split_doubles(const std::string& s, const std::string& option) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string tok;
  try {
    while (std::getline(ss, tok, ',')) v.push_back(std::stod(tok));
  } catch (const std::exception&) {
    throw std::invalid_argument(option + " '" + s + "': expected comma-separated numbers");
  }
  return v;
}
}  // namespace

int cmd_calibrate(int argc, char** argv) {
  std::string measured, out, kpi = "1600,3200", xlev = "0.1,0.2,0.4,0.6,0.8,1.0", ylev = "2,4,6,8,10";
  CalibrateStageOptions o;
  ModelArgs margs;
  po::options_description opts("rstdem calibrate: fit model parameters to measured shear points\noptions");
  opts.add_options()("help,h", "this help")("measured", po::value(&measured), "DIR of `rstdem analyse` (summary.json)")(
      "with", po::value(&o.with)->composing(), "EFFECT (repeatable): refit with the effect's parameter free and report the "
                                              "error before and after (registry names: rstdem diagnose --help)")(
      "out", po::value(&out), "output DIR (calibration.json; grid: contour.json)")(
      "method", po::value(&o.method), "gp (GP surrogate + expected improvement, default) | grid (Kalpoe 2024) | lm (direct least squares)")(
      "per-time", po::bool_switch(&o.per_time), "gp/lm: one parameter set per consolidation time (as the thesis)")(
      "kpi-sigma-sh", po::value(&kpi), "grid: the two shear normal stresses whose iso-lines are intersected [Pa]")(
      "x-levels", po::value(&xlev), "grid: levels of the first free parameter")("y-levels", po::value(&ylev), "grid: levels of the second free parameter");
  cli::add_model_options(opts, margs);
  po::variables_map vm;
  const auto overrides = ini::parse_tool_command_line(argc, argv, opts, vm);
  if (vm.count("help")) {
    std::cout << opts << "\nSee docs/calibration.md.\n";
    return 0;
  }
  if (measured.empty() || out.empty() || margs.model.empty()) throw std::invalid_argument("need --measured, --model and --out (see --help)");
  o.measured = measured;
  o.out = out;
  o.kpi_sigma_sh_Pa = split_doubles(kpi, "--kpi-sigma-sh");
  o.x_levels = split_doubles(xlev, "--x-levels");
  o.y_levels = split_doubles(ylev, "--y-levels");
  auto m = load_model(margs, overrides, out);
  calibrate_stage(m, o);
  return 0;
}

int cmd_diagnose(int argc, char** argv) {
  std::string measured, out;
  DiagnoseStageOptions o;
  ModelArgs margs;
  po::options_description opts("rstdem diagnose: which physical effect does the misfit point to?\noptions");
  opts.add_options()("help,h", "this help")("measured", po::value(&measured), "DIR of `rstdem analyse` (summary.json)")(
      "out", po::value(&out), "output DIR (diagnosis.json)")(
      "max-changes", po::value(&o.diagnose.max_changes)->default_value(o.diagnose.max_changes),
      "changes accepted one after the other (each refitted over the ones before; 1 = the first change only)")(
      "calibrator", po::value(&o.calibrator), "lm (least squares through the evaluator; analytic default) | gp (GP surrogate: "
                                              "far fewer runs; DEM default)")(
      "held-out-seed", po::value(&o.diagnose.held_out_seed)->default_value(0),
      "DEM: evaluate the best fits with and without each change again on this packing seed and credit the changes "
      "there (0 = off; docs/calibration.md, Evidence)")(
      "held-out-seeds", po::value(&o.diagnose.held_out_seeds)->default_value(1),
      "DEM with --held-out-seed N: held-out packings per side (seeds N .. N+K-1, tau averaged over them)");
  cli::add_model_options(opts, margs);
  po::variables_map vm;
  const auto overrides = ini::parse_tool_command_line(argc, argv, opts, vm);
  if (vm.count("help")) {
    std::cout << opts << "\nRegistered effects:";
    // Safe on a temporary: EffectRegistry::effects() && returns the vector itself (effects.hpp).
    for (const auto& e : EffectRegistry::builtin().effects()) std::cout << "\n  " << e.name << ": " << e.signature;
    std::cout << "\nSee docs/calibration.md.\n";
    return 0;
  }
  if (measured.empty() || out.empty() || margs.model.empty()) throw std::invalid_argument("need --measured, --model and --out (see --help)");
  o.measured = measured;
  o.out = out;
  auto m = load_model(margs, overrides, out);
  diagnose_stage(m, o);
  return 0;
}

}  // namespace rstdem::pipeline
