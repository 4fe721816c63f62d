// rstdem compare --measured DIR --model DIR --out DIR: model vs measurement, point by point.
#include <iostream>

#include <boost/program_options.hpp>

#include "rstdem/pipeline/compare/compare.hpp"

namespace rstdem::pipeline {

int cmd_compare(int argc, char** argv) {
  namespace po = boost::program_options;
  std::string measured, model, out;
  po::options_description opts("rstdem compare: model vs measurement, point by point\noptions");
  opts.add_options()("help,h", "this help")("measured", po::value(&measured)->required(),
                                            "DIR written by `rstdem analyse` from the experiments (summary.json)")(
      "model", po::value(&model)->required(), "DIR written by `rstdem analyse` from the simulations")(
      "out", po::value(&out)->required(), "output DIR (comparison.json, comparison.csv)");
  po::variables_map vm;
  po::store(po::parse_command_line(argc, argv, opts), vm);
  if (vm.count("help")) {
    std::cout << opts << "\nMetrics and CSV columns: docs/calibration.md, \"Compare\".\n";
    return 0;
  }
  po::notify(vm);
  compare_stage(measured, model, out);
  return 0;
}

}  // namespace rstdem::pipeline
