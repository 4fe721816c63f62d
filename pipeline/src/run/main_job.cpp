// The main job (run/main_job.hpp): the stage functions in order, one output folder each.
#include "rstdem/pipeline/run/main_job.hpp"

#include <algorithm>
#include <csignal>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/calibrate/stage.hpp"
#include "rstdem/pipeline/compare/compare.hpp"
#include "rstdem/pipeline/diagnose/stage.hpp"
#include "rstdem/pipeline/replay/replay.hpp"
#include "rstdem/pipeline/report/html_report.hpp"

namespace rstdem::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
void announce(const std::string& stage, const fs::path& out) {
  std::cout << "\n== " << stage << " -> " << out.string() << std::endl;
}

// The calibrated parameters as replay overrides (17 digits: the replay runs the calibrated set exactly).
std::vector<std::string> with_parameters(std::vector<std::string> overrides, const json& calibration) {
  for (const auto& p : calibration.at("parameters")) {
    std::ostringstream os;
    os.precision(17);
    os << p.at("value").get<double>();
    overrides.insert(overrides.end(), {"--" + p.at("name").get<std::string>(), os.str()});
  }
  return overrides;
}

// SIGINT / SIGTERM handled by `h` while it lives (none: unchanged), the previous handlers restored afterwards.
class SignalsDuringReplay {
public:
  explicit SignalsDuringReplay(void (*h)(int)) : on_(h != nullptr) {
    if (on_) {
      int_ = std::signal(SIGINT, h);
      term_ = std::signal(SIGTERM, h);
    }
  }
  ~SignalsDuringReplay() {
    if (on_) {
      std::signal(SIGINT, int_);
      std::signal(SIGTERM, term_);
    }
  }
  SignalsDuringReplay(const SignalsDuringReplay&) = delete;
  SignalsDuringReplay& operator=(const SignalsDuringReplay&) = delete;

private:
  bool on_;
  void (*int_)(int) = SIG_DFL;
  void (*term_)(int) = SIG_DFL;
};

// The report reads one folder: the stages' result files are copied into out/report first.
void report(const fs::path& o) {
  const fs::path rep = o / "report";
  fs::create_directories(rep);
  for (const auto& [from, name] : std::vector<std::pair<fs::path, std::string>>{
           {o / "analysis" / "summary.json", "summary.json"}, {o / "analysis" / "qc.csv", "qc.csv"},
           {o / "analysis" / "points.csv", "points.csv"}, {o / "compare" / "comparison.csv", "comparison.csv"},
           {o / "calibration" / "calibration.json", "calibration.json"}, {o / "diagnosis" / "diagnosis.json", "diagnosis.json"}})
    if (fs::exists(from)) fs::copy_file(from, rep / name, fs::copy_options::overwrite_existing);
  if (fs::exists(o / "replay" / "summary.json"))  // its "shear_bands" (the report's shear-band section)
    fs::copy_file(o / "replay" / "summary.json", rep / "replay_summary.json", fs::copy_options::overwrite_existing);
  if (fs::exists(o / "replay" / "vtk")) {
    fs::remove_all(rep / "vtk");
    fs::copy(o / "replay" / "vtk", rep / "vtk", fs::copy_options::recursive);
  }
  ReportOptions r;
  r.dir = rep;
  if (fs::exists(o / "replay" / "curves"))
    for (const auto& e : fs::directory_iterator(o / "replay" / "curves")) r.model_curves.push_back(e.path());
  std::sort(r.model_curves.begin(), r.model_curves.end());
  if (r.model_curves.size() > 6) r.model_curves.resize(6);
  announce("report", rep);
  const ReportResult w = write_report(r);
  std::cout << "wrote " << w.file.string() << " (" << w.figures << " figures, " << w.sections_without_data.size()
            << " sections without data)\n";
}
}  // namespace

void run_main_job(const MainJobOptions& opt) {
  const fs::path o = fs::absolute(opt.out);
  fs::create_directories(o);
  ModelArgs margs = opt.model;
  margs.model = "dem:" + opt.model_config.string();
  margs.cache_dir = o / "dem-runs";  // one DEM cache for all stages (identical replays are computed once)

  AnalyseStageOptions a = opt.analyse;
  a.out = o / "analysis";
  announce("analyse", a.out);
  analyse_stage(a);

  json calibration = {{"parameters", json::array()}};
  if (opt.calibration != "none") {
    CalibrateStageOptions c;
    c.measured = a.out;
    c.out = o / "calibration";
    c.method = opt.calibration;
    ModelArgs ca = margs;
    ca.force_lm = opt.calibration == "lm";  // lm named in the run config is an explicit choice
    announce("calibrate (" + c.method + ")", c.out);
    ModelSpec m = load_model(ca, opt.model_overrides, c.out);
    calibration = calibrate_stage(m, c);
  }

  ReplayOptions ro;
  ro.out_dir = o / "replay";
  ro.interrupt = opt.interrupt;
  ro.vtk_every_samples = opt.vtk_every;
  announce("replay", ro.out_dir);
  const ReplayPlan plan = load_tests(opt.tests);
  ReplayResult replayed;
  {
    const SignalsDuringReplay s(opt.on_signal);
    replayed = replay(opt.model_config.string(), with_parameters(opt.model_overrides, calibration), plan, ro);
  }
  print_replay_table(replayed, ro.out_dir);

  announce("compare", o / "compare");
  compare_stage(a.out, ro.out_dir, o / "compare");

  if (opt.diagnose) {
    DiagnoseStageOptions d;
    d.measured = a.out;
    d.out = o / "diagnosis";
    d.diagnose.max_changes = opt.max_changes;
    announce("diagnose", d.out);
    ModelSpec m = load_model(margs, opt.model_overrides, d.out);
    diagnose_stage(m, d);
  }
  report(o);
  std::cout << "\nrun finished: report at " << (o / "report" / "report.html").string() << "\n";
}

}  // namespace rstdem::pipeline
