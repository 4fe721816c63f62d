#include "rstdem/pipeline/evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>

namespace rstdem::pipeline {

namespace {
std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
double get(const ParameterSet& p, const char* key) {
  auto it = p.find(key);
  if (it == p.end()) throw std::invalid_argument(std::string("analytic evaluator: parameter missing: ") + key);
  return it->second;
}
}  // namespace

std::string TestCondition::label() const {
  std::string s = "t" + fmt(consolidation_time_h) + "h_pre" + fmt(sigma_pre_Pa) + "Pa_sh" + fmt(sigma_sh_Pa) + "Pa";
  if (moisture_wt_pct) s += "_w" + fmt(*moisture_wt_pct) + "wt%";
  return s;
}

std::string TestCondition::group_key() const {
  std::string s = fmt(consolidation_time_h) + "|" + fmt(sigma_pre_Pa) + "|" + fmt(storage_stress_Pa) + "|";
  s += moisture_wt_pct ? fmt(*moisture_wt_pct) : std::string("ambient");
  return s;
}

ParameterSpace::ParameterSpace(std::vector<ParameterSpec> specs) : specs_(std::move(specs)) {
  for (const auto& s : specs_) {
    if (!(s.upper > s.lower)) throw std::invalid_argument("parameter " + s.name + ": upper bound must exceed lower");
    if (s.log_scale && s.lower <= 0) throw std::invalid_argument("parameter " + s.name + ": log scale needs lower > 0");
  }
}

std::size_t ParameterSpace::index(const std::string& name) const {
  for (std::size_t i = 0; i < specs_.size(); ++i)
    if (specs_[i].name == name) return i;
  throw std::out_of_range("parameter not in space: " + name);
}

double ParameterSpace::to_unit(std::size_t i, double v) const {
  const auto& s = specs_.at(i);
  if (s.log_scale) return (std::log10(v) - std::log10(s.lower)) / (std::log10(s.upper) - std::log10(s.lower));
  return (v - s.lower) / (s.upper - s.lower);
}

double ParameterSpace::from_unit(std::size_t i, double u) const {
  const auto& s = specs_.at(i);
  u = std::clamp(u, 0.0, 1.0);
  if (s.log_scale) return std::pow(10.0, std::log10(s.lower) + u * (std::log10(s.upper) - std::log10(s.lower)));
  return s.lower + u * (s.upper - s.lower);
}

std::vector<double> ParameterSpace::to_unit(const ParameterSet& p) const {
  std::vector<double> u(specs_.size());
  for (std::size_t i = 0; i < specs_.size(); ++i) {
    auto it = p.find(specs_[i].name);
    if (it == p.end()) throw std::out_of_range("parameter set lacks " + specs_[i].name);
    u[i] = to_unit(i, it->second);
  }
  return u;
}

ParameterSet ParameterSpace::from_unit(const std::vector<double>& u, const ParameterSet& base) const {
  if (u.size() != specs_.size()) throw std::invalid_argument("unit vector size does not match parameter space");
  ParameterSet p = base;
  for (std::size_t i = 0; i < specs_.size(); ++i) p[specs_[i].name] = from_unit(i, u[i]);
  return p;
}

std::size_t ModelEvaluator::count_groups(const std::vector<TestCondition>& conditions) {
  std::set<std::string> keys;
  for (const auto& c : conditions) keys.insert(c.group_key());
  return keys.size();
}

Evaluation ModelEvaluator::evaluate_full(const ParameterSet& p, const std::vector<TestCondition>& conditions) {
  ParameterSet full = defaults();
  for (const auto& [k, v] : p) full[k] = v;
  Evaluation e = do_evaluate(full, conditions);
  if (e.tau_sh_Pa.size() != conditions.size())
    throw std::logic_error(description() + ": returned " + std::to_string(e.tau_sh_Pa.size()) + " values for " +
                           std::to_string(conditions.size()) + " conditions");
  n_runs_ += count_groups(conditions);
  ++n_calls_;
  return e;
}

std::string AnalyticCellEvaluator::description() const {
  return "analytic reference cell (closed-form Mohr-Coulomb stand-in for tests and demos; not the DEM physics)";
}

ParameterSet AnalyticCellEvaluator::defaults() const {
  return {{kMu, 0.5},           {kGamma, 5.0},          {kPullOff, 0.0},     {kPlasticity, 0.0},
          {kRolling, 0.0},      {kSurfaceTension, 0.0}, {kContactAngle, 20}, {kAgeingGain, 0.0},
          {kAgeingTime, 0.3},   {kAmbientMoisture, 2.0}};
}

namespace {
// Amplitudes chosen so that the stand-in gives NaBH4-like magnitudes (kPa range at 4 kPa preshear, Kalpoe 2024
// Table 4.7); they carry no physical meaning beyond that.
constexpr double kSigmaRef_Pa = 1000.0;
constexpr double kSigmaAdh_Pa = 100.0;    // adhesive "pre-load" so that the surface-energy term has an intercept
constexpr double kGammaCoeff = 120.0;     // Pa per J/m2
constexpr double kPullOffCoeff = 2.0e4;   // Pa per N
constexpr double kBridgeCoeff = 8.0e3;    // Pa per N/m
constexpr double kBridgeHalf_wt = 2.0;    // moisture at which bridge cohesion reaches half its saturation value
constexpr double kRollSlope = 0.3;
constexpr double kRollPeak = 0.8;

double tau_at(const ParameterSet& p, const TestCondition& c, double sigma_Pa) {
  const double mu = get(p, AnalyticCellEvaluator::kMu);
  const double mu_r = get(p, AnalyticCellEvaluator::kRolling);
  const double gamma = get(p, AnalyticCellEvaluator::kGamma);
  const double lp = std::clamp(get(p, AnalyticCellEvaluator::kPlasticity), 0.0, 0.95);
  const double f0 = get(p, AnalyticCellEvaluator::kPullOff);
  const double g_lv = get(p, AnalyticCellEvaluator::kSurfaceTension);
  const double theta = get(p, AnalyticCellEvaluator::kContactAngle) * std::numbers::pi / 180.0;
  const double w = c.moisture_wt_pct ? *c.moisture_wt_pct : get(p, AnalyticCellEvaluator::kAmbientMoisture);
  const double dg_age = get(p, AnalyticCellEvaluator::kAgeingGain);
  const double t_age = std::max(get(p, AnalyticCellEvaluator::kAgeingTime), 1e-6);

  const double tan_phi = 0.30 + 0.70 * mu / (mu + 0.25) + kRollSlope * mu_r;
  const double roll_peak = kRollPeak * mu_r * sigma_Pa * std::max(0.0, 1.0 - sigma_Pa / c.sigma_pre_Pa);
  const double lambda = lp / (1.0 - lp);
  const double adhesion =
      kGammaCoeff * gamma * (std::pow((sigma_Pa + kSigmaAdh_Pa) / kSigmaRef_Pa, 2.0 / 3.0) + lambda * c.sigma_pre_Pa / kSigmaRef_Pa);
  const double pull_off = kPullOffCoeff * f0;
  const double bridges = kBridgeCoeff * g_lv * std::cos(theta) * std::max(w, 0.0) / (std::max(w, 0.0) + kBridgeHalf_wt);
  const double ageing = kGammaCoeff * dg_age * (1.0 - std::exp(-c.consolidation_time_h / t_age)) *
                        std::pow(c.storage_stress_Pa / kSigmaRef_Pa, 2.0 / 3.0);
  return tan_phi * sigma_Pa + roll_peak + adhesion + pull_off + bridges + ageing;
}
}  // namespace

double AnalyticCellEvaluator::tau_sh(const ParameterSet& full, const TestCondition& c) { return tau_at(full, c, c.sigma_sh_Pa); }
double AnalyticCellEvaluator::tau_pre(const ParameterSet& full, const TestCondition& c) {
  TestCondition c0 = c;
  c0.consolidation_time_h = 0.0;  // the preshear precedes the storage period
  return tau_at(full, c0, c.sigma_pre_Pa);
}

Evaluation AnalyticCellEvaluator::do_evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) {
  Evaluation e;
  for (const auto& c : conditions) {
    e.tau_sh_Pa.push_back(tau_sh(p, c));
    e.tau_pre_Pa.push_back(tau_pre(p, c));
  }
  return e;
}

}  // namespace rstdem::pipeline
