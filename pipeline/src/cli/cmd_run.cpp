// rstdem run --config RUN.ini --out DIR: the main job (run/main_job.hpp) from a run config's [run] section
// (docs/run.md).
#include <atomic>
#include <iostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "analyse_options.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/dem/scenarios/shear_cell.hpp"
#include "rstdem/pipeline/diagnose/diagnose.hpp"
#include "rstdem/pipeline/run/main_job.hpp"

namespace rstdem::pipeline {
namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace {
std::atomic<bool> g_run_interrupt{false};
extern "C" void run_on_signal(int) { g_run_interrupt.store(true); }

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> w;
  std::istringstream in(s);
  for (std::string t; in >> t;) w.push_back(t);
  return w;
}

po::options_description run_schema() {
  po::options_description s("[run] the main job (docs/run.md)");
  s.add_options()("run.measured", po::value<std::string>(), "raw exports or folders (space separated; relative to this file)")(
      "run.analyse_args", po::value<std::string>()->default_value(""), "extra `rstdem analyse` options")(
      "run.model", po::value<std::string>(), "DEM scenario config (relative to this file)")(
      "run.model_overrides", po::value<std::string>()->default_value(""), "`--section.key VALUE` for every replay")(
      "run.tests", po::value<std::string>()->default_value(""),
      "plans replayed for the comparison and the report (default: the measured exports)")(
      "run.calibration", po::value<std::string>()->default_value("gp"), "gp | lm (least squares, forced through the DEM: --force-lm) | none")(
      "run.free", po::value<std::string>()->default_value(""), "free parameters KEY:LOWER:UPPER[:log] (space separated)")(
      "run.budget", po::value<int>()->default_value(0), "GP evaluations per fit (0: model default)")(
      "run.model_seeds", po::value<int>()->default_value(-1), "seeds for the model's packing scatter (-1: default)")(
      "run.diagnose", po::value<bool>()->default_value(true), "run the diagnosis")(
      "run.max_changes", po::value<int>()->default_value(int(DiagnoseOptions{}.max_changes)),
      "diagnose: changes accepted one after the other (rstdem diagnose --max-changes)")(
      "run.vtk_every", po::value<int>()->default_value(0), "VTK frames of the final replay every N samples (0: none)");
  return s;
}
}  // namespace

int cmd_run(int argc, char** argv) {
  std::string config, out;
  po::options_description opts("rstdem run --config RUN.ini --out DIR: analyse -> calibrate -> replay -> compare -> "
                               "diagnose -> report\noptions");
  opts.add_options()("help,h", "this help")("config,c", po::value(&config), "run config ([run] section, docs/run.md)")(
      "out,o", po::value(&out), "output folder");
  po::variables_map vm;
  po::store(po::parse_command_line(argc, argv, opts), vm);
  po::notify(vm);
  if (vm.count("help")) {
    std::cout << opts << "\n" << run_schema() << "\n";
    return 0;
  }
  if (config.empty() || out.empty()) {
    std::cerr << opts << "\nerror: need --config and --out\n";
    return 2;
  }
  const auto cfg = ini::Config::load(config, run_schema());
  const fs::path base = fs::absolute(config).parent_path();
  auto rel = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string(); };
  auto rels = [&](const std::string& key) {
    std::vector<std::string> v;
    for (const auto& w : words(cfg.get<std::string>(key))) v.push_back(rel(w));
    return v;
  };
  if (!cfg.given("run.measured")) cfg.fail("run.measured", "required: the measured raw exports");
  if (!cfg.given("run.model")) cfg.fail("run.model", "required: the DEM scenario config");
  const auto measured = rels("run.measured");
  const std::string model = rel(cfg.get<std::string>("run.model"));
  const auto overrides = words(cfg.get<std::string>("run.model_overrides"));
  const std::string calibration = cfg.get<std::string>("run.calibration");
  if (calibration != "gp" && calibration != "lm" && calibration != "none")
    cfg.fail("run.calibration", "'" + calibration + "' is not one of: gp, lm, none");
  std::vector<std::string> tests = rels("run.tests");
  if (tests.empty()) tests = measured;

  MainJobOptions job;
  job.out = out;
  // analyse_args are `rstdem analyse` options: read by its own parser (a bad one names the option)
  std::vector<std::string> analyse_args = measured;
  analyse_args.insert(analyse_args.end(), {"--out", (fs::path(out) / "analysis").string()});
  for (const auto& w : words(cfg.get<std::string>("run.analyse_args"))) analyse_args.push_back(w);
  std::optional<AnalyseStageOptions> a;
  try {
    a = cli::parse_analyse(analyse_args);
  } catch (const std::exception& e) {
    cfg.fail("run.analyse_args", e.what());
  }
  if (!a) cfg.fail("run.analyse_args", "--help is not an analysis option");
  job.analyse = *a;
  job.model_config = model;
  job.model_overrides = overrides;
  job.model.free = words(cfg.get<std::string>("run.free"));
  job.model.budget = cfg.get<int>("run.budget");
  job.model.model_seeds = cfg.get<int>("run.model_seeds");
  job.calibration = calibration;
  job.tests.assign(tests.begin(), tests.end());
  job.vtk_every = cfg.get<int>("run.vtk_every");
  job.diagnose = cfg.get<bool>("run.diagnose");
  if (cfg.get<int>("run.max_changes") < 1) cfg.fail("run.max_changes", "must be >= 1");
  job.max_changes = std::size_t(cfg.get<int>("run.max_changes"));
  job.interrupt = &g_run_interrupt;
  job.on_signal = run_on_signal;
  try {
    run_main_job(job);
  } catch (const dem::scenarios::Interrupted& e) {
    std::cerr << "run: replay " << e.what() << "; rerun the same command to resume\n";
    return 130;
  }
  return 0;
}

}  // namespace rstdem::pipeline
