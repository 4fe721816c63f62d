#include "model_spec.hpp"

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/model/analytic_evaluator.hpp"
#include "rstdem/pipeline/calibrate/calibrate.hpp"

#include "rstdem/pipeline/liggghts/deck.hpp"

namespace rstdem::pipeline::cli {
namespace po = boost::program_options;
using nlohmann::json;

void add_model_options(po::options_description& opts, ModelArgs& a) {
  opts.add_options()("model", po::value(&a.model),
                     "analytic:FILE (closed-form stand-in) | dem:CONFIG or CONFIG.ini (DEM replay; `--section.key VALUE` "
                     "overrides apply to every replay) | liggghts:CONFIG_OR_DECK (each run an exported LIGGGHTS deck, "
                     "docs/liggghts.md; DECK = a folder of rstdem export liggghts: its config and overrides)")(
      "liggghts-ranks", po::value(&a.liggghts_ranks)->default_value(1),
      "liggghts model: MPI ranks per LIGGGHTS run (mpirun -np N)")(
      "free", po::value(&a.free)->composing(), "free parameter KEY:LOWER:UPPER[:log] (repeatable; default: friction "
                                                "and surface energy)")(
      "jobs,j", po::value(&a.jobs), "DEM: replay groups run concurrently (default: number of cores)")(
      "settle-travel-factor", po::value(&a.settle_travel_factor)->default_value(3.0),
      "DEM: a replay whose preshear does not settle within procedure.preshear_max_displacement_m is replayed with "
      "the limit times this factor; one that still does not settle is left out of the fits with its reason (1 = no "
      "rerun)")(
      "model-seeds", po::value(&a.model_seeds),
      "DEM: seeds used to measure the model's packing scatter, added to the weights (default 3; 0 = none)")(
      "budget", po::value(&a.budget), "GP calibration: model evaluations per fit (default: analytic 40, DEM 14)")(
      "force-lm", po::bool_switch(&a.force_lm), "allow least squares (lm) through the DEM replay, whose chaotic "
                                                 "response defeats finite differences (refused otherwise)");
}

void require_smooth_model(const ModelSpec& spec, const ModelArgs& a, const std::string& what) {
  if (!spec.dem || a.force_lm) return;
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
    o.work_dir = cache && *cache ? std::filesystem::path(cache) : out / "dem-runs";
    o.jobs = a.jobs;
    if (!(a.settle_travel_factor >= 1.0)) throw std::invalid_argument("--settle-travel-factor must be >= 1");
    o.settle_travel_factor = a.settle_travel_factor;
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

}  // namespace rstdem::pipeline::cli
