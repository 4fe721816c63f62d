// rstdem synth --config C --test PLAN... [--effect NAME=VALUE...] [--noise SD] --out DIR: the options of
// synth_stage (measured/synth.hpp).
#include <iostream>

#include <boost/program_options.hpp>

#include "rstdem/common/ini.hpp"
#include "rstdem/pipeline/measured/synth.hpp"

namespace rstdem::pipeline {
namespace po = boost::program_options;

int cmd_synth(int argc, char** argv) {
  std::string config, out, noise_text = "0";
  std::vector<std::string> tests, effects;
  int replicates = 0, defects = 0;
  unsigned jobs = 0;
  std::uint64_t seed = 1;
  po::options_description opts(
      "rstdem synth --config C --test PLAN_OR_EXPORT... [--effect NAME=VALUE...] [--noise SD] --out DIR\n"
      "Replays the test design in the DEM with hidden effects on and writes raw exports (one per replicate) that\n"
      "`rstdem analyse DIR` reads like measurements, plus DIR/synth.json (the truth). Replicates share the DEM\n"
      "replay and differ by the measurement noise: independent Gaussian draws d_pre, d_sh scale the preshear and\n"
      "the shear-to-failure segment by 1 + d/tau (peak position and relative fluctuation kept). `--section.key VALUE` overrides apply to the model.\n"
      "options");
  opts.add_options()("help,h", "this help")("config,c", po::value(&config), "DEM scenario config")(
      "test", po::value(&tests)->multitoken()->composing(), "test plans (docs/replay.md) or exports giving the design")(
      "effect", po::value(&effects)->multitoken()->composing(),
      "NAME=VALUE: registry effect NAME with its amplitude (first parameter) = VALUE, its other parameters at their "
      "on-values; or KEY=VALUE for any config key")(
      "noise", po::value(&noise_text), "replicate noise: standard deviation of tau_pre and tau_sh in Pa, or a percentage of them (5%)")(
      "replicates", po::value(&replicates), "replicates per condition (default: the plan's, at least 3)")(
      "defects", po::value(&defects), "defect trials: this many time-consolidated trials damaged in the bench transfer "
                                      "(shear segment x 0.3; the thesis' 2000 Pa rule should drop them)")(
      "seed", po::value(&seed), "noise seed")("jobs,j", po::value(&jobs), "replay groups run concurrently")(
      "out,o", po::value(&out), "output DIR");
  po::variables_map vm;
  const auto overrides = ini::parse_tool_command_line(argc, argv, opts, vm);
  if (vm.count("help")) {
    std::cout << opts << "\n";
    return 0;
  }
  if (config.empty() || tests.empty() || out.empty()) {
    std::cerr << opts << "\nerror: need --config, --test and --out\n";
    return 2;
  }
  SynthOptions o;
  o.config = config;
  o.overrides = overrides;
  o.tests.assign(tests.begin(), tests.end());
  o.effects = effects;
  o.noise = noise_text;
  o.replicates = replicates;
  o.defects = defects;
  o.seed = seed;
  o.jobs = jobs;
  o.out = out;
  synth_stage(o);
  return 0;
}

}  // namespace rstdem::pipeline
