// The calibrate stage (calibrate/stage.hpp): refit with effects (--with), the thesis' grid, or a GP / LM fit.
#include "rstdem/pipeline/calibrate/stage.hpp"

#include <array>
#include <cmath>
#include <iostream>
#include <map>
#include <set>

#include "rstdem/common/atomic_file.hpp"
#include "rstdem/pipeline/calibrate/calibrate.hpp"
#include "rstdem/pipeline/calibrate/refit.hpp"

namespace rstdem::pipeline {
using nlohmann::json;

void print_parameter(const CalibratedParameter& p) {
  std::cout << p.name << " = " << p.value << " +- " << p.std.value_or(0) << " " << p.unit;
  if (p.posterior_std) std::cout << "  (surrogate posterior " << *p.posterior_mean << " +- " << *p.posterior_std << ")";
  std::cout << "\n";
}

void write_json_file(const std::filesystem::path& p, const json& j) {
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  write_file_atomically(p, j.dump(2) + "\n");
}

namespace {
// --with: the fit without the effects, then with their parameters free (calibrate_with_effects).
json with_effects(ModelSpec& m, const std::vector<MeasuredPoint>& pts, const CalibrateStageOptions& o,
                  const GpCalibrationOptions& gpo, double scatter) {
  json result;
  RefitOptions ro;
  ro.use_gp = o.method != "lm";
  ro.gp = gpo;
  const auto w = calibrate_with_effects(*m.ev, pts, m.free, m.params, m.registry, o.with, ro);
  const CalibrationResult& before = w.before;
  const CalibrationResult& after = w.after.fit;
  result = to_json(after);
  result["effects"] = o.with;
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
  for (const auto& e : o.with) std::cout << e << " ";
  std::cout << "\n";
  for (const auto& p : after.parameters) print_parameter(p);
  std::cout << "nrmse without -> with: " << before.nrmse_after << " -> " << after.nrmse_after << "\n";
  for (const auto& h : w.after.held) std::cout << "held: " << h.key << " = " << h.value << " (" << h.reason << ")\n";
  for (const auto& a : w.after.at_bounds) std::cout << "at a bound: " << a << "\n";
  for (const auto& c : w.after.compensations) std::cout << "note: " << c << "\n";
  std::cout << "DEM-equivalent runs: " << m.ev->n_runs() << "\n";
  return result;
}

// Kalpoe (2024): the full grid over two free parameters, iso-lines of two measured strengths and their
// intersection, with the zeta extrapolation to t = 0 when the 0 h iso-lines do not cross.
void thesis_grid(ModelSpec& m, const AnalysisSummary& summary, const CalibrateStageOptions& o, json& result) {
  if (m.free.size() != 2) throw std::runtime_error("grid method needs exactly two free parameters");
  const auto& ks = o.kpi_sigma_sh_Pa;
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
  const auto g = evaluate_grid(*m.ev, m.params, {m.free[0].name, o.x_levels}, {m.free[1].name, o.y_levels}, cond);
  const auto res = grid_intersections(g, targets);
  std::size_t sel = 0;
  for (std::size_t i = 0; i < res.size(); ++i)
    if (!res[i].intersections.empty()) sel = i;
  write_json_file(o.out / "contour.json", contour_json(g, res, sel));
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
}

// GP or LM over all points, or one fit per consolidation time.
void fit(ModelSpec& m, const std::vector<MeasuredPoint>& pts, const CalibrateStageOptions& o,
         const GpCalibrationOptions& gpo, double scatter, json& result) {
  auto run = [&](const std::vector<MeasuredPoint>& sub) {
    return o.method == "lm" ? calibrate_least_squares(*m.ev, sub, m.free, m.params) : calibrate_gp(*m.ev, sub, m.free, m.params, gpo);
  };
  if (o.method != "gp" && o.method != "lm") throw std::runtime_error("--method: gp | grid | lm");
  if (o.per_time) {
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
    result["method"] = o.method + " per consolidation time";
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
}  // namespace

json calibrate_stage(ModelSpec& m, const CalibrateStageOptions& o) {
  if (o.method == "lm") require_smooth_model(m, "--method lm");
  if (!o.with.empty() && o.method == "grid") throw std::runtime_error("--with: use --method gp or lm");
  const auto summary = read_summary(o.measured);
  require_fit_points(summary.shear_points, o.measured);
  auto pts = with_pooled_std(summary.shear_points);
  std::cout << "model: " << m.label << "\n";
  const double scatter = apply_model_scatter(m, pts);
  GpCalibrationOptions gpo;
  gpo.max_evaluations = m.gp_budget;
  json result;
  if (!o.with.empty()) {
    result = with_effects(m, pts, o, gpo, scatter);
  } else {
    result["evaluator"] = m.label;
    result["model_scatter_rel"] = scatter;
    if (o.method == "grid")
      thesis_grid(m, summary, o, result);
    else
      fit(m, pts, o, gpo, scatter, result);
    std::cout << "DEM-equivalent runs: " << m.ev->n_runs() << "\n";
  }
  add_dem_runs(m, result);
  write_json_file(o.out / "calibration.json", result);
  return result;
}

}  // namespace rstdem::pipeline
