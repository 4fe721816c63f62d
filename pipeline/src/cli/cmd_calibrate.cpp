// rstdem calibrate / rstdem diagnose: calibration and model-discrepancy diagnosis against `rstdem analyse` output.
// The model is the DEM replay (--model dem:CONFIG) or the analytic stand-in (--model analytic:FILE), labelled in
// every output (model_spec.hpp).
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <iomanip>
#include <iostream>
#include <set>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "model_spec.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/pipeline/calibrate/calibrate.hpp"
#include "rstdem/pipeline/calibrate/refit.hpp"
#include "rstdem/pipeline/diagnose/diagnose.hpp"

namespace rstdem::pipeline {

namespace {
namespace po = boost::program_options;
using nlohmann::json;

using cli::ModelSpec;
using cli::load_model;

// "name = value +- Laplace std unit", and the surrogate's posterior mean and std where the GP gives one.
void print_parameter(const CalibratedParameter& p) {
  std::cout << p.name << " = " << p.value << " +- " << p.std.value_or(0) << " " << p.unit;
  if (p.posterior_std) std::cout << "  (surrogate posterior " << *p.posterior_mean << " +- " << *p.posterior_std << ")";
  std::cout << "\n";
}

void write_json(const std::filesystem::path& p, const json& j) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream f(p);
  if (!f) throw std::runtime_error("cannot write " + p.string());
  f << std::setw(2) << j << "\n";
}

// DEM run health: how many distinct replays the fit used, how many were replayed with the longer preshear
// travel (adaptive preshear) and how many still had an unsettled preshear (excluded from the fits)
void add_dem_runs(const cli::ModelSpec& m, json& j) {
  if (!m.dem) return;
  const std::size_t bad = m.dem->runs_preshear_not_steady(), off = m.dem->runs_stress_off_target();
  j["dem_runs"] = {{"distinct", m.dem->distinct_runs()}, {"preshear_rerun", m.dem->runs_preshear_rerun()},
                   {"preshear_not_steady", bad}, {"stress_off_target", off}, {"without_peak", m.dem->runs_without_peak()},
                   {"preshear_travel_limit_m", m.dem->preshear_travel_limit_m()},
                   {"settle_travel_factor", m.dem->settle_travel_factor()}};
  if (off)
    std::cerr << "warning: in " << off << " of " << m.dem->distinct_runs() << " DEM replays the lid servo did not hold a "
              << "target normal stress where tau is read (their tau belongs to another normal stress)\n";
  if (bad)
    std::cerr << "warning: " << bad << " of " << m.dem->distinct_runs() << " DEM replays did not reach a steady preshear "
              << "even with the longer travel limit; their evaluations were left out of the fits (see the [dem] lines "
              << "and \"excluded_evaluations\"; docs/calibration.md, Limits)\n";
}

// a fit needs points: say where they went instead of failing later on empty vectors
void require_points(const std::vector<MeasuredPoint>& pts, const std::string& measured) {
  if (pts.empty())
    throw std::invalid_argument((std::filesystem::path(measured) / "summary.json").string() +
                                ": shear_points: no measured shear points (every trial excluded? see qc.csv there)");
  require_replayable(pts, (std::filesystem::path(measured) / "summary.json").string());
}

std::vector<double> split_doubles(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) v.push_back(std::stod(tok));
  return v;
}
}  // namespace

int cmd_calibrate(int argc, char** argv) {
  std::string measured, model, out, method = "gp", kpi = "1600,3200", xlev = "0.1,0.2,0.4,0.6,0.8,1.0", ylev = "2,4,6,8,10";
  bool per_time = false;
  cli::ModelArgs margs;
  std::vector<std::string> with;
  po::options_description opts("rstdem calibrate: fit model parameters to measured shear points\noptions");
  opts.add_options()("help,h", "this help")("measured", po::value(&measured), "DIR of `rstdem analyse` (summary.json)")(
      "with", po::value(&with)->composing(), "EFFECT (repeatable): refit with the effect's parameter free and report the "
                                            "error before and after (registry names: rstdem diagnose --help)")(
      "out", po::value(&out), "output DIR (calibration.json; grid: contour.json)")(
      "method", po::value(&method), "gp (GP surrogate + expected improvement, default) | grid (Kalpoe 2024) | lm (direct least squares)")(
      "per-time", po::bool_switch(&per_time), "gp/lm: one parameter set per consolidation time (as the thesis)")(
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
  auto m = load_model(margs, overrides, out);
  if (method == "lm") cli::require_smooth_model(m, margs, "--method lm");
  const auto summary = read_summary(measured);
  require_points(summary.shear_points, measured);
  auto pts = with_pooled_std(summary.shear_points);
  std::cout << "model: " << m.label << "\n";
  json result;
  const double scatter = cli::apply_model_scatter(m, pts);
  GpCalibrationOptions gpo;
  gpo.max_evaluations = m.gp_budget;
  if (!with.empty()) {
    if (method == "grid") throw std::runtime_error("--with: use --method gp or lm");
    RefitOptions ro;
    ro.use_gp = method != "lm";
    ro.gp = gpo;
    const auto w = calibrate_with_effects(*m.ev, pts, m.free, m.params, m.registry, with, ro);
    const CalibrationResult& before = w.before;
    const CalibrationResult& after = w.after.fit;
    result = to_json(after);
    result["effects"] = with;
    json held = json::array();
    for (const auto& h : w.after.held) held.push_back({{"key", h.key}, {"value", h.value}, {"reason", h.reason}});
    result["held_parameters"] = held;
    result["at_bounds"] = w.after.at_bounds;
    result["compensations"] = w.after.compensations;
    result["nrmse_before"] = before.nrmse_after;
    result["nrmse_after"] = after.nrmse_after;
    result["n_dem_runs"] = m.ev->n_runs();
    result["before"] = to_json(before);
    result["evaluator"] = m.label;
    result["model_scatter_rel"] = scatter;
    std::cout << "effects: ";
    for (const auto& w : with) std::cout << w << " ";
    std::cout << "\n";
    for (const auto& p : after.parameters) print_parameter(p);
    std::cout << "nrmse without -> with: " << before.nrmse_after << " -> " << after.nrmse_after << "\n";
    for (const auto& h : w.after.held) std::cout << "held: " << h.key << " = " << h.value << " (" << h.reason << ")\n";
    for (const auto& a : w.after.at_bounds) std::cout << "at a bound: " << a << "\n";
    for (const auto& c : w.after.compensations) std::cout << "note: " << c << "\n";
    std::cout << "DEM-equivalent runs: " << m.ev->n_runs() << "\n";
    add_dem_runs(m, result);
    write_json(std::filesystem::path(out) / "calibration.json", result);
    return 0;
  }
  result["evaluator"] = m.label;
  result["model_scatter_rel"] = scatter;
  if (method == "grid") {
    if (m.free.size() != 2) throw std::runtime_error("grid method needs exactly two free parameters");
    const auto ks = split_doubles(kpi);
    if (ks.size() != 2) throw std::runtime_error("--kpi-sigma-sh needs two values");
    std::map<double, std::vector<double>> targets;
    double sigma_pre = 0;
    for (double s : ks)
      for (const auto& p : summary.shear_points)
        if (std::abs(p.condition.sigma_sh_Pa - s) < 1e-6 * s) {
          targets[p.condition.consolidation_time_h].push_back(p.mean_Pa);
          sigma_pre = p.condition.sigma_pre_Pa;
        }
    std::vector<TestCondition> cond;
    for (double s : ks) {
      TestCondition c;
      c.sigma_pre_Pa = sigma_pre;
      c.sigma_sh_Pa = s;
      cond.push_back(c);
    }
    for (auto it = targets.begin(); it != targets.end();)
      it = it->second.size() == 2 ? std::next(it) : targets.erase(it);
    const auto g = evaluate_grid(*m.ev, m.params, {m.free[0].name, split_doubles(xlev)}, {m.free[1].name, split_doubles(ylev)}, cond);
    const auto res = grid_intersections(g, targets);
    std::size_t sel = 0;
    for (std::size_t i = 0; i < res.size(); ++i)
      if (!res[i].intersections.empty()) sel = i;
    write_json(std::filesystem::path(out) / "contour.json", contour_json(g, res, sel));
    result["method"] = "thesis_grid (full grid, bilinear contours, iso-line intersection; Kalpoe 2024)";
    result["n_dem_runs"] = g.n_dem_runs;
    result["effects"] = json::array();
    result["per_time"] = json::array();
    std::map<std::string, std::array<double, 2>> two;
    std::vector<double> t_known;
    for (const auto& r : res) {
      json t = {{"consolidation_time_h", r.consolidation_time_h}, {"status", r.intersections.empty() ? "no intersection" : "intersection"}};
      t["intersections"] = json::array();
      for (const auto& p : r.intersections) t["intersections"].push_back({{m.free[0].name, p[0]}, {m.free[1].name, p[1]}});
      result["per_time"].push_back(t);
      std::cout << "t = " << r.consolidation_time_h << " h: " << (r.intersections.empty() ? "no intersection" : "") ;
      for (const auto& p : r.intersections) std::cout << "(" << p[0] << ", " << p[1] << ") ";
      std::cout << "\n";
      if (r.consolidation_time_h > 0 && r.intersections.size() == 1 && t_known.size() < 2) {
        two[m.free[0].name][t_known.size()] = r.intersections[0][0];
        two[m.free[1].name][t_known.size()] = r.intersections[0][1];
        t_known.push_back(r.consolidation_time_h);
      }
    }
    // zeta extrapolation to t = 0 when the 0 h iso-lines do not cross (thesis section 4.4)
    if (targets.size() == 3 && targets.begin()->first == 0.0 && res.front().intersections.empty() && t_known.size() == 2) {
      std::vector<double> times;
      std::vector<std::vector<double>> series(2);
      for (const auto& [t, v] : targets) {
        times.push_back(t);
        series[0].push_back(v[0]);
        series[1].push_back(v[1]);
      }
      const auto z = zeta_extrapolation(times, series, two, {t_known[0], t_known[1]});
      json zj = {{"zeta_per_stress", z.zeta_per_stress}, {"zeta_mean", z.zeta_mean}};
      for (const auto& [k, v] : z.value_at_t0) zj["value_at_t0"][k] = v;
      for (const auto& [k, q] : z.relation) zj["relation"][k] = {{"a", q.a}, {"b", q.b}, {"c", q.c}, {"form", "a t^2 + b t + c, t in h"}};
      result["zeta_extrapolation"] = zj;
    }
    result["parameters"] = json::array();
    for (std::size_t j = 0; j < 2; ++j) result["parameters"].push_back({{"name", m.free[j].name}, {"unit", m.free[j].unit}});
  } else {
    auto run = [&](const std::vector<MeasuredPoint>& sub) {
      return method == "lm" ? calibrate_least_squares(*m.ev, sub, m.free, m.params) : calibrate_gp(*m.ev, sub, m.free, m.params, gpo);
    };
    if (method != "gp" && method != "lm") throw std::runtime_error("--method: gp | grid | lm");
    if (per_time) {
      std::set<double> times;
      for (const auto& p : pts) times.insert(p.condition.consolidation_time_h);
      result["per_time"] = json::array();
      for (double t : times) {
        std::vector<MeasuredPoint> sub;
        for (const auto& p : pts)
          if (p.condition.consolidation_time_h == t) sub.push_back(p);
        auto r = to_json(run(sub));
        r["consolidation_time_h"] = t;
        result["per_time"].push_back(r);
      }
      result["method"] = method + " per consolidation time";
      result["n_dem_runs"] = m.ev->n_runs();
    } else {
      const auto r = run(pts);
      const json e = result["evaluator"];
      result = to_json(r);
      result["evaluator"] = e;
      result["model_scatter_rel"] = scatter;
      for (const auto& p : r.parameters) print_parameter(p);
      std::cout << "nrmse " << r.nrmse_before << " -> " << r.nrmse_after << ", collinearity index " << r.collinearity_index << "\n";
    }
  }
  std::cout << "DEM-equivalent runs: " << m.ev->n_runs() << "\n";
  add_dem_runs(m, result);
  write_json(std::filesystem::path(out) / "calibration.json", result);
  return 0;
}

int cmd_diagnose(int argc, char** argv) {
  std::string measured, out, calibrator;
  std::size_t max_changes = DiagnoseOptions{}.max_changes;
  int held_out_seed = 0, held_out_seeds = 1;
  cli::ModelArgs margs;
  po::options_description opts("rstdem diagnose: which physical effect does the misfit point to?\noptions");
  opts.add_options()("help,h", "this help")("measured", po::value(&measured), "DIR of `rstdem analyse` (summary.json)")(
      "out", po::value(&out), "output DIR (diagnosis.json)")(
      "max-changes", po::value(&max_changes)->default_value(max_changes),
      "changes accepted one after the other (each refitted over the ones before; 1 = the first change only)")(
      "calibrator", po::value(&calibrator), "lm (least squares through the evaluator; analytic default) | gp (GP surrogate: "
                                            "far fewer runs; DEM default)")(
      "held-out-seed", po::value(&held_out_seed)->default_value(0),
      "DEM: evaluate the best fits with and without each change again on this packing seed and credit the changes "
      "there (0 = off; docs/calibration.md, Evidence)")(
      "held-out-seeds", po::value(&held_out_seeds)->default_value(1),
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
  auto m = load_model(margs, overrides, out);
  if (calibrator.empty()) calibrator = m.dem ? "gp" : "lm";
  if (calibrator != "lm" && calibrator != "gp") throw std::runtime_error("--calibrator: lm | gp");
  if (calibrator == "lm") cli::require_smooth_model(m, margs, "--calibrator lm");
  DiagnoseOptions opt;
  if (max_changes < 1) throw std::invalid_argument("--max-changes must be >= 1");
  opt.max_changes = max_changes;
  if (held_out_seed < 0) throw std::invalid_argument("--held-out-seed must be >= 0");
  opt.held_out_seed = held_out_seed;
  if (held_out_seeds < 1) throw std::invalid_argument("--held-out-seeds must be >= 1");
  opt.held_out_seeds = held_out_seeds;
  opt.use_gp = calibrator == "gp";
  opt.gp.max_evaluations = m.gp_budget;
  auto pts = read_summary(measured).shear_points;
  require_points(pts, measured);
  const double scatter = cli::apply_model_scatter(m, pts);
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
    const auto path = std::filesystem::path(out) / "next-tests" / (name + ".ini");
    std::filesystem::create_directories(path.parent_path());
    std::ofstream(path) << "# proposed by rstdem diagnose: " << d.next_tests[k].sentence << "\n" << *text;
    j["next_tests"][k]["plan"] = path.string();
  }
  add_dem_runs(m, j);
  write_json(std::filesystem::path(out) / "diagnosis.json", j);
  return 0;
}

}  // namespace rstdem::pipeline
