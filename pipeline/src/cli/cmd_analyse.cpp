// rstdem analyse INPUT... --out DIR: RST exports / points tables -> yield loci, flow function, CIs (docs/analysis.md).
#include <boost/program_options.hpp>
#include <iostream>
#include <sstream>

#include "analyse_options.hpp"

namespace rstdem::pipeline {
namespace po = boost::program_options;

namespace cli {
std::optional<AnalyseStageOptions> parse_analyse(const std::vector<std::string>& args) {
  AnalyseStageOptions a;
  rst::AnalysisSettings& st = a.settings;
  std::vector<std::string> inputs;
  std::string out;
  std::vector<double> ci_extra, rst01_sigma;
  double bulk_density = 0.0;
  rst::Rst01Parameters rst01;
  po::options_description opts("rstdem analyse INPUT... --out DIR\n"
                               "INPUT: raw exports, folders (recursive *.csv) or points tables (detected by content)");
  opts.add_options()("help,h", "this help")("out,o", po::value(&out), "output folder (required)")(
      "ci", po::value(&ci_extra)->multitoken(), "extra confidence level(s) besides 0.8 and 0.95, e.g. --ci 0.9")(
      "defect-threshold-Pa", po::value(&st.qc.defect_threshold_Pa)->default_value(2000.0),
      "time-consolidated tau_sh below this are bench-transfer defects (0 disables)")(
      "exclude-sigma-sh-Pa", po::value(&st.qc.exclude_sigma_sh_Pa)->multitoken(),
      "leave out these shear normal-stress levels (thesis: 400)")(
      "steady-window", po::value(&st.steady.window_samples)->default_value(30), "preshear steady-state window [samples]")(
      "steady-max-rel-std", po::value(&st.steady.max_rel_std)->default_value(0.01), "max relative std of tau in the window")(
      "steady-max-rel-drift", po::value(&st.steady.max_rel_drift)->default_value(0.01),
      "max relative drift of tau across the window")(
      "peak-smoothing", po::value(&st.peak.smoothing_samples)->default_value(5), "moving-average width [samples, odd]")(
      "peak-min-drop", po::value(&st.peak.min_drop_fraction)->default_value(0.02),
      "the smoothed tau must fall this fraction below the peak afterwards")(
      "bulk-density-kg-m3", po::value(&bulk_density), "bulk density for ff_rho (overrides file headers)")(
      "reference", po::value(&st.reference_table), "reference table CSV (default: reference_table named in the exports)")(
      "reference-tolerance", po::value(&st.reference_tolerance)->default_value(0.02), "relative tolerance of the check")(
      "rst01-sigma-sh-Pa", po::value(&rst01_sigma)->multitoken(), "RST-01.pc inputs: normal stress per force column")(
      "rst01-area-m2", po::value(&rst01.area_m2)->default_value(0.022619), "RST-01.pc: shear area A")(
      "rst01-li-m", po::value(&rst01.li_m)->default_value(0.0776), "RST-01.pc: centre to shear zone li")(
      "rst01-lo-m", po::value(&rst01.lo_m)->default_value(0.1250), "RST-01.pc: centre to force point lo")(
      "quiet,q", "no summary table on stdout");
  po::options_description hidden;
  hidden.add_options()("input", po::value(&inputs)->multitoken());
  po::options_description all;
  all.add(opts).add(hidden);
  po::positional_options_description pos;
  pos.add("input", -1);
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(all).positional(pos).run(), vm);
  po::notify(vm);
  if (vm.count("help")) {
    std::cout << opts << "\n";
    return std::nullopt;
  }
  if (inputs.empty() || out.empty()) {
    std::ostringstream os;
    os << opts << "\nerror: need at least one INPUT and --out DIR";
    throw UsageError(os.str());
  }
  for (double l : ci_extra) {
    if (!(l > 0.0 && l < 1.0)) throw std::invalid_argument("--ci levels must lie in (0, 1)");
    bool dup = false;
    for (double e : st.ci_levels) dup = dup || e == l;
    if (!dup) st.ci_levels.push_back(l);
  }
  if (st.peak.smoothing_samples < 1 || st.peak.smoothing_samples % 2 == 0)
    throw std::invalid_argument("--peak-smoothing must be an odd number >= 1");
  if (st.steady.window_samples < 3) throw std::invalid_argument("--steady-window must be >= 3");
  if (vm.count("bulk-density-kg-m3")) st.bulk_density_kg_m3 = bulk_density;
  if (!rst01_sigma.empty()) {
    rst01.sigma_sh_Pa = rst01_sigma;
    a.rst01 = rst01;
  }
  a.inputs.assign(inputs.begin(), inputs.end());
  a.out = out;
  a.quiet = vm.count("quiet") > 0;
  return a;
}

}  // namespace cli

int cmd_analyse(int argc, char** argv) {
  std::optional<AnalyseStageOptions> a;
  try {
    a = cli::parse_analyse(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const cli::UsageError& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  if (a) analyse_stage(*a);
  return 0;
}

}  // namespace rstdem::pipeline
