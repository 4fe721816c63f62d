#include "rstdem/pipeline/model/model_spec.hpp"

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/model/analytic_evaluator.hpp"
#include "rstdem/pipeline/calibrate/calibrate.hpp"

#include "rstdem/pipeline/liggghts/deck.hpp"

namespace rstdem::pipeline {
using nlohmann::json;

void require_smooth_model(const ModelSpec& spec, const std::string& what) {
  if (!spec.dem || spec.force_lm) return;
  throw std::invalid_argument(what + " on the DEM model: least squares steps on finite differences, and a DEM "
                              "replay's response is chaotic at the packing scale (neighbouring parameter sets give "
                              "misfits that differ several-fold), so it stalls or follows noise. Use the GP "
                              "surrogate (the default), or pass --force-lm to run it anyway");
}

namespace {
ParameterSpec parse_free(const std::string& s) {
  std::vector<std::string> f;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ':');) f.push_back(t);
  if (f.size() < 3 || f.size() > 4 || (f.size() == 4 && f[3] != "log"))
    throw std::invalid_argument("--free '" + s + "': expected KEY:LOWER:UPPER[:log]");
  try {
    return {f[0], "-", std::stod(f[1]), std::stod(f[2]), f.size() == 4};
  } catch (const std::exception&) {
    throw std::invalid_argument("--free '" + s + "': LOWER and UPPER must be numbers");
  }
}
}  // namespace

ModelSpec load_model(const ModelArgs& a, const std::vector<std::string>& overrides, const std::filesystem::path& out) {
  ModelSpec m;
  const std::string analytic = "analytic:", dem = "dem:", lig = "liggghts:";
  const bool is_ini = a.model.size() > 4 && a.model.compare(a.model.size() - 4, 4, ".ini") == 0;
  if (a.model.rfind(analytic, 0) == 0) {
    if (!overrides.empty()) throw std::invalid_argument("config overrides (" + overrides.front() + ") need a DEM model");
    m.ev = std::make_unique<AnalyticCellEvaluator>();
    m.label = "analytic stand-in (" + m.ev->description() + ")";
    m.registry = EffectRegistry::builtin();
    const std::string file = a.model.substr(analytic.size());
    json j = json::object();
    if (!file.empty()) {
      std::ifstream in(file);
      if (!in) throw std::runtime_error("cannot open model file " + file);
      in >> j;
    }
    if (j.contains("parameters"))
      for (const auto& [k, v] : j["parameters"].items()) m.params[k] = v.get<double>();
    if (j.contains("free"))
      for (const auto& f : j["free"])
        m.free.push_back({f.at("name").get<std::string>(), f.value("unit", "-"), f.at("lower").get<double>(),
                          f.at("upper").get<double>(), f.value("log_scale", false)});
    else
      m.free = ParameterSpace({{AnalyticCellEvaluator::kMu, "-", 0.1, 1.0, false}, {AnalyticCellEvaluator::kGamma, "J/m2", 2.0, 10.0, false}});
    m.model_seeds = 0;
    m.gp_budget = a.budget > 0 ? std::size_t(a.budget) : 40;
  } else if (a.model.rfind(dem, 0) == 0 || a.model.rfind(lig, 0) == 0 || is_ini) {
    DemEvaluatorOptions o;
    o.liggghts = a.model.rfind(lig, 0) == 0;
    o.config_path = a.model.rfind(dem, 0) == 0 ? a.model.substr(dem.size()) : o.liggghts ? a.model.substr(lig.size()) : a.model;
    o.overrides = overrides;
    if (o.liggghts) {
      if (a.liggghts_ranks < 1) throw std::invalid_argument("--liggghts-ranks must be >= 1");
      o.liggghts_ranks = a.liggghts_ranks;
      // a deck folder of `rstdem export liggghts`: the model is its config with its overrides (then the command's)
      const std::filesystem::path manifest = std::filesystem::path(o.config_path) / liggghts::kManifest;
      if (std::filesystem::is_directory(o.config_path)) {
        std::ifstream in(manifest);
        if (!in) throw std::invalid_argument("--model liggghts:" + o.config_path + ": a folder without " + manifest.string());
        const json d = json::parse(in);
        o.config_path = d.at("config").get<std::string>();
        o.overrides = d.at("overrides").get<std::vector<std::string>>();
        o.overrides.insert(o.overrides.end(), overrides.begin(), overrides.end());
      }
    }
    const char* cache = std::getenv("RSTDEM_DEM_CACHE");
    o.work_dir = !a.cache_dir.empty() ? a.cache_dir : cache && *cache ? std::filesystem::path(cache) : out / "dem-runs";
    o.jobs = a.jobs;
    if (!(a.settle_travel_factor >= 1.0)) throw std::invalid_argument("--settle-travel-factor must be >= 1");
    o.settle_travel_factor = a.settle_travel_factor;
    o.keep_unsettled = a.keep_unsettled;
    auto ev = std::make_unique<DemReplayEvaluator>(o);
    m.dem = ev.get();
    m.registry = ev->registry();
    m.free = DemReplayEvaluator::default_free();
    m.ev = std::move(ev);
    m.label = m.ev->description();
    m.model_seeds = 3;
    m.gp_budget = a.budget > 0 ? std::size_t(a.budget) : 14;
  } else {
    throw std::invalid_argument("--model '" + a.model + "': expected analytic:FILE, dem:CONFIG, liggghts:CONFIG_OR_DECK or a CONFIG.ini");
  }
  if (!a.free.empty()) {
    m.free = ParameterSpace();
    for (const auto& f : a.free) m.free.push_back(parse_free(f));
    m.free = ParameterSpace(m.free.specs());  // validates the bounds
  }
  if (a.model_seeds >= 0) m.model_seeds = a.model_seeds;
  m.force_lm = a.force_lm;
  return m;
}

double apply_model_scatter(ModelSpec& m, std::vector<MeasuredPoint>& pts) {
  if (!m.dem || m.model_seeds < 2 || pts.empty()) return 0.0;
  const double rel = m.dem->relative_seed_scatter(m.params, conditions_of(pts), m.model_seeds);
  for (auto& p : pts) p.model_std_Pa = rel * std::abs(p.mean_Pa);
  std::cout << "model packing scatter over " << m.model_seeds << " seeds: " << 100.0 * rel
            << " % of tau (added to the weights)\n";
  return rel;
}

void add_dem_runs(const ModelSpec& m, json& j) {
  if (!m.dem) return;
  const std::size_t bad = m.dem->runs_preshear_not_steady(), off = m.dem->runs_stress_off_target();
  j["dem_runs"] = {{"distinct", m.dem->distinct_runs()}, {"preshear_rerun", m.dem->runs_preshear_rerun()},
                   {"preshear_not_steady", bad}, {"stress_off_target", off}, {"without_peak", m.dem->runs_without_peak()},
                   {"preshear_travel_limit_m", m.dem->preshear_travel_limit_m()},
                   {"settle_travel_factor", m.dem->settle_travel_factor()}, {"unsettled_kept", m.dem->keeps_unsettled()}};
  if (off)
    std::cerr << "warning: in " << off << " of " << m.dem->distinct_runs() << " DEM replays the lid servo did not hold a "
              << "target normal stress where tau is read (their tau belongs to another normal stress)\n";
  if (bad && m.dem->keeps_unsettled())
    std::cerr << "warning: " << bad << " of " << m.dem->distinct_runs() << " DEM replays did not reach a steady preshear "
              << "and were used in the fits (--keep-unsettled; see the [dem] lines; docs/calibration.md, Settled beds)\n";
  else if (bad)
    std::cerr << "warning: " << bad << " of " << m.dem->distinct_runs() << " DEM replays did not reach a steady preshear "
              << "even with the longer travel limit; their evaluations were left out of the fits (see the [dem] lines "
              << "and \"excluded_evaluations\"; docs/calibration.md, Limits)\n";
}

}  // namespace rstdem::pipeline
