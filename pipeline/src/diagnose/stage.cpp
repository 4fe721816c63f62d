// The diagnose stage (diagnose/stage.hpp).
#include "rstdem/pipeline/diagnose/stage.hpp"

#include <iostream>

#include "rstdem/common/atomic_file.hpp"
#include "rstdem/pipeline/calibrate/stage.hpp"

namespace rstdem::pipeline {
using nlohmann::json;

json diagnose_stage(ModelSpec& m, const DiagnoseStageOptions& o) {
  const std::string calibrator = o.calibrator.empty() ? (m.dem ? "gp" : "lm") : o.calibrator;
  if (calibrator != "lm" && calibrator != "gp") throw std::runtime_error("--calibrator: lm | gp");
  if (calibrator == "lm") require_smooth_model(m, "--calibrator lm");
  DiagnoseOptions opt = o.diagnose;
  if (opt.max_changes < 1) throw std::invalid_argument("--max-changes must be >= 1");
  if (opt.held_out_seed < 0) throw std::invalid_argument("--held-out-seed must be >= 0");
  if (opt.held_out_seeds < 1) throw std::invalid_argument("--held-out-seeds must be >= 1");
  opt.use_gp = calibrator == "gp";
  opt.gp.max_evaluations = m.gp_budget;
  auto pts = read_summary(o.measured).shear_points;
  require_fit_points(pts, o.measured);
  const double scatter = apply_model_scatter(m, pts);
  const auto d = diagnose(*m.ev, pts, m.free, m.params, m.registry, opt);
  std::cout << "model: " << m.label << "\nverdict: " << d.verdict << (d.effect ? " (" + *d.effect + ")" : "") << "\n";
  for (const auto& c : d.ranking) std::cout << "  " << c.effect << ": " << c.sentence << "\n";
  for (const auto& t : d.next_tests) std::cout << "  next test: " << t.sentence << "\n";
  std::cout << "DEM-equivalent runs: " << d.n_dem_runs << "\n";
  json j = to_json(d);
  j["evaluator"] = m.label;
  j["model_scatter_rel"] = scatter;
  // each proposed test as a plan file: `rstdem synth|replay --test` runs it, a lab can measure it
  for (std::size_t k = 0; k < d.next_tests.size(); ++k) {
    const std::string name = "next_test_" + std::to_string(k + 1);
    const auto text = plan_text(d.next_tests[k].conditions, name);
    if (!text) continue;
    const auto path = o.out / "next-tests" / (name + ".ini");
    std::filesystem::create_directories(path.parent_path());
    write_file_atomically(path, "# proposed by rstdem diagnose: " + d.next_tests[k].sentence + "\n" + *text);
    j["next_tests"][k]["plan"] = path.string();
  }
  add_dem_runs(m, j);
  write_json_file(o.out / "diagnosis.json", j);
  return j;
}

}  // namespace rstdem::pipeline
