// The analyse stage (measured/analyse.hpp).
#include "rstdem/pipeline/measured/analyse.hpp"

#include <iostream>

namespace rstdem::pipeline {

void analyse_stage(const AnalyseStageOptions& o) {
  const auto input = rst::load_inputs(o.inputs, o.rst01);
  const auto result = rst::analyse(input, o.settings);
  rst::write_results(o.out, result, input);
  if (!o.quiet)
    std::cout << rst::human_summary(result) << "results: " << o.out.string() << "/{summary.json,points.csv,qc.csv,analysis.h5}\n";
}

}  // namespace rstdem::pipeline
