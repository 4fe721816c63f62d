#include "rstdem/common/cores.hpp"
#include "rstdem/common/text.hpp"
#include "rstdem/pipeline/model/dem_evaluator.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iomanip>
#include <optional>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "rstdem/common/ini.hpp"
#include "rstdem/dem/config.hpp"
#include "rstdem/dem/scenarios/scenario_config.hpp"
#include "rstdem/pipeline/liggghts/deck.hpp"
#include "rstdem/pipeline/replay/replay.hpp"
#include "rstdem/pipeline/sweep/sweep.hpp"

namespace rstdem::pipeline {
namespace fs = std::filesystem;

namespace {
constexpr const char* kMoistureKey = "contact.liquid_bridge.moisture_wt_pct";
constexpr const char* kTravelKey = "procedure.preshear_max_displacement_m";
constexpr const char* kMethodKey = "consolidation.method";

std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open DEM config " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The schema load_scenario_config reads ([material] ... [consolidation]).
boost::program_options::options_description full_schema() {
  boost::program_options::options_description schema;
  schema.add(dem::dem_options()).add(dem::scenarios::scenario_options());
  return schema;
}

// "--a.b", "v", ... -> ordered map (later wins), validating the pairing.
std::map<std::string, std::string> override_map(const std::vector<std::string>& ov) {
  std::map<std::string, std::string> m;
  for (std::size_t i = 0; i < ov.size(); ++i) {
    if (ov[i].rfind("--", 0) != 0 || i + 1 >= ov.size())
      throw std::invalid_argument("DEM overrides must be '--section.key VALUE' pairs; got '" + ov[i] + "'");
    m[ov[i].substr(2)] = ov[i + 1];
    ++i;
  }
  return m;
}
}  // namespace

DemReplayEvaluator::DemReplayEvaluator(DemEvaluatorOptions options) : opt_(std::move(options)) {
  if (opt_.work_dir.empty()) throw std::invalid_argument("DemReplayEvaluator: work_dir is required");
  // Validates the whole config (InputError with file/line/key) before any run starts.
  const auto scenario = dem::scenarios::load_scenario_config(opt_.config_path, opt_.overrides);
  travel_limit_m_ = scenario.cell.procedure.preshear_max_displacement_m;
  config_threads_ = scenario.cell.dem.simulation.threads;
  if (!(opt_.settle_travel_factor >= 1.0)) throw std::invalid_argument("DemReplayEvaluator: settle_travel_factor must be >= 1");
  const auto schema = full_schema();
  const auto cfg = ini::Config::load(opt_.config_path, schema, opt_.overrides);
  config_files_ = cfg.files();
  config_method_ = cfg.get<std::string>("consolidation.method");
  std::vector<std::string> keys;
  const ParameterSpace free = default_free();  // named: a range-for over a temporary's specs() would dangle
  for (const auto& q : free.specs()) keys.push_back(q.name);
  for (const auto& e : dem::effect_table()) {
    for (const auto& q : e.parameters) keys.push_back(q.key);
    for (const auto& [k, v] : e.requires_when_on)
      if (cfg.values().count(k)) config_text_[k] = cfg.get<std::string>(k);
  }
  for (const auto& k : keys) {
    const auto it = cfg.values().find(k);
    if (it != cfg.values().end() && !it->second.empty()) defaults_[k] = it->second.as<double>();
  }
}

std::string DemReplayEvaluator::description() const {
  std::string s = std::string(opt_.liggghts ? "LIGGGHTS run of the exported shear cell (" : "DEM replay of the shear cell (") +
                  opt_.config_path;
  if (!opt_.overrides.empty()) {
    s += " with";
    for (const auto& o : opt_.overrides) s += " " + o;
  }
  if (particles_) s += "; " + std::to_string(particles_) + " particles";
  return s + ")";
}

ParameterSet DemReplayEvaluator::defaults() const { return defaults_; }

ParameterSpace DemReplayEvaluator::default_free() {
  // Kalpoe (2024) Table 4.1/4.2: mu 0.1-1.0, surface energy 1-10 J/m2 at model scale (s = 7), i.e. 0.14-1.4 J/m2
  // real (surface energy scales with s, coarse_grain in dem/src/material.cpp). The surface-energy range is wider
  // (up to 4 J/m2 real): a free parameter stopped at its bound cannot absorb its share of a misfit, and diagnose
  // would then credit an effect collinear with it (e.g. pull_off for a missing ageing law).
  return ParameterSpace({{"material.static_friction", "-", 0.1, 0.9, false},
                         {"material.surface_energy_J_m2", "J/m2", 0.05, 4.0, false}});
}

EffectRegistry DemReplayEvaluator::registry() const {
  const auto schema = full_schema();
  EffectRegistry out;
  for (const Effect& e : EffectRegistry::builtin().effects()) {
    bool known = true;
    for (const auto& p : e.parameters) known = known && schema.find_nothrow(p.key, false) != nullptr;
    if (!known) {
      std::cerr << "[dem] effect '" << e.name << "' is not available in this build of the DEM model (a key of it is "
                << "not a config key: " << e.parameters.front().key << "); it is left out of the candidates\n";
      continue;
    }
    out.add(e);
  }
  return out;
}

std::vector<std::string> DemReplayEvaluator::overrides_for(const ParameterSet& full, const TestCondition& group) const {
  auto m = override_map(opt_.overrides);
  for (const auto& [k, v] : full) m[k] = shortest_number(v);
  // a condition's moisture is applied by replay() itself (ReplayCondition::moisture_wt_pct, condition_overrides)
  if (group.moisture_wt_pct) m.erase(kMoistureKey);
  // settings an effect that is on needs (dem/effect.hpp), unless the user set them or the config has them
  for (const auto& e : dem::effect_table()) {
    const auto& primary = e.parameters.front();
    const auto it = full.find(primary.key);
    if (it == full.end() || it->second == primary.off_value) continue;
    for (const auto& [k, v] : e.requires_when_on) {
      const auto c = config_text_.find(k);
      if (!m.count(k) && (c == config_text_.end() || c->second != v)) m[k] = v;
    }
  }
  std::vector<std::string> ov;
  for (const auto& [k, v] : m) {
    ov.push_back("--" + k);
    ov.push_back(v);
  }
  return ov;
}

std::vector<ReplayPoint> DemReplayEvaluator::replay_points(const ParameterSet& p, const std::vector<TestCondition>& conditions) {
  ParameterSet full = defaults();
  for (const auto& [k, v] : p) full[k] = v;
  return run(full, conditions);
}

Evaluation DemReplayEvaluator::do_evaluate(const ParameterSet& full, const std::vector<TestCondition>& conditions) {
  std::vector<std::string> excluded;
  const auto pts = run(full, conditions, &excluded);
  Evaluation e;
  e.excluded = excluded;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    // no peak within the shear travel (the curve still rising): the largest tau reached is a lower bound of the
    // model's strength there, which is what a fit needs to see (the model is too strong at that point)
    std::optional<double> tau = pts[i].tau_sh_Pa ? pts[i].tau_sh_Pa : pts[i].max_shear_tau_Pa;
    if (!tau && e.excluded[i].empty())
      e.excluded[i] = "no tau_sh for " + conditions[i].label() +
                      (pts[i].failures.empty() ? "" : " (" + pts[i].failures.front() + ")");
    e.tau_sh_Pa.push_back(tau.value_or(std::nan("")));
    e.tau_pre_Pa.push_back(pts[i].tau_pre_Pa.value_or(std::nan("")));
  }
  return e;
}

namespace {
// Runs f(k) for k in [0, n) on up to `jobs` threads (0 = hardware threads).
template <class F>
void for_each_parallel(std::size_t n, unsigned jobs, F&& f) {
  jobs = jobs ? jobs : available_cores();
  jobs = std::min<unsigned>(jobs, static_cast<unsigned>(n));
  if (jobs <= 1) {
    for (std::size_t k = 0; k < n; ++k) f(k);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < jobs; ++t)
    pool.emplace_back([&] {
      for (std::size_t k; (k = next.fetch_add(1)) < n;) f(k);
    });
  for (auto& th : pool) th.join();
}

}  // namespace

struct DemReplayEvaluator::Group {
  std::vector<std::size_t> members;        ///< indices into the evaluation's conditions
  std::vector<TestCondition> conditions;   ///< the members' conditions (the run id covers them)
  std::string key;                         ///< the run key of make_groups_ (a TestCondition::group_key())
  std::vector<std::string> overrides;
  fs::path dir;
  ReplayPlan plan;
  std::exception_ptr error;
  std::size_t particles = 0;
  ReplayResult result;
  bool steady = true;
  double travel_limit_m = 0.0;
};

// The run's folder: a hash of the config files, the engine, the overrides and the conditions (cache, resume).
void DemReplayEvaluator::assign_dir_(Group& g, const std::string& config_hash) const {
  std::string text = config_hash + (opt_.liggghts ? "|liggghts|" : "|");
  for (const auto& o : g.overrides) text += o + " ";
  char id[24];
  std::snprintf(id, sizeof id, "r%016llx", static_cast<unsigned long long>(fnv1a_64(text + run_id_for({}, g.conditions))));
  g.dir = opt_.work_dir / id;
}

std::vector<DemReplayEvaluator::Group> DemReplayEvaluator::make_groups_(const ParameterSet& full,
                                                                       const std::vector<TestCondition>& conditions,
                                                                       const std::string& config_hash) const {
  // One run per replay group of replay(): the storage times and stresses of a preshear branch from its checkpoint
  // (bit for bit the separate runs, docs/replay.md "Branching"), unless the consolidation time changes the
  // parameters from the filling on (method "after"). LIGGGHTS decks keep one run per condition group.
  auto run_key = [&](const TestCondition& c) {
    const auto ov = override_map(overrides_for(full, c));
    const auto m = ov.find(kMethodKey);
    if (opt_.liggghts || (m != ov.end() ? m->second : config_method_) == "after") return c.group_key();
    TestCondition shared = c;
    shared.consolidation_time_h = 0.0;
    shared.storage_stress_Pa = 0.0;
    return shared.group_key();
  };
  std::vector<Group> groups;
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < conditions.size(); ++i) {
    const auto key = run_key(conditions[i]);
    auto it = index.find(key);
    if (it == index.end()) it = index.emplace(key, groups.size()).first, groups.emplace_back().key = key;
    groups[it->second].members.push_back(i);
  }
  for (auto& g : groups) {
    g.overrides = overrides_for(full, conditions[g.members.front()]);
    const auto ov = override_map(g.overrides);  // the group's own limit when the overrides set one
    const auto limit = ov.find(kTravelKey);
    g.travel_limit_m = limit != ov.end() ? std::stod(limit->second) : travel_limit_m_;
    std::set<std::string> ids;
    for (auto i : g.members) {
      const TestCondition& c = conditions[i];
      g.conditions.push_back(c);
      ReplayCondition rc;
      rc.test_id = c.label();
      if (!ids.insert(rc.test_id).second) continue;  // duplicate condition: replayed once, both read it
      rc.sigma_pre_Pa = c.sigma_pre_Pa;
      rc.sigma_sh_Pa = c.sigma_sh_Pa;
      rc.consolidation_time_h = c.consolidation_time_h;
      rc.consolidation_stress_Pa = c.consolidation_time_h > 0 ? c.storage_stress_Pa : 0.0;
      rc.moisture_wt_pct = c.moisture_wt_pct;
      rc.sample = c.sample;
      rc.source = "DemReplayEvaluator";
      g.plan.conditions.push_back(rc);
    }
    g.plan.name = "evaluator";
    assign_dir_(g, config_hash);
  }
  return groups;
}

// One group's replay (rstdem's engine or LIGGGHTS), its health counted and said on one [dem] line.
void DemReplayEvaluator::run_group_(Group& g, bool rerun, int threads, std::mutex& log_mutex) {
  try {
    // the engine's threads: not in the run's key (the results do not depend on them, docs/dem-engine.md)
    std::vector<std::string> overrides = g.overrides;
    if (threads > 1) overrides.insert(overrides.end(), {"--simulation.threads", std::to_string(threads)});
    ReplayOptions ro;
    ro.out_dir = g.dir;  // finished points are read back, a point in flight resumes from its checkpoint
    ro.progress = false;
    ro.write_outputs = false;
    ro.interrupt = opt_.interrupt;
    const auto t0 = std::chrono::steady_clock::now();
    if (opt_.liggghts) {
      liggghts::EngineOptions e;
      e.ranks = opt_.liggghts_ranks;
      e.interrupt = opt_.interrupt;
      g.result = liggghts::liggghts_replay(opt_.config_path, g.overrides, g.plan, g.dir, e);
    } else {
      g.result = replay(opt_.config_path, overrides, g.plan, ro);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!g.result.points.empty()) g.particles = g.result.points.front().particles;
    g.steady = true;
    std::size_t no_peak = 0;
    for (const auto& p : g.result.points) {
      g.steady = g.steady && p.steady_state_reached;
      no_peak += !p.tau_sh_Pa && p.max_shear_tau_Pa;
    }
    bool servo_ok = true;
    for (const auto& w : g.result.warnings) servo_ok = servo_ok && w.find("the lid servo") == std::string::npos;
    std::lock_guard<std::mutex> lk(log_mutex);
    const std::string id = g.dir.filename().string();
    run_ids_.insert(id);
    if (!servo_ok) off_target_ids_.insert(id);
    if (no_peak) no_peak_ids_.insert(id);
    if (!opt_.progress) return;
    std::ostringstream os;
    os << "[dem] " << id << "  " << g.plan.conditions.size() << " points (" << g.key << ")  " << std::fixed
       << std::setprecision(1) << wall << " s";
    if (!g.steady)
      os << "  preshear NOT steady within " << std::defaultfloat << std::setprecision(3) << g.travel_limit_m << " m travel"
         << (rerun || opt_.settle_travel_factor <= 1.0 ? ": excluded from fits" : ": replayed with a longer limit");
    if (!servo_ok) os << "  normal stress off target (see the replay's warnings)";
    if (no_peak) os << "  " << no_peak << " point(s) without a peak: tau_sh = the largest tau of the shear step";
    std::cerr << os.str() << "\n";
  } catch (...) {
    g.error = std::current_exception();
  }
}

void DemReplayEvaluator::run_groups_(std::vector<Group>& groups, const std::vector<std::size_t>& which, bool rerun) {
  std::mutex log_mutex;
  // Groups on the cores: as many at once as there are cores when they fill whole waves; otherwise one at a time
  // with the engine's threads on every core (3 groups on 2 cores: 3 / 1.7 instead of 2 waves; a lone rerun 1.7x
  // faster). rstdem's engine only, and only when the config does not set its own thread count.
  const unsigned cores = opt_.jobs ? opt_.jobs : available_cores();
  const bool inner = !opt_.liggghts && config_threads_ <= 1 && cores > 1 && !which.empty() && which.size() % cores != 0;
  const unsigned jobs = inner ? 1u : cores;
  const int threads = inner ? int(cores) : 1;
  for_each_parallel(which.size(), jobs, [&](std::size_t k) { run_group_(groups[which[k]], rerun, threads, log_mutex); });
  for (auto k : which)
    if (groups[k].error) std::rethrow_exception(groups[k].error);
}

std::vector<ReplayPoint> DemReplayEvaluator::run(const ParameterSet& full, const std::vector<TestCondition>& conditions,
                                                 std::vector<std::string>* excluded) {
  std::string texts;
  for (const auto& f : config_files_) texts += file_text(f);  // the config and the files it is based_on
  const std::string config_hash = shortest_number(double(fnv1a_64(texts) >> 11));
  std::vector<Group> groups = make_groups_(full, conditions, config_hash);
  std::vector<std::size_t> all(groups.size());
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = k;
  run_groups_(groups, all, false);
  // adaptive preshear: the groups that did not settle, once more with the longer travel limit
  std::vector<std::size_t> again;
  if (opt_.settle_travel_factor > 1.0)
    for (std::size_t k = 0; k < groups.size(); ++k)
      if (!groups[k].steady) again.push_back(k);
  for (auto k : again) {
    Group& g = groups[k];
    rerun_ids_.insert(g.dir.filename().string());
    char limit[32];  // 6 digits: 3 x 0.006 is 0.018, not 0.018000000000000002, in the run's key and its reason
    std::snprintf(limit, sizeof limit, "%.6g", g.travel_limit_m * opt_.settle_travel_factor);
    g.travel_limit_m = std::stod(limit);
    auto m = override_map(g.overrides);
    m[kTravelKey] = limit;
    g.overrides.clear();
    for (const auto& [key, v] : m) g.overrides.insert(g.overrides.end(), {"--" + key, v});
    assign_dir_(g, config_hash);
  }
  run_groups_(groups, again, true);

  std::vector<ReplayPoint> out(conditions.size());
  if (excluded) excluded->assign(conditions.size(), std::string());
  for (auto& g : groups) {
    particles_ = std::max(particles_, g.particles);
    if (!g.steady) unsteady_ids_.insert(g.dir.filename().string());
    std::map<std::string, const ReplayPoint*> by_id;
    for (const auto& p : g.result.points) by_id[p.condition.test_id] = &p;
    for (auto i : g.members) {
      const auto it = by_id.find(conditions[i].label());
      if (it == by_id.end()) throw std::logic_error("DEM replay " + g.dir.string() + " lacks " + conditions[i].label());
      out[i] = *it->second;
      if (excluded && !g.steady && !opt_.keep_unsettled)
        (*excluded)[i] = "preshear of " + g.key + " not steady within " + shortest_number(g.travel_limit_m) +
                         " m travel (run " + g.dir.filename().string() + ")";
    }
  }
  return out;
}

double DemReplayEvaluator::relative_seed_scatter(const ParameterSet& p, const std::vector<TestCondition>& conditions, int seeds) {
  if (seeds < 2) throw std::invalid_argument("relative_seed_scatter: need >= 2 seeds");
  std::vector<std::vector<double>> v(conditions.size());
  for (int s = 1; s <= seeds; ++s) {
    ParameterSet q = p;
    q["simulation.seed"] = s;
    const Evaluation e = evaluate_full(q, conditions);
    for (std::size_t i = 0; i < e.tau_sh_Pa.size(); ++i)
      if (e.excluded.empty() || e.excluded[i].empty()) v[i].push_back(e.tau_sh_Pa[i]);  // settled seeds only
  }
  double acc = 0;
  for (const auto& x : v) {
    if (x.size() < 2)
      throw std::runtime_error("packing scatter: fewer than 2 of " + std::to_string(seeds) +
                               " seeds gave a usable tau_sh (the others did not settle; see the [dem] lines)");
    double m = 0, ss = 0;
    for (double y : x) m += y / double(x.size());
    for (double y : x) ss += (y - m) * (y - m);
    const double sd = std::sqrt(ss / double(x.size() - 1));
    acc += m != 0 ? (sd / m) * (sd / m) : 0.0;
  }
  return std::sqrt(acc / double(v.size()));
}

}  // namespace rstdem::pipeline
