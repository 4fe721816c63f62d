#include "rstdem/pipeline/compare/compare.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace rstdem::pipeline {

using nlohmann::json;

namespace {
bool same(double a, double b) { return std::abs(a - b) <= 1e-6 * std::max({1.0, std::abs(a), std::abs(b)}); }
bool same_moisture(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || same(*a, *b));
}

std::optional<double> opt_num(const json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return std::nullopt;
  return j[key].get<double>();
}
std::optional<Interval> opt_ci(const json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 2 || j[key][0].is_null() || j[key][1].is_null())
    return std::nullopt;
  return Interval{j[key][0].get<double>(), j[key][1].get<double>()};
}
std::string num(double v) {
  std::ostringstream os;
  os << std::setprecision(10) << v;
  return os.str();
}
json opt_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
json ci_json(const std::optional<Interval>& v) { return v ? json::array({v->low, v->high}) : json(nullptr); }
}  // namespace

std::string condition_label(double t_h, double sigma_pre_Pa, double sigma_sh_Pa) {
  TestCondition c;
  c.consolidation_time_h = t_h;
  c.sigma_pre_Pa = sigma_pre_Pa;
  c.sigma_sh_Pa = sigma_sh_Pa;
  return c.label();
}

const std::vector<std::string>& compared_quantities() {
  static const std::vector<std::string> q = {"tau_c_Pa", "phi_lin_deg", "sigma_c_Pa", "ff_c"};
  return q;
}

namespace {
void finish_row(PointComparison& r, const StdFloor& floor) {
  r.s_norm = normalising_std(r.measured, r.measured_std, floor);
  if (!r.model) return;
  r.residual = r.measured - *r.model;
  r.normalised_residual = r.residual / r.s_norm;
  if (r.ci80) r.outside_ci80 = !r.ci80->contains(*r.model);
  if (r.ci95) r.outside_ci95 = !r.ci95->contains(*r.model);
}
}  // namespace

ErrorMetrics metrics(const std::vector<PointComparison>& rows) {
  ErrorMetrics m;
  double ss = 0, ssn = 0;
  for (const auto& r : rows) {
    if (!r.model) continue;
    ++m.n;
    ss += r.residual * r.residual;
    ssn += r.normalised_residual * r.normalised_residual;
    if (r.outside_ci80) {
      ++m.n_ci80;
      m.n_outside_ci80 += *r.outside_ci80;
    }
    if (r.outside_ci95) {
      ++m.n_ci95;
      m.n_outside_ci95 += *r.outside_ci95;
    }
  }
  if (m.n) {
    m.rmse = std::sqrt(ss / m.n);
    m.nrmse = std::sqrt(ssn / m.n);
  }
  if (m.n_ci80) m.fraction_outside_ci80 = double(m.n_outside_ci80) / m.n_ci80;
  if (m.n_ci95) m.fraction_outside_ci95 = double(m.n_outside_ci95) / m.n_ci95;
  return m;
}

Comparison compare_points(const std::vector<MeasuredPoint>& measured, const std::vector<std::optional<double>>& model) {
  if (measured.size() != model.size()) throw std::invalid_argument("compare_points: size mismatch");
  Comparison c;
  const StdFloor floor = default_floor("tau_sh_Pa");
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const auto& m = measured[i];
    PointComparison r;
    r.label = m.condition.label();
    r.consolidation_time_h = m.condition.consolidation_time_h;
    r.sigma_pre_Pa = m.condition.sigma_pre_Pa;
    r.sigma_sh_Pa = m.condition.sigma_sh_Pa;
    r.moisture_wt_pct = m.condition.moisture_wt_pct;
    r.measured = m.mean_Pa;
    r.measured_std = m.std_Pa;
    r.ci80 = m.ci80_Pa;
    r.ci95 = m.ci95_Pa;
    r.model = model[i];
    finish_row(r, floor);
    if (!r.model) c.unmatched_measured.push_back(r.label);
    c.points.push_back(r);
  }
  c.shear = metrics(c.points);
  return c;
}

double nrmse(const std::vector<MeasuredPoint>& measured, const std::vector<double>& model) {
  std::vector<std::optional<double>> m(model.begin(), model.end());
  return compare_points(measured, m).shear.nrmse;
}

Comparison compare_summaries(const AnalysisSummary& measured, const AnalysisSummary& model) {
  std::vector<std::optional<double>> values(measured.shear_points.size());
  std::vector<std::optional<double>> model_std(measured.shear_points.size());
  std::vector<bool> model_used(model.shear_points.size(), false);
  for (std::size_t i = 0; i < measured.shear_points.size(); ++i) {
    const auto& ma = measured.shear_points[i];
    const auto& a = ma.condition;
    // same conditions (the storage stress too, where both give it); among several model samples, the same name
    std::optional<std::size_t> pick;
    for (std::size_t k = 0; k < model.shear_points.size(); ++k) {
      const auto& mb = model.shear_points[k];
      const auto& b = mb.condition;
      const bool storage_ok = a.consolidation_time_h == 0 || !ma.storage_stress_given || !mb.storage_stress_given ||
                              same(a.storage_stress_Pa, b.storage_stress_Pa);
      if (same(a.consolidation_time_h, b.consolidation_time_h) && same(a.sigma_pre_Pa, b.sigma_pre_Pa) &&
          same(a.sigma_sh_Pa, b.sigma_sh_Pa) && same_moisture(a.moisture_wt_pct, b.moisture_wt_pct) && storage_ok &&
          (!pick || (b.sample == a.sample && model.shear_points[*pick].condition.sample != a.sample)))
        pick = k;
    }
    if (pick) {
      values[i] = model.shear_points[*pick].mean_Pa;
      model_std[i] = model.shear_points[*pick].std_Pa;
      model_used[*pick] = true;
    }
  }
  Comparison c = compare_points(measured.shear_points, values);
  for (std::size_t i = 0; i < c.points.size(); ++i) c.points[i].model_std = model_std[i];
  for (std::size_t k = 0; k < model.shear_points.size(); ++k)
    if (!model_used[k]) c.unmatched_model.push_back(model.shear_points[k].condition.label());
  c.warnings = measured.warnings;
  for (const auto& w : model.warnings) c.warnings.push_back("model: " + w);

  for (const auto& q : compared_quantities()) {
    std::vector<PointComparison> rows;
    for (const auto& g : measured.derived) {
      if (g.quantity != q) continue;
      PointComparison r;
      r.quantity = q;
      r.consolidation_time_h = g.consolidation_time_h;
      r.sigma_pre_Pa = g.sigma_pre_Pa;
      r.moisture_wt_pct = g.moisture_wt_pct;
      r.label = "t" + num(g.consolidation_time_h) + "h_pre" + num(g.sigma_pre_Pa) + "Pa" +
                (g.moisture_wt_pct ? "_w" + num(*g.moisture_wt_pct) + "wt%" : std::string()) + ":" + q;
      if (!g.mean) {
        c.warnings.push_back("measured " + r.label + " is null, not compared");
        continue;
      }
      r.measured = *g.mean;
      r.measured_std = g.std;
      r.ci80 = g.ci80;
      r.ci95 = g.ci95;
      for (const auto& h : model.derived)
        if (h.quantity == q && same(h.consolidation_time_h, g.consolidation_time_h) && same(h.sigma_pre_Pa, g.sigma_pre_Pa) &&
            same_moisture(h.moisture_wt_pct, g.moisture_wt_pct)) {
          r.model = h.mean;
          r.model_std = h.std;
        }
      finish_row(r, default_floor(q));
      if (!r.model) c.unmatched_measured.push_back(r.label);
      rows.push_back(r);
    }
    if (!rows.empty()) c.derived_metrics[q] = metrics(rows);
    c.derived.insert(c.derived.end(), rows.begin(), rows.end());
  }
  return c;
}

namespace {
json row_json(const PointComparison& r) {
  return {{"condition", r.label},
          {"quantity", r.quantity},
          {"consolidation_time_h", r.consolidation_time_h},
          {"sigma_pre_Pa", r.sigma_pre_Pa},
          {"sigma_sh_Pa", r.quantity == "tau_sh_Pa" ? json(r.sigma_sh_Pa) : json(nullptr)},
          {"moisture_wt_pct", opt_json(r.moisture_wt_pct)},
          {"measured", r.measured},
          {"measured_std", opt_json(r.measured_std)},
          {"ci80", ci_json(r.ci80)},
          {"ci95", ci_json(r.ci95)},
          {"model", opt_json(r.model)},
          {"model_std", opt_json(r.model_std)},
          {"residual", r.model ? json(r.residual) : json(nullptr)},
          {"normalising_std", r.s_norm},
          {"normalised_residual", r.model ? json(r.normalised_residual) : json(nullptr)},
          {"outside_ci80", r.outside_ci80 ? json(*r.outside_ci80) : json(nullptr)},
          {"outside_ci95", r.outside_ci95 ? json(*r.outside_ci95) : json(nullptr)}};
}
json metrics_json(const ErrorMetrics& m) {
  return {{"n_matched", m.n},           {"rmse", m.rmse},
          {"nrmse", m.nrmse},           {"n_with_ci80", m.n_ci80},
          {"n_outside_ci80", m.n_outside_ci80}, {"fraction_outside_ci80", m.n_ci80 ? json(m.fraction_outside_ci80) : json(nullptr)},
          {"n_with_ci95", m.n_ci95},    {"fraction_outside_ci95", m.n_ci95 ? json(m.fraction_outside_ci95) : json(nullptr)}};
}
}  // namespace

json to_json(const Comparison& c) {
  json j;
  j["definitions"] = {
      {"residual", "measured - model"},
      {"normalising_std", "s_i = max(replicate std, 2 % of |measured mean|, absolute floor: 1 Pa, 0.1 deg, 0.01 for ff_c)"},
      {"nrmse", "sqrt(mean((residual_i / s_i)^2)) over matched rows"},
      {"fraction_outside_ci80", "matched rows with a known 80 % CI whose model value lies outside it / those rows"}};
  j["shear_points"] = json::array();
  for (const auto& r : c.points) j["shear_points"].push_back(row_json(r));
  j["derived"] = json::array();
  for (const auto& r : c.derived) j["derived"].push_back(row_json(r));
  j["metrics"]["shear_points"] = metrics_json(c.shear);
  for (const auto& [q, m] : c.derived_metrics) j["metrics"]["derived"][q] = metrics_json(m);
  j["unmatched"] = {{"measured_without_model", c.unmatched_measured}, {"model_without_measurement", c.unmatched_model}};
  j["warnings"] = c.warnings;
  return j;
}

void write_comparison(const Comparison& c, const std::filesystem::path& out, const json& provenance) {
  std::filesystem::create_directories(out);
  json j = to_json(c);
  if (!provenance.is_null()) j["provenance"] = provenance;
  {
    std::ofstream f(out / "comparison.json");
    if (!f) throw std::runtime_error("cannot write " + (out / "comparison.json").string());
    f << std::setw(2) << j << "\n";
  }
  std::ofstream f(out / "comparison.csv");
  if (!f) throw std::runtime_error("cannot write " + (out / "comparison.csv").string());
  f << "condition,consolidation_time_h,sigma_sh_Pa,measured_Pa,ci80_low_Pa,ci80_high_Pa,model_Pa,"
       "sigma_pre_Pa,measured_std_Pa,residual_Pa,normalised_residual,outside_ci80,moisture_wt_pct\n";
  auto o = [](const std::optional<double>& v) { return v ? num(*v) : std::string(); };
  for (const auto& r : c.points) {
    f << r.label << ',' << num(r.consolidation_time_h) << ',' << num(r.sigma_sh_Pa) << ',' << num(r.measured) << ','
      << (r.ci80 ? num(r.ci80->low) : "") << ',' << (r.ci80 ? num(r.ci80->high) : "") << ',' << o(r.model) << ','
      << num(r.sigma_pre_Pa) << ',' << o(r.measured_std) << ',' << (r.model ? num(r.residual) : "") << ','
      << (r.model ? num(r.normalised_residual) : "") << ','
      << (r.outside_ci80 ? (*r.outside_ci80 ? "1" : "0") : "") << ',' << o(r.moisture_wt_pct) << '\n';
  }
}

Comparison compare_stage(const std::filesystem::path& measured, const std::filesystem::path& model,
                         const std::filesystem::path& out_dir) {
  const auto c = compare_summaries(read_summary(measured), read_summary(model));
  write_comparison(c, out_dir, {{"tool", "rstdem compare"}, {"measured", measured.string()}, {"model", model.string()}});
  std::cout << "shear points: " << c.shear.n << " matched, " << c.unmatched_measured.size()
            << " measured rows without model value; RMSE " << c.shear.rmse << " Pa, NRMSE " << c.shear.nrmse
            << ", outside 80 % CI " << c.shear.n_outside_ci80 << "/" << c.shear.n_ci80 << "\n";
  for (const auto& u : c.unmatched_measured) std::cout << "  unmatched: " << u << "\n";
  return c;
}

}  // namespace rstdem::pipeline
