#include "rstdem/pipeline/model/evaluator.hpp"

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

std::vector<double> ModelEvaluator::evaluate(const ParameterSet& p, const std::vector<TestCondition>& conditions) {
  Evaluation e = evaluate_full(p, conditions);
  for (std::size_t i = 0; i < e.tau_sh_Pa.size(); ++i)
    if (std::isnan(e.tau_sh_Pa[i]) && i < e.excluded.size() && !e.excluded[i].empty())
      throw std::runtime_error(description() + ": " + e.excluded[i]);
  return std::move(e.tau_sh_Pa);
}

Evaluation ModelEvaluator::evaluate_full(const ParameterSet& p, const std::vector<TestCondition>& conditions) {
  ParameterSet full = defaults();
  for (const auto& [k, v] : p) full[k] = v;
  Evaluation e = do_evaluate(full, conditions);
  if (e.tau_sh_Pa.size() != conditions.size())
    throw std::logic_error(description() + ": returned " + std::to_string(e.tau_sh_Pa.size()) + " values for " +
                           std::to_string(conditions.size()) + " conditions");
  if (!e.excluded.empty() && e.excluded.size() != conditions.size())
    throw std::logic_error(description() + ": exclusions do not match the conditions");
  n_runs_ += count_groups(conditions);
  ++n_calls_;
  return e;
}

}  // namespace rstdem::pipeline
