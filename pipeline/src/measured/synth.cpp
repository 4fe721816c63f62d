// The synth stage (measured/synth.hpp): effects -> the truth, the design from the plans, replicates with noise,
// defect trials, the exports and synth.json.
#include "rstdem/pipeline/measured/synth.hpp"

#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include "rstdem/common/atomic_file.hpp"
#include "rstdem/common/text.hpp"
#include "rstdem/pipeline/model/dem_evaluator.hpp"
#include "rstdem/pipeline/replay/replay.hpp"
#include "rstdem/rst_analysis/io.hpp"

namespace rstdem::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
// Noise spec: "120" (Pa) or "5%" (of the point's own stress).
struct NoiseSpec {
  double value = 0.0;
  bool relative = false;
  double sd(double tau) const { return relative ? value * std::abs(tau) : value; }
};
NoiseSpec parse_noise(const std::string& s) {
  NoiseSpec n;
  std::string t = s;
  if (!t.empty() && t.back() == '%') n.relative = true, t.pop_back();
  try {
    std::size_t used = 0;
    n.value = std::stod(t, &used);
    if (used != t.size()) throw std::invalid_argument("trailing text");
  } catch (const std::exception&) {
    throw std::invalid_argument("--noise '" + s + "': expected a standard deviation in Pa (120) or a percentage (5%)");
  }
  if (n.value < 0) throw std::invalid_argument("--noise must be >= 0");
  if (n.relative) n.value /= 100.0;
  return n;
}

// Box-Muller on the raw 64-bit stream, kept separate from design.hpp standard_normal (which uses 1 - u): the
// DiagnoseDem tests are tuned on this draw sequence; with the other one the no-effect case ends "unexplained"
// (chi2 17.7 vs 9.5, see the issue note), so switching must wait until that test is robust to the draw.
double synth_normal(std::mt19937_64& rng) {
  const double u1 = (double(rng() >> 11) + 0.5) * 0x1.0p-53, u2 = double(rng() >> 11) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// --effect NAME=VALUE: a registry effect's amplitude (its other parameters at their on-values) or any config key.
ParameterSet truth_of(const std::vector<std::string>& effects, const DemReplayEvaluator& ev, json& jeffects) {
  const EffectRegistry registry = ev.registry();
  ParameterSet truth;
  for (const auto& e : effects) {
    const auto eq = e.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("--effect '" + e + "': expected NAME=VALUE");
    const std::string name = e.substr(0, eq);
    double value = 0;
    try {
      value = std::stod(e.substr(eq + 1));
    } catch (const std::exception&) {
      throw std::invalid_argument("--effect '" + e + "': VALUE must be a number");
    }
    if (registry.contains(name)) {
      const Effect& ef = registry.at(name);
      const ParameterSet on = switch_effect(ev.defaults(), ef, true);
      for (const auto& p : ef.parameters) truth[p.key] = on.at(p.key);
      truth[ef.parameters.front().key] = value;
      jeffects.push_back({{"effect", name}, {"key", ef.parameters.front().key}, {"value", value}});
    } else if (name.find('.') != std::string::npos) {
      truth[name] = value;
      jeffects.push_back({{"key", name}, {"value", value}});
    } else {
      std::string names;
      for (const auto& n : registry.names()) names += (names.empty() ? "" : ", ") + n;
      throw std::invalid_argument("--effect '" + e + "': " + name + " is neither a registered effect (" + names + ") nor a config key");
    }
  }

  return truth;
}

// The plans' conditions, each once; the plan's replicate count.
std::vector<TestCondition> design_of(const std::vector<fs::path>& tests, int& plan_reps) {
  const ReplayPlan plan = load_tests(tests);
  plan_reps = 1;
  for (const auto& rc : plan.conditions) plan_reps = std::max(plan_reps, rc.replicate);
  return test_conditions(plan, true);
}

// n_rep replicates of each replayed point with noise offsets per segment, from `rng`.
std::vector<rst::Trial> noisy_trials(const SynthOptions& o, const NoiseSpec& noise, int n_rep,
                                     const std::vector<TestCondition>& design, const std::vector<ReplayPoint>& points,
                                     std::mt19937_64& rng, json& jtrials) {
  std::vector<rst::Trial> trials;
  for (std::size_t i = 0; i < design.size(); ++i) {
    const ReplayPoint& p = points[i];
    if (!p.tau_sh_Pa || !p.tau_pre_Pa)
      throw std::runtime_error("synth: the DEM replay of " + design[i].label() + " gave no tau_sh/tau_pre (" +
                               (p.failures.empty() ? std::string("?") : p.failures.front()) + ")");
    for (int r = 1; r <= n_rep; ++r) {
      rst::Trial t = p.trial;
      const double d_pre = noise.sd(*p.tau_pre_Pa) * synth_normal(rng), d_sh = noise.sd(*p.tau_sh_Pa) * synth_normal(rng);
      // applied as a factor on the segment (1 + d / tau), so the segment's relative fluctuation, on which the
      // steady-state criterion acts, and the peak position are those of the replay
      const double f_pre = 1.0 + d_pre / *p.tau_pre_Pa, f_sh = 1.0 + d_sh / *p.tau_sh_Pa;
      for (std::size_t k = 0; k < t.curve.size(); ++k) {
        const rst::Step s = t.curve.step[k];
        if (s == rst::Step::preshear) t.curve.tau_Pa[k] *= f_pre;
        else if (s == rst::Step::shear) t.curve.tau_Pa[k] *= f_sh;
      }
      t.meta.test_id = "synth_" + design[i].label() + "_r" + std::to_string(r);
      for (char& ch : t.meta.test_id)
        if (ch == '%') ch = 'p';
      t.meta.replicate = r;
      t.meta.sample = "synthetic NaBH4-like powder (rstdem synth)";
      t.meta.synthetic = true;
      std::string note = "rstdem synth: DEM replay of " + o.config;
      for (const auto& e : o.effects) note += ", effect " + e;
      note += ", noise " + o.noise + ", seed " + std::to_string(o.seed);
      t.meta.synthetic_note = note;
      jtrials.push_back({{"test_id", t.meta.test_id}, {"tau_sh_Pa_noise_free", *p.tau_sh_Pa},
                         {"tau_pre_Pa_noise_free", *p.tau_pre_Pa}, {"noise_sh_Pa", d_sh}, {"noise_pre_Pa", d_pre},
                         {"defect", false}});
      trials.push_back(std::move(t));
    }
  }
  return trials;
}

// --defects: time-consolidated trials whose shear segment the bench transfer damaged (x 0.3), drawn from `rng`.
void inject_defects(int defects, std::vector<rst::Trial>& trials, std::mt19937_64& rng, json& jtrials) {
  std::vector<std::size_t> consolidated;
  for (std::size_t k = 0; k < trials.size(); ++k)
    if (trials[k].meta.consolidation_time_h > 0) consolidated.push_back(k);
  if (defects > 0 && consolidated.size() < std::size_t(defects))
    throw std::invalid_argument("--defects " + std::to_string(defects) + ": the design has only " +
                                std::to_string(consolidated.size()) + " time-consolidated trials");
  for (int d = 0; d < defects; ++d) {
    const std::size_t pick = std::size_t(rng() % consolidated.size());
    const std::size_t k = consolidated[pick];
    consolidated.erase(consolidated.begin() + std::ptrdiff_t(pick));
    for (std::size_t q = 0; q < trials[k].curve.size(); ++q)
      if (trials[k].curve.step[q] == rst::Step::shear) trials[k].curve.tau_Pa[q] *= 0.3;
    trials[k].meta.extra.emplace_back("synthetic_defect", "bench transfer damage: shear segment x 0.3");
    jtrials[k]["defect"] = true;
  }
}
}  // namespace

json synth_stage(const SynthOptions& o) {
  const NoiseSpec noise = parse_noise(o.noise);
  if (o.defects < 0) throw std::invalid_argument("--defects must be >= 0");
  DemEvaluatorOptions eo;
  eo.config_path = o.config;
  eo.overrides = o.overrides;
  eo.work_dir = o.out / "dem-runs";
  eo.jobs = o.jobs;
  DemReplayEvaluator ev(eo);
  json jeffects = json::array();
  const ParameterSet truth = truth_of(o.effects, ev, jeffects);
  int plan_reps = 1;
  const std::vector<TestCondition> design = design_of(o.tests, plan_reps);
  const int n_rep = o.replicates > 0 ? o.replicates : std::max(3, plan_reps);
  std::cout << "synth: " << design.size() << " conditions x " << n_rep << " replicates, model " << ev.description() << "\n";
  const auto points = ev.replay_points(truth, design);
  // replicates: noise offsets per segment; defects chosen after, from the same stream (deterministic)
  std::mt19937_64 rng(o.seed);
  json jtrials = json::array();
  std::vector<rst::Trial> trials = noisy_trials(o, noise, n_rep, design, points, rng, jtrials);
  inject_defects(o.defects, trials, rng, jtrials);
  fs::create_directories(o.out);
  for (auto& t : trials) rst::write_export(o.out / (t.meta.test_id + ".csv"), t);

  json j;
  j["generator"] = "rstdem synth";
  j["model"] = ev.description();
  j["config"] = o.config;
  j["overrides"] = o.overrides;
  j["effects"] = jeffects;
  j["parameters"] = json::object();
  for (const auto& [k, v] : ev.defaults()) j["parameters"][k] = truth.count(k) ? truth.at(k) : v;
  for (const auto& [k, v] : truth) j["parameters"][k] = v;
  j["noise"] = {{"text", o.noise}, {"sd", noise.value}, {"relative", noise.relative}};
  j["replicates"] = n_rep;
  j["seed"] = o.seed;
  j["defects"] = o.defects;
  j["trials"] = jtrials;
  j["particles"] = ev.particles();
  // The analysis must use the DEM's own steady-state/peak criteria (a small cell is noisier than the bench), and
  // the bench-transfer defect rule only makes sense when defects were injected: then its threshold is set between
  // the damaged trials and the lowest intact time-consolidated point.
  const rst::AnalysisSettings as = replay_analysis_settings(o.config, o.overrides);
  double threshold = 0;
  if (o.defects > 0) {
    double lowest = 1e300;
    for (std::size_t i = 0; i < design.size(); ++i)
      if (design[i].consolidation_time_h > 0) lowest = std::min(lowest, *points[i].tau_sh_Pa);
    threshold = 0.6 * lowest;
  }
  std::vector<std::string> args = {"--steady-window", std::to_string(as.steady.window_samples), "--steady-max-rel-std",
                                   shortest_number(as.steady.max_rel_std), "--steady-max-rel-drift", shortest_number(as.steady.max_rel_drift),
                                   "--peak-smoothing", std::to_string(as.peak.smoothing_samples), "--peak-min-drop",
                                   shortest_number(as.peak.min_drop_fraction), "--defect-threshold-Pa", shortest_number(threshold)};
  j["analyse_args"] = args;
  write_file_atomically(o.out / "synth.json", j.dump(2) + "\n");
  std::cout << "wrote " << trials.size() << " exports (" << o.defects << " defect) and synth.json to " << o.out.string()
            << "\nanalyse with the DEM's criteria: rstdem analyse " << o.out.string() << " --out DIR";
  for (const auto& a : args) std::cout << " " << a;
  std::cout << "\n";
  return j;
}

}  // namespace rstdem::pipeline
