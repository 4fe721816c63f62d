// rstdem replay --config C --test EXPORT_OR_PLAN... --out DIR: DEM replay of ring shear tests (docs/replay.md).
#include <boost/program_options.hpp>
#include <csignal>
#include <cstdio>
#include <iostream>

#include "rstdem/common/ini.hpp"
#include "rstdem/dem/scenarios/shear_cell.hpp"
#include "rstdem/pipeline/replay/replay.hpp"

namespace rstdem::pipeline {
namespace po = boost::program_options;

namespace {
std::atomic<bool> g_replay_interrupt{false};
extern "C" void replay_on_signal(int) { g_replay_interrupt.store(true); }
}  // namespace

int cmd_replay(int argc, char** argv) {
  std::string config, out;
  std::vector<std::string> tests;
  ReplayOptions opt;
  po::options_description opts(
      "rstdem replay --config C --test EXPORT_OR_PLAN... --out DIR [--section.key VALUE ...]\n"
      "Replays measured raw exports or test plans in the DEM shear cell; writes DIR/curves/*.csv (raw export\n"
      "format), DIR/summary.json (+ points.csv, qc.csv, analysis.h5), DIR/replay.h5. Ctrl-C / kill leaves a\n"
      "checkpoint in DIR/work; rerunning the same command resumes");
  opts.add_options()("help,h", "this help")("config,c", po::value(&config), "scenario config (e.g. data/configs/fast.ini)")(
      "test,t", po::value(&tests)->multitoken(), "raw exports, folders of exports, or plan INI files")(
      "out,o", po::value(&out), "output folder")("vtk-every", po::value(&opt.vtk_every_samples)->default_value(0),
                                                 "VTK particle frames every N curve samples (DIR/vtk; 0 = off)")(
      "quiet,q", "no progress lines")(
      "threads", po::value<int>(), "OpenMP threads of the DEM engine (= --simulation.threads N; default 1, same results)");
  po::variables_map vm;
  std::vector<std::string> overrides = ini::parse_tool_command_line(argc, argv, opts, vm);
  if (vm.count("help")) {
    std::cout << opts << "\n";
    return 0;
  }
  po::notify(vm);
  if (config.empty() || tests.empty() || out.empty()) {
    std::cerr << opts << "\nerror: need --config, --test and --out\n";
    return 2;
  }
  if (vm.count("threads")) {
    if (vm["threads"].as<int>() < 1) {
      std::cerr << "error: --threads must be >= 1\n";
      return 2;
    }
    overrides.push_back("--simulation.threads");
    overrides.push_back(std::to_string(vm["threads"].as<int>()));
  }
  opt.out_dir = out;
  opt.progress = !vm.count("quiet");
  opt.interrupt = &g_replay_interrupt;
  std::signal(SIGINT, replay_on_signal);
  std::signal(SIGTERM, replay_on_signal);
  std::vector<std::filesystem::path> paths(tests.begin(), tests.end());
  const ReplayPlan plan = load_tests(paths);
  try {
    const ReplayResult r = replay(config, overrides, plan, opt);
    print_replay_table(r, out);
  } catch (const dem::scenarios::Interrupted& e) {
    std::fprintf(stderr, "replay %s; rerun the same command to resume\n", e.what());
    return 130;
  }
  return 0;
}

}  // namespace rstdem::pipeline
