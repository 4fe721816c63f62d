// diagnose(): the steps of diagnose.hpp as named functions over one Context.
#include "rstdem/pipeline/diagnose/diagnose.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include <boost/math/distributions/chi_squared.hpp>

#include "next_tests.hpp"
#include "rstdem/common/error.hpp"
#include "rstdem/common/text.hpp"
#include "rstdem/pipeline/compare/compare.hpp"

namespace rstdem::pipeline {

namespace {

// ------------------------------------------------------------------------------------------------ helpers
Eigen::VectorXd project_out(const Eigen::MatrixXd& J, const Eigen::VectorXd& v) {
  if (J.cols() == 0) return v;
  // minimum-norm least squares: robust when free parameters are (nearly) collinear
  return v - J * J.completeOrthogonalDecomposition().solve(v);
}

Eigen::VectorXd weighted_diff(const std::vector<double>& a, const std::vector<double>& b, const Eigen::VectorXd& se) {
  Eigen::VectorXd d(Eigen::Index(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) d[Eigen::Index(i)] = (a[i] - b[i]) / se[Eigen::Index(i)];
  return d;
}

std::string pct(double f) {
  std::ostringstream os;
  os << std::lround(100.0 * std::max(0.0, f)) << " %";
  return os.str();
}
std::string num(double v, int digits = 3) {
  std::ostringstream os;
  os.precision(digits);
  os << v;
  return os.str();
}

double corr(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd ac = a.array() - a.mean(), bc = b.array() - b.mean();
  const double den = ac.norm() * bc.norm();
  return den > 0 ? ac.dot(bc) / den : 0.0;
}

// "residual grows with storage time" from the strongest correlation of r_perp with a design variable
std::string residual_trend(const std::vector<TestCondition>& c, const Eigen::VectorXd& r, double ambient_w) {
  struct Var { const char* words; std::function<double(const TestCondition&)> get; };
  const std::vector<Var> vars = {
      {"storage time", [](const TestCondition& x) { return x.consolidation_time_h; }},
      {"preshear stress", [](const TestCondition& x) { return x.sigma_pre_Pa; }},
      {"moisture", [&](const TestCondition& x) { return x.moisture_wt_pct.value_or(ambient_w); }},
      {"storage stress", [](const TestCondition& x) { return x.storage_stress_Pa; }},
      {"shear normal stress", [](const TestCondition& x) { return x.sigma_sh_Pa; }}};
  double best = 0;
  std::string words;
  for (const auto& v : vars) {
    Eigen::VectorXd x(Eigen::Index(c.size()));
    for (std::size_t i = 0; i < c.size(); ++i) x[Eigen::Index(i)] = v.get(c[i]);
    if (x.maxCoeff() - x.minCoeff() <= 0) continue;
    const double k = corr(r, x);
    if (std::abs(k) > std::abs(best) + 1e-12) best = k, words = v.words;
  }
  if (std::abs(best) < 0.3) {
    const double m = r.mean();
    if (std::abs(m) > 0.5 * std::sqrt(r.squaredNorm() / double(std::max<Eigen::Index>(r.size(), 1))))
      return std::string("residual is a ") + (m > 0 ? "positive" : "negative") + " offset with no trend in the test variables";
    return "residual shows no monotone trend in the test variables";
  }
  return std::string("residual ") + (best > 0 ? "grows" : "falls") + " with " + words + " (r = " + num(std::round(best * 100) / 100) + ")";
}

// ------------------------------------------------------------------------------------------------ context
struct Context {
  ModelEvaluator& ev;
  const DiagnoseOptions& opt;
  const EffectRegistry& registry;
  std::vector<MeasuredPoint> pts;
  std::vector<TestCondition> cond;
  Eigen::VectorXd se;
  std::size_t n = 0, p = 0;
  ParameterSpace free;
  std::vector<GpSample> samples;  // every evaluation of the fits so far: the refits' prior
};

// The baseline a set of refits is compared with: a fitted model, its residual and the free-parameter directions.
struct Baseline {
  ParameterSpace free;           // its free parameters (round 2: round 1's refit space)
  ParameterSet theta;            // full parameter set at its optimum
  std::vector<double> m;         // model at theta
  Eigen::VectorXd r, r_perp;     // weighted residual, and its part orthogonal to the active free parameters
  Eigen::MatrixXd J;             // weighted Jacobian of the active (not at a bound) free parameters
  double chi2 = 0;
};

struct Candidate {
  const Effect* effect = nullptr;
  RefitDirection direction = RefitDirection::on;
  CandidateResult res;
  Eigen::VectorXd s_perp;        // screening signature, projected
  RefitResult refit;
  Eigen::VectorXd signature;     // weighted signature at the refit
};

double bic_penalty(const Context& c, std::size_t k) { return double(k) * std::log(double(c.n)); }

// ------------------------------------------------------------------------------------------------ steps
// 1. Effects at their off value are candidates (switched off in the model), the others are part of it.
ParameterSet classify_effects(const Context& c, ParameterSet model, std::vector<Candidate>& cands, std::vector<std::string>& included) {
  for (const auto& e : c.registry.effects()) {
    const auto& k0 = e.parameters.front();
    const auto it = model.find(k0.key);
    Candidate cd;
    cd.effect = &e;
    cd.res.effect = e.name;
    if (it == model.end() || it->second == k0.off_value) {
      model = switch_effect(model, e, false);
      cd.direction = RefitDirection::on;
    } else {
      included.push_back(e.name);
      if (!c.opt.test_included) continue;
      cd.direction = RefitDirection::weaker;
      cd.res.direction = "weaker";
    }
    cands.push_back(std::move(cd));
  }
  return model;
}

CalibrationResult calibrate_free(Context& c, const ParameterSet& model) {
  auto r = c.opt.use_gp ? calibrate_gp(c.ev, c.pts, c.free, model, c.opt.gp) : calibrate_least_squares(c.ev, c.pts, c.free, model);
  c.samples.insert(c.samples.end(), r.samples.begin(), r.samples.end());
  return r;
}

Baseline make_baseline(Context& c, const ParameterSpace& free, const ParameterSet& theta, std::vector<std::string>* at_bounds) {
  Baseline b;
  b.free = free;
  b.theta = theta;
  b.m = c.ev.evaluate(theta, c.cond);
  b.r.resize(Eigen::Index(c.n));
  for (std::size_t i = 0; i < c.n; ++i) b.r[Eigen::Index(i)] = (c.pts[i].mean_Pa - b.m[i]) / c.se[Eigen::Index(i)];
  b.chi2 = b.r.squaredNorm();
  const Eigen::MatrixXd J_all = weighted_jacobian(c.ev, c.cond, c.se, free, theta, &b.m);
  // a free parameter stopped at its bound cannot absorb residual beyond it: project out the active columns only
  std::vector<Eigen::Index> active;
  const auto u = free.to_unit(theta);
  for (std::size_t j = 0; j < free.size(); ++j)
    if (u[j] > 1e-6 && u[j] < 1.0 - 1e-6) active.push_back(Eigen::Index(j));
    else if (at_bounds) at_bounds->push_back(free[j].name);
  b.J.resize(Eigen::Index(c.n), Eigen::Index(active.size()));
  for (std::size_t k = 0; k < active.size(); ++k) b.J.col(Eigen::Index(k)) = J_all.col(active[k]);
  b.r_perp = project_out(b.J, b.r);
  return b;
}

// The model with the change undone (missing: switched off) or made at its screening value (weaker: switched off).
ParameterSet undone(const Candidate& cd, ParameterSet p, const ParameterSet& model) {
  const auto& key = cd.effect->parameters.front().key;
  if (cd.direction == RefitDirection::on) return switch_effect(std::move(p), *cd.effect, false);
  p[key] = model.at(key);
  return p;
}

// 2. Screen: the secant signature of switching the effect on (at its on-value) or off (weaker), projected.
void screen(Context& c, const Baseline& b, Candidate& cd) {
  const Effect& e = *cd.effect;
  const ParameterSet changed = switch_effect(b.theta, e, cd.direction == RefitDirection::on);
  const Eigen::VectorXd s = weighted_diff(c.ev.evaluate(changed, c.cond), b.m, c.se);
  cd.s_perp = project_out(b.J, s);
  auto& r = cd.res;
  r.signature_norm = s.norm();
  r.orthogonal_norm = cd.s_perp.norm();
  r.screen_signature_chi2 = s.squaredNorm();
  r.detectable = r.screen_signature_chi2 >= c.opt.detectable_chi2;
  const double ss = cd.s_perp.squaredNorm(), rr = b.r_perp.squaredNorm();
  if (ss > 1e-18 * std::max(1.0, s.squaredNorm()) && rr > 0) {
    r.coefficient = cd.s_perp.dot(b.r_perp) / ss;
    // a missing one-signed effect only adds strength; a weaker one moves at most all the way to off
    if (cd.direction == RefitDirection::weaker) r.coefficient = std::clamp(r.coefficient, 0.0, 1.0);
    else if (e.one_signed) r.coefficient = std::max(0.0, r.coefficient);
    r.explained_fraction = 1.0 - (b.r_perp - r.coefficient * cd.s_perp).squaredNorm() / rr;
  }
  if (r.signature_norm == 0.0) {
    r.screened_out = true;
    r.sentence = e.display_name + " does not change the model's response on this design (zero signature)";
  } else if (r.orthogonal_norm < 1e-6 * r.signature_norm) {
    r.screened_out = true;
    r.sentence = e.display_name + " is absorbed by the free parameters on this design (no independent signature)";
  }
}

// 3. Refit with the change, then measure the signature at the refit.
void refit(Context& c, const Baseline& b, const ParameterSet& model, Candidate& cd) {
  RefitOptions ro;
  ro.use_gp = c.opt.use_gp;
  ro.gp = c.opt.gp;
  ro.lm_starts = c.opt.refit_starts;
  ro.prior = c.samples;
  cd.refit = refit_with_effects(c.ev, c.pts, b.free, b.theta, {{cd.effect, cd.direction}}, ro);
  c.samples.insert(c.samples.end(), cd.refit.fit.samples.begin(), cd.refit.fit.samples.end());
  auto& r = cd.res;
  const auto& fit = cd.refit.fit;
  r.refitted = true;
  r.refit_params = fit.params;
  r.refit_value = fit.params.at(cd.effect->parameters.front().key);
  r.refit_chi2 = fit.chi2;
  r.refit_nrmse = fit.nrmse_after;
  r.refit_parameters = cd.refit.space.size() - b.free.size();
  r.delta_bic = (b.chi2 + bic_penalty(c, b.free.size())) - (fit.chi2 + bic_penalty(c, cd.refit.space.size()));
  // the effect's own parameters at bounds and in compensating pairs (the free parameters' are the baseline's)
  auto mentions_effect = [&](const std::string& text) {
    for (const auto& ep : cd.effect->parameters)
      if (text.find(ep.key) != std::string::npos) return true;
    return false;
  };
  for (const auto& a : cd.refit.at_bounds)
    if (mentions_effect(a)) r.at_bounds.push_back(a);
  for (const auto& a : cd.refit.compensations)
    if (mentions_effect(a)) r.compensations.push_back(a);
  r.held = cd.refit.held;
  {
    const auto& q = cd.refit.space[b.free.size()];  // the primary parameter follows the free ones
    const auto& ep = cd.effect->parameters.front();
    r.refit_at_off = std::abs(r.refit_value - ep.off_value) <= 0.01 * (q.upper - q.lower);
  }
  r.parameters = fit.parameters;
  // the signature where the data put the effect: the refit against the refit with the change undone (same seed:
  // the difference is the effect, not a new packing)
  const auto with = c.ev.evaluate(fit.params, c.cond);
  const auto without = c.ev.evaluate(undone(cd, fit.params, model), c.cond);
  cd.signature = weighted_diff(with, without, c.se);
  r.signature_chi2 = cd.signature.squaredNorm();
  double s2 = 0, m2 = 0;
  for (std::size_t i = 0; i < c.n; ++i) {
    s2 += (with[i] - without[i]) * (with[i] - without[i]);
    m2 += c.pts[i].model_std_Pa * c.pts[i].model_std_Pa;
  }
  r.signature_to_scatter = m2 > 0 ? std::sqrt(s2 / m2) : std::numeric_limits<double>::infinity();
  r.detectable = std::max(r.screen_signature_chi2, r.signature_chi2) >= c.opt.detectable_chi2;
}

std::string refit_sentence(const Candidate& cd, const std::string& trend, const Baseline& b, const DiagnoseOptions& opt) {
  const auto& r = cd.res;
  const Effect& e = *cd.effect;
  if (r.screened_out) return r.sentence;
  std::ostringstream os;
  const auto& key = e.parameters.front().key;
  if (cd.direction == RefitDirection::weaker)
    os << e.display_name << " freed towards off: " << key << " " << shortest_number(b.theta.at(key)) << " -> "
       << num(r.refit_value, 4);
  else
    os << trend << "; " << e.display_name << " (" << e.signature << "), refitted at " << key << " = " << num(r.refit_value, 4);
  os << ", lowers BIC by " << num(r.delta_bic) << " (chi2 " << num(b.chi2) << " -> " << num(r.refit_chi2) << ", NRMSE -> "
     << num(r.refit_nrmse) << "; linear screen " << pct(r.explained_fraction) << ")";
  if (!r.detectable)
    os << "; undetectable on this design: its signature has chi2 " << num(r.screen_signature_chi2) << " at the on-value and "
       << num(r.signature_chi2) << " at the refit against the scatter (< " << num(opt.detectable_chi2) << ")";
  else if (r.refit_at_off)
    os << "; the data do not call for it (refitted at its off value)";
  for (const auto& a : r.at_bounds) os << "; " << a;
  for (const auto& s : r.compensations) os << "; " << s;
  return os.str();
}

// 4. Best first by Delta BIC; screened-out candidates last (in registry order).
void rank(std::vector<Candidate>& cands) {
  std::stable_sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    if (a.res.screened_out != b.res.screened_out) return !a.res.screened_out;
    if (a.res.screened_out) return false;
    return a.res.delta_bic > b.res.delta_bic;
  });
}

double chi2_of(const Context& c, const std::vector<double>& tau) {
  double f = 0;
  for (std::size_t i = 0; i < c.n; ++i) f += std::pow((c.pts[i].mean_Pa - tau[i]) / c.se[Eigen::Index(i)], 2);
  return f;
}

// The best evaluated point of the baseline's own model: a refit's evaluations include points where its change is
// not made (its box contains the baseline), and a noisy surrogate fit of the free parameters alone (a small GP
// budget) may have missed them. A change is credited only with what the baseline's parameters cannot do.
const GpSample* better_base_point(const Context& c, const Baseline& b, const std::vector<Candidate>& cands) {
  const GpSample* best = nullptr;
  double best_chi2 = b.chi2;
  for (const auto& smp : c.samples) {
    bool base = smp.tau_sh_Pa.size() == c.n;
    for (const auto& cd : cands) {
      const auto& key = cd.effect->parameters.front().key;
      const auto it = smp.params.find(key);
      const auto want = b.theta.find(key);
      base = base && it != smp.params.end() && want != b.theta.end() && it->second == want->second;
    }
    if (!base) continue;
    const double f = chi2_of(c, smp.tau_sh_Pa);
    if (f < best_chi2) best_chi2 = f, best = &smp;
  }
  return best;
}

bool stochastic(const Context& c) {
  for (const auto& q : c.pts)
    if (q.model_std_Pa > 0) return true;
  return false;
}

// chi2 of `p` on packing seeds no fit used (DiagnoseOptions::held_out_seed, held_out_seeds): of the mean tau over
// the seeds, the model's prediction with its packing scatter divided by sqrt(K).
double held_out_chi2(Context& c, const ParameterSet& p) {
  const int k = std::max(1, c.opt.held_out_seeds);
  std::vector<double> mean(c.cond.size(), 0.0);
  for (int s = 0; s < k; ++s) {
    ParameterSet q = p;
    q["simulation.seed"] = double(c.opt.held_out_seed + s);
    const auto tau = c.ev.evaluate(q, c.cond);
    for (std::size_t i = 0; i < tau.size(); ++i) mean[i] += tau[i] / double(k);
  }
  return chi2_of(c, mean);
}

// One round: screen and refit every candidate against the baseline, ranked. Returns the baseline's chi2 the
// changes are credited against (lowered when a refit evaluated a better point of the baseline model; on a model
// with packing scatter, the held-out one).
double run_round(Context& c, const Baseline& b, const ParameterSet& model, std::vector<Candidate>& cands, double ambient_w) {
  const std::string trend = residual_trend(c.cond, b.r_perp, ambient_w);
  for (auto& cd : cands) {
    try {
      screen(c, b, cd);
      if (!cd.res.screened_out) refit(c, b, model, cd);
    } catch (const std::exception& e) {
      // a law combination the model cannot make (e.g. solid bridges over an accepted liquid bridge: InputError), or
      // a replay of the candidate's refit that failed (a bed that blew apart): not a candidate of this model on
      // this design, said with the reason, instead of stopping the diagnosis
      const bool combination = dynamic_cast<const InputError*>(&e) != nullptr;
      cd.res = CandidateResult{};
      cd.res.effect = cd.effect->name;
      cd.res.direction = cd.direction == RefitDirection::weaker ? "weaker" : "missing";
      cd.res.screened_out = true;
      cd.res.sentence = cd.effect->display_name + (combination ? " cannot be combined with this model: "
                                                               : " could not be refitted (a replay failed): ") + e.what();
    }
  }
  Baseline credited = b;
  const GpSample* better = better_base_point(c, b, cands);
  if (better) credited.chi2 = chi2_of(c, better->tau_sh_Pa);
  // The winner's curse: on a chaotic model the credited baseline is the best of every evaluation of the baseline
  // model (tens of them), a refit's chi2 the best of its own (a dozen); the minimum of more draws is lower by chance
  // alone, so no change would be credited. Each side's best point is evaluated once more on a packing seed no fit
  // used, and the sides are compared there (selection and evaluation on independent draws).
  const bool held_out = c.opt.held_out_seed > 0 && stochastic(c);
  if (held_out) {
    credited.chi2 = held_out_chi2(c, better ? better->params : b.theta);
    for (auto& cd : cands)
      if (cd.res.refitted) {
        cd.res.refit_chi2_selected = cd.res.refit_chi2;
        cd.res.refit_chi2 = held_out_chi2(c, cd.res.refit_params);
        cd.res.held_out = true;
      }
  }
  if (better || held_out)
    for (auto& cd : cands)
      if (cd.res.refitted)
        cd.res.delta_bic = (credited.chi2 + bic_penalty(c, b.free.size())) - (cd.res.refit_chi2 + bic_penalty(c, cd.refit.space.size()));
  for (auto& cd : cands) cd.res.sentence = refit_sentence(cd, trend, credited, c.opt);
  rank(cands);
  return credited.chi2;
}

std::vector<std::vector<double>> similarity(const std::vector<Candidate>& cands) {
  const std::size_t K = cands.size();
  std::vector<std::vector<double>> s(K, std::vector<double>(K, 1.0));
  for (std::size_t a = 0; a < K; ++a)
    for (std::size_t b = 0; b < K; ++b) {
      const double den = cands[a].s_perp.norm() * cands[b].s_perp.norm();
      s[a][b] = den > 0 ? std::abs(cands[a].s_perp.dot(cands[b].s_perp)) / den : 0.0;
    }
  return s;
}

// Whether a refit leaves a residual the scatter explains: chi2 <= its chi2_level quantile with the refit's dof
// (n - p_base - the parameters the refit added).
bool adequate(const Candidate& cd, std::size_t n, std::size_t p_base, const DiagnoseOptions& opt) {
  const std::size_t p = p_base + cd.res.refit_parameters;
  const boost::math::chi_squared chi(double(n > p ? n - p : 1));
  return cd.res.refitted && cd.res.refit_chi2 <= boost::math::quantile(chi, opt.chi2_level);
}

// 5a. The members of a tie with the best: refitted, above the margin, and either within tie_delta_bic of it or,
// when the best refit is adequate (fits within the scatter), adequate too: two changes that both leave only
// scatter are not told apart by how much of the scatter they fit (the Delta BIC between them is then the noise's).
std::vector<std::size_t> tie_members(const std::vector<Candidate>& cands, const DiagnoseOptions& opt, std::size_t n,
                                     std::size_t p_base) {
  std::vector<std::size_t> m;
  if (cands.empty() || !cands[0].res.refitted || cands[0].res.delta_bic <= opt.bic_margin) return m;
  const bool best_adequate = adequate(cands[0], n, p_base, opt);
  for (std::size_t k = 0; k < cands.size(); ++k)
    if (cands[k].res.refitted && cands[k].res.delta_bic > opt.bic_margin &&
        (cands[0].res.delta_bic - cands[k].res.delta_bic < opt.tie_delta_bic ||
         (best_adequate && adequate(cands[k], n, p_base, opt))))
      m.push_back(k);
  return m;
}

AcceptedChange accept(const Candidate& cd) {
  AcceptedChange a;
  a.effect = cd.effect->name;
  a.direction = cd.res.direction;
  a.delta_bic = cd.res.delta_bic;
  a.nrmse_after = cd.res.refit_nrmse;
  a.sentence = cd.direction == RefitDirection::weaker
                   ? "the model's " + cd.effect->display_name + " is too strong: " + cd.effect->parameters.front().key + " -> " +
                         num(cd.res.refit_value, 4)
                   : cd.effect->display_name + " is missing: " + cd.effect->parameters.front().key + " = " + num(cd.res.refit_value, 4);
  return a;
}

// Why nothing was accepted, in numbers.
std::vector<std::string> unexplained_reasons(const Context& c, const Diagnosis& d, const std::vector<Candidate>& cands) {
  std::vector<std::string> out;
  std::ostringstream head;
  head << "chi2 " << num(d.chi2) << " exceeds its " << num(100 * c.opt.chi2_level) << " % threshold " << num(d.chi2_threshold)
       << " (" << d.dof << " dof), but no change lowers BIC by more than " << num(c.opt.bic_margin);
  out.push_back(head.str());
  std::vector<std::string> undetectable;
  for (const auto& cd : cands) {
    if (cd.res.screened_out) continue;
    std::ostringstream os;
    os << cd.effect->name << (cd.direction == RefitDirection::weaker ? " (weaker)" : "") << ": Delta BIC " << num(cd.res.delta_bic)
       << ", signature chi2 " << num(cd.res.signature_chi2);
    if (std::isfinite(cd.res.signature_to_scatter)) os << ", " << num(cd.res.signature_to_scatter) << " x the packing scatter";
    out.push_back(os.str());
    if (!cd.res.detectable) undetectable.push_back(cd.effect->name);
  }
  if (!undetectable.empty()) {
    std::string s = "undetectable on this design (signature below the scatter): ";
    for (std::size_t i = 0; i < undetectable.size(); ++i) s += (i ? ", " : "") + undetectable[i];
    out.push_back(s);
  }
  if (d.model_scatter_rel > 0)
    out.push_back("the model's packing scatter, " + num(100 * d.model_scatter_rel) + " % of tau, is in the weights");
  return out;
}

std::vector<const Effect*> effects_of(const std::vector<Candidate>& cands, const std::vector<std::size_t>& members) {
  std::vector<const Effect*> e;
  for (auto k : members) e.push_back(cands[k].effect);
  return e;
}

detail::Hypothesis hypothesis(const Candidate& cd, const ParameterSet& model, bool at_refit) {
  detail::Hypothesis h;
  h.name = cd.effect->name + (cd.direction == RefitDirection::weaker ? " (weaker)" : "");
  const ParameterSet& base = at_refit && cd.res.refitted ? cd.res.refit_params : model;
  h.with = at_refit && cd.res.refitted ? base : switch_effect(base, *cd.effect, cd.direction == RefitDirection::on);
  h.without = undone(cd, h.with, model);
  return h;
}

}  // namespace

Diagnosis diagnose(ModelEvaluator& ev, const std::vector<MeasuredPoint>& measured_in, const ParameterSpace& free,
                   const ParameterSet& base_in, const EffectRegistry& registry, const DiagnoseOptions& opt) {
  const std::size_t runs0 = ev.n_runs();
  Context c{ev, opt, registry};
  c.pts = opt.pooled_std ? with_pooled_std(measured_in) : measured_in;
  c.cond = conditions_of(c.pts);
  c.se = standard_errors(c.pts);
  c.n = c.pts.size();
  c.p = free.size();
  c.free = free;
  Diagnosis d;
  {
    double num_m = 0, den_m = 0;
    for (const auto& q : c.pts) num_m += q.model_std_Pa * q.model_std_Pa, den_m += q.mean_Pa * q.mean_Pa;
    d.model_scatter_rel = den_m > 0 ? std::sqrt(num_m / den_m) : 0.0;
  }

  ParameterSet model = ev.defaults();
  for (const auto& [k, v] : base_in) model[k] = v;
  std::vector<Candidate> cands;
  model = classify_effects(c, model, cands, d.included);
  const double ambient_w = ambient_moisture_wt_pct(registry, model);

  d.calibration = calibrate_free(c, model);
  d.calibration.effects = d.included;
  const Baseline b0 = make_baseline(c, free, d.calibration.params, &d.at_bounds);
  d.chi2 = b0.chi2;
  d.dof = c.n > c.p ? c.n - c.p : 1;
  const boost::math::chi_squared chi(double(d.dof));
  d.chi2_threshold = boost::math::quantile(chi, opt.chi2_level);
  d.p_value = boost::math::cdf(boost::math::complement(chi, d.chi2));
  d.r_perp_chi2 = b0.r_perp.squaredNorm();
  d.nrmse_free = nrmse(c.pts, b0.m);
  d.nrmse_with_effect = d.nrmse_free;
  d.refit_params = b0.theta;
  double inv_n = 0;
  for (const auto& q : c.pts) inv_n += 1.0 / std::max(q.n, 1);
  d.noise_nrmse = std::sqrt(inv_n / double(c.n));

  if (cands.empty() || d.chi2 <= d.chi2_threshold) {
    // nothing to explain: the screen alone, for the record
    for (auto& cd : cands) {
      screen(c, b0, cd);
      if (!cd.res.sentence.empty()) continue;
      cd.res.sentence = cd.effect->display_name + ": not refitted (the model fits within the noise); at its on-value its "
                        "signature has chi2 " + num(cd.res.screen_signature_chi2) + " against the scatter";
      if (!cd.res.detectable) cd.res.sentence += ": undetectable on this design (< " + num(opt.detectable_chi2) + ")";
    }
    d.verdict = "none_missing";
    d.reasons.push_back("chi2 " + num(d.chi2) + " <= its " + num(100 * opt.chi2_level) + " % threshold " + num(d.chi2_threshold) +
                        " (" + std::to_string(d.dof) + " dof): the model fits within the measurement and model scatter");
  } else {
    const double credited = run_round(c, b0, model, cands, ambient_w);
    d.credited_chi2 = credited;
    if (opt.held_out_seed > 0 && stochastic(c))
      d.reasons.push_back("the best fits without and with each change were evaluated again on " +
                          (opt.held_out_seeds > 1 ? "the mean of packing seeds " + std::to_string(opt.held_out_seed) + "-" +
                                                        std::to_string(opt.held_out_seed + opt.held_out_seeds - 1) + ", which"
                                                  : "packing seed " + std::to_string(opt.held_out_seed) + ", which") +
                          " no fit used (baseline chi2 " + num(b0.chi2) + " -> " +
                          num(credited) + "): the changes are credited there, free of the selection of the best draw");
    else if (credited < b0.chi2)
      d.reasons.push_back("a refit evaluated a better fit of the free parameters alone (chi2 " + num(b0.chi2) + " -> " +
                          num(credited) + "): every change is credited against that");
    const auto members = tie_members(cands, opt, c.n, c.p);
    if (members.size() > 1) {
      d.verdict = "ambiguous";
      Tie t;
      t.similarity = 1.0;
      for (auto k : members) {
        t.effects.push_back(cands[k].effect->name);
        t.delta_chi2 = std::max(t.delta_chi2, cands[0].res.delta_bic - cands[k].res.delta_bic);
        for (auto m : members) {
          const double den = cands[k].signature.norm() * cands[m].signature.norm();
          t.similarity = std::min(t.similarity, den > 0 ? std::abs(cands[k].signature.dot(cands[m].signature)) / den : 0.0);
        }
      }
      d.ties.push_back(t);
      d.reasons.push_back("the refits of " + std::to_string(members.size()) + " effects lower BIC by amounts within " +
                          num(opt.tie_delta_bic) + " of each other, or each leaves only scatter (chi2 within its " +
                          num(100 * opt.chi2_level) + " % quantile): this design cannot tell them apart");
      if (opt.propose_next_tests) {
        std::vector<detail::Hypothesis> hyps;
        for (auto k : members) hyps.push_back(hypothesis(cands[k], model, true));
        d.next_tests = detail::score_next_tests(ev, c.cond, c.se, free, b0.theta, hyps, effects_of(cands, members), false, opt);
      }
    } else if (members.size() == 1) {
      const Candidate& best = cands[0];
      d.changes.push_back(accept(best));
      d.effect = best.effect->name;
      d.verdict = best.direction == RefitDirection::weaker ? "effect_too_strong" : "missing_effect";
      d.refit_params = best.res.refit_params;
      d.nrmse_with_effect = best.res.refit_nrmse;
      d.reasons.push_back(d.changes.back().sentence + ", lowering BIC by " + num(best.res.delta_bic) + " (margin " +
                          num(opt.bic_margin) + ")");
      // further changes, one at a time, over the accepted refit
      Baseline bk = make_baseline(c, best.refit.space, best.res.refit_params, nullptr);
      std::vector<std::string> accepted = {best.effect->name};
      std::size_t p_accepted = c.p + best.res.refit_parameters;
      while (d.changes.size() < opt.max_changes && bk.chi2 > d.chi2_threshold) {
        std::vector<Candidate> next;
        for (const auto& cd : cands)
          if (!cd.res.screened_out && std::find(accepted.begin(), accepted.end(), cd.effect->name) == accepted.end()) {
            Candidate n;
            n.effect = cd.effect;
            n.direction = cd.direction;
            n.res.effect = cd.res.effect;
            n.res.direction = cd.res.direction;
            next.push_back(std::move(n));
          }
        if (next.empty()) break;
        run_round(c, bk, model, next, ambient_w);
        std::vector<CandidateResult> round;
        for (const auto& cd : next) round.push_back(cd.res);
        d.later_rounds.push_back(round);
        const auto nm = tie_members(next, opt, c.n, p_accepted);
        if (nm.size() != 1) break;  // nothing more above the margin, or a tie: stop at what is clear
        d.changes.push_back(accept(next[0]));
        d.refit_params = next[0].res.refit_params;
        d.nrmse_with_effect = next[0].res.refit_nrmse;
        d.reasons.push_back("then " + d.changes.back().sentence + ", lowering BIC by a further " + num(next[0].res.delta_bic));
        accepted.push_back(next[0].effect->name);
        p_accepted += next[0].res.refit_parameters;
        bk = make_baseline(c, next[0].refit.space, next[0].res.refit_params, nullptr);
      }
    } else {
      d.verdict = "unexplained";
      d.reasons = unexplained_reasons(c, d, cands);
      if (opt.propose_next_tests) {
        std::vector<detail::Hypothesis> hyps;
        std::vector<std::size_t> all;
        for (std::size_t k = 0; k < cands.size(); ++k)
          if (!cands[k].res.screened_out) all.push_back(k), hyps.push_back(hypothesis(cands[k], b0.theta, false));
        d.next_tests = detail::score_next_tests(ev, c.cond, c.se, free, b0.theta, hyps, effects_of(cands, all), true, opt);
      }
    }
  }
  for (auto& cd : cands) d.ranking.push_back(cd.res);
  d.similarity = similarity(cands);
  d.n_dem_runs = ev.n_runs() - runs0;
  return d;
}

}  // namespace rstdem::pipeline
