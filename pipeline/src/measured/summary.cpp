#include "rstdem/pipeline/measured/summary.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>

#include "rstdem/pipeline/calibrate/design.hpp"  // standard_normal

namespace rstdem::pipeline {

using nlohmann::json;

namespace {
std::optional<double> opt_num(const json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return std::nullopt;
  return j[key].get<double>();
}
std::optional<Interval> opt_ci(const json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 2 || j[key][0].is_null() || j[key][1].is_null())
    return std::nullopt;
  return Interval{j[key][0].get<double>(), j[key][1].get<double>()};
}
}  // namespace

StdFloor default_floor(const std::string& quantity) {
  StdFloor f;
  if (quantity.ends_with("_deg")) f.absolute = 0.1;
  else if (quantity == "ff_c" || quantity == "ff_rho") f.absolute = 0.01;
  return f;
}

double normalising_std(double mean, std::optional<double> std, const StdFloor& floor) {
  return std::max({std.value_or(0.0), floor.relative * std::abs(mean), floor.absolute});
}

AnalysisSummary parse_summary(const json& j) {
  AnalysisSummary s;
  if (!j.contains("shear_points") || !j["shear_points"].is_array())
    throw std::runtime_error("summary.json: field 'shear_points' missing or not an array");
  for (const auto& sp : j["shear_points"]) {
    MeasuredPoint p;
    p.condition.consolidation_time_h = sp.at("consolidation_time_h").get<double>();
    p.condition.sigma_pre_Pa = sp.at("sigma_pre_Pa").get<double>();
    p.condition.sigma_sh_Pa = sp.at("sigma_sh_Pa").get<double>();
    p.condition.moisture_wt_pct = opt_num(sp, "moisture_wt_pct");  // absent (older summaries) or null: not given
    if (sp.contains("sample") && sp["sample"].is_string()) p.condition.sample = sp["sample"].get<std::string>();
    if (const auto storage = opt_num(sp, "consolidation_stress_Pa")) {
      p.condition.storage_stress_Pa = *storage;
      p.storage_stress_given = true;
    }
    const json& t = sp.at("tau_sh_Pa");
    auto mean = opt_num(t, "mean");
    if (!mean) {
      s.warnings.push_back("shear point " + p.condition.label() + ": tau_sh mean is null, skipped");
      continue;
    }
    p.mean_Pa = *mean;
    p.std_Pa = opt_num(t, "std");
    p.n = t.contains("n") && !t["n"].is_null() ? t["n"].get<int>() : sp.value("n", 1);
    p.ci80_Pa = opt_ci(t, "ci80");
    p.ci95_Pa = opt_ci(t, "ci95");
    s.shear_points.push_back(p);
  }
  if (j.contains("groups") && j["groups"].is_array()) {
    for (const auto& g : j["groups"]) {
      if (!g.contains("quantities")) continue;
      for (const auto& [name, q] : g["quantities"].items()) {
        if (!q.is_object()) continue;
        GroupQuantity gq;
        gq.consolidation_time_h = g.at("consolidation_time_h").get<double>();
        gq.sigma_pre_Pa = g.at("sigma_pre_Pa").get<double>();
        gq.moisture_wt_pct = opt_num(g, "moisture_wt_pct");
        gq.quantity = name;
        gq.mean = opt_num(q, "mean");
        gq.std = opt_num(q, "std");
        gq.n = q.contains("n") && !q["n"].is_null() ? q["n"].get<int>() : 0;
        gq.ci80 = opt_ci(q, "ci80");
        gq.ci95 = opt_ci(q, "ci95");
        s.derived.push_back(gq);
      }
    }
  }
  if (j.contains("loci") && j["loci"].is_array()) {
    for (const auto& L : j["loci"]) {
      LocusDensity d;
      d.consolidation_time_h = L.at("consolidation_time_h").get<double>();
      const auto level = opt_num(L, "sigma_pre_nominal_Pa") ? opt_num(L, "sigma_pre_nominal_Pa") : opt_num(L, "sigma_pre_Pa");
      if (!level) continue;  // no preshear level: not part of a group either
      d.sigma_pre_Pa = *level;
      d.moisture_wt_pct = opt_num(L, "moisture_wt_pct");
      d.bulk_density_kg_m3 = opt_num(L, "bulk_density_kg_m3");
      s.loci.push_back(d);
    }
  }
  return s;
}

void require_replayable(const std::vector<MeasuredPoint>& pts, const std::string& source) {
  for (const auto& p : pts)
    if (p.condition.consolidation_time_h > 0 && !p.storage_stress_given)
      throw std::runtime_error(source + ": shear point " + p.condition.label() +
                               " was stored, but consolidation_stress_Pa is not given: the replay cannot store it at the "
                               "measured stress (give consolidation_stress_Pa in the exports' metadata or the points table)");
}

void require_fit_points(const std::vector<MeasuredPoint>& pts, const std::filesystem::path& measured) {
  const auto file = std::filesystem::is_directory(measured) ? measured / "summary.json" : measured;
  if (pts.empty())
    throw std::invalid_argument(file.string() + ": shear_points: no measured shear points (every trial excluded? see "
                                "qc.csv there)");
  require_replayable(pts, file.string());
}

AnalysisSummary read_summary(const std::filesystem::path& p) {
  const auto file = std::filesystem::is_directory(p) ? p / "summary.json" : p;
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  try {
    return parse_summary(j);
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

std::vector<TestCondition> conditions_of(const std::vector<MeasuredPoint>& pts) {
  std::vector<TestCondition> c;
  for (const auto& p : pts) c.push_back(p.condition);
  return c;
}

Eigen::VectorXd measured_means(const std::vector<MeasuredPoint>& pts) {
  Eigen::VectorXd y(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) y[i] = pts[i].mean_Pa;
  return y;
}

Eigen::VectorXd standard_errors(const std::vector<MeasuredPoint>& pts) {
  const StdFloor floor = default_floor("tau_sh_Pa");
  Eigen::VectorXd s(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double se_mean = normalising_std(pts[i].mean_Pa, pts[i].std_Pa, floor) / std::sqrt(double(std::max(pts[i].n, 1)));
    s[i] = std::hypot(se_mean, pts[i].model_std_Pa);
  }
  return s;
}

std::vector<MeasuredPoint> with_pooled_std(std::vector<MeasuredPoint> pts) {
  // Two pooling hypotheses for the replicate scatter: the same std at every point (absolute) or the same
  // coefficient of variation (relative, std proportional to the mean: typical of RST replicates, whose
  // scatter comes from sample preparation). Each pooled value is the ML estimate; the hypothesis with the higher
  // likelihood of the observed sample variances wins, s_i^2 ~ sigma_i^2 chi2(n_i - 1)/(n_i - 1):
  //   log L = -sum (n_i - 1)/2 [ln sigma_i^2 + s_i^2 / sigma_i^2]  (+ terms equal for both).
  double ss = 0, ss_rel = 0, dof = 0;
  for (const auto& p : pts)
    if (p.std_Pa && p.n > 1) {
      ss += (p.n - 1) * *p.std_Pa * *p.std_Pa;
      const double m = std::max(std::abs(p.mean_Pa), 1e-12);
      ss_rel += (p.n - 1) * (*p.std_Pa / m) * (*p.std_Pa / m);
      dof += p.n - 1;
    }
  if (dof == 0) return pts;
  const double pooled = std::sqrt(ss / dof), cv = std::sqrt(ss_rel / dof);
  double ll_abs = 0, ll_rel = 0;
  for (const auto& p : pts)
    if (p.std_Pa && p.n > 1) {
      const double s2 = *p.std_Pa * *p.std_Pa, k = 0.5 * (p.n - 1);
      const double va = pooled * pooled, vr = cv * cv * p.mean_Pa * p.mean_Pa;
      if (va > 0) ll_abs -= k * (std::log(va) + s2 / va);
      if (vr > 0) ll_rel -= k * (std::log(vr) + s2 / vr);
    }
  // relative only on clear evidence (log-likelihood ratio > 3, "strong" on the Kass & Raftery scale): with n = 3
  // replicates a few points decide, and the absolute std is the long-standing default
  const bool relative = cv > 0 && ll_rel > ll_abs + 3.0;
  for (auto& p : pts) p.std_Pa = relative ? cv * std::abs(p.mean_Pa) : pooled;
  return pts;
}

std::vector<MeasuredPoint> synthesize_measurements(ModelEvaluator& ev, const ParameterSet& truth,
                                                   const std::vector<TestCondition>& design, double noise_std_Pa,
                                                   int n_rep, std::uint64_t seed) {
  if (n_rep < 1) throw std::invalid_argument("synthesize_measurements: n_rep >= 1");
  const auto tau = ev.evaluate(truth, design);
  std::mt19937_64 rng(seed);
  std::vector<MeasuredPoint> out;
  for (std::size_t i = 0; i < design.size(); ++i) {
    std::vector<double> v(static_cast<std::size_t>(n_rep));
    for (auto& x : v) x = tau[i] + noise_std_Pa * standard_normal(rng);
    MeasuredPoint p;
    p.condition = design[i];
    p.n = n_rep;
    double m = 0;
    for (double x : v) m += x / n_rep;
    p.mean_Pa = m;
    if (n_rep > 1) {
      double ss = 0;
      for (double x : v) ss += (x - m) * (x - m);
      const double s = std::sqrt(ss / (n_rep - 1));
      p.std_Pa = s;
      boost::math::students_t t(n_rep - 1);
      const double h80 = boost::math::quantile(t, 0.9) * s / std::sqrt(double(n_rep));
      const double h95 = boost::math::quantile(t, 0.975) * s / std::sqrt(double(n_rep));
      p.ci80_Pa = Interval{m - h80, m + h80};
      p.ci95_Pa = Interval{m - h95, m + h95};
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace rstdem::pipeline
