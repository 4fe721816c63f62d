// The sweep's tasks (tasks.hpp).
#include "rstdem/pipeline/sweep/tasks.hpp"

#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "rstdem/common/text.hpp"
#include "rstdem/pipeline/model/analytic_evaluator.hpp"
#include "rstdem/pipeline/replay/replay.hpp"

namespace rstdem::pipeline {
namespace fs = std::filesystem;

std::string file_fingerprint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::uint64_t h = fnv1a_64(ss.str());
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return path + "#" + b;
}

namespace {
std::string tests_fingerprint(const std::vector<std::string>& tests) {
  std::string ids;
  for (const auto& t : tests) ids += " " + file_fingerprint(t);
  return "; tests" + ids;
}

ReplayPlan load(const std::vector<std::string>& tests) { return load_tests(std::vector<fs::path>(tests.begin(), tests.end())); }
}  // namespace

SweepJob analytic_sweep_job(const std::string& model_file, const std::vector<std::string>& tests) {
  SweepJob job;
  job.conditions = test_conditions(load(tests), true);
  ParameterSet file_params;
  if (!model_file.empty()) {
    std::ifstream in(model_file);
    if (!in) throw std::runtime_error("cannot open model file " + model_file);
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.contains("parameters"))
      for (const auto& [k, v] : j["parameters"].items()) file_params[k] = v.get<double>();
  }
  const SweepTask eval = evaluator_task([] { return std::make_unique<AnalyticCellEvaluator>(); });
  job.task = [eval, file_params](const RunSpec& spec) {
    RunSpec s = spec;
    for (const auto& [k, v] : file_params) s.parameters.emplace(k, v);  // emplace: the plan's values win
    return eval(s);
  };
  job.description = "analytic stand-in (" + AnalyticCellEvaluator().description() + "): " +
                    (model_file.empty() ? std::string("defaults") : file_fingerprint(model_file)) + tests_fingerprint(tests);
  return job;
}

SweepJob dem_sweep_job(const std::string& config, const std::vector<std::string>& overrides,
                       const std::vector<std::string>& tests, const fs::path& work_dir, const std::atomic<bool>* interrupt) {
  const ReplayPlan plan = load(tests);
  SweepJob job;
  job.conditions = test_conditions(plan, false);
  job.task = [=](const RunSpec& spec) {
    std::vector<std::string> ov = overrides;
    for (const auto& [k, v] : spec.parameters) {
      ov.push_back("--" + k);
      ov.push_back(shortest_number(v));
    }
    ReplayOptions opt;
    opt.out_dir = work_dir / spec.run_id;  // the replay's own checkpoints resume a run that was in flight
    opt.progress = false;
    opt.interrupt = interrupt;
    const ReplayResult r = replay(config, ov, plan, opt);
    RunResult out;
    std::string missing;
    for (const ReplayPoint& p : r.points) {
      const std::string& id = p.condition.test_id;
      if (p.tau_sh_Pa) out.outputs["tau_sh_Pa:" + id] = *p.tau_sh_Pa;
      else missing += (missing.empty() ? "" : "; ") + id + (p.failures.empty() ? "" : " (" + p.failures.front() + ")");
      if (p.tau_pre_Pa) out.outputs["tau_pre_Pa:" + id] = *p.tau_pre_Pa;
      out.outputs["steady_state_reached:" + id] = p.steady_state_reached ? 1.0 : 0.0;
      out.outputs["peak_found:" + id] = p.peak_found ? 1.0 : 0.0;
    }
    if (!missing.empty()) {
      out.status = RunStatus::failed;
      out.error = "no tau_sh for " + missing;
    }
    return out;
  };
  std::string ov;
  for (const auto& o : overrides) ov += " " + o;
  job.description = "DEM replay: " + file_fingerprint(config) + ov + tests_fingerprint(tests);
  return job;
}

}  // namespace rstdem::pipeline
