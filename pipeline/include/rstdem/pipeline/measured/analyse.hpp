#pragma once
// The analyse stage (`rstdem analyse`, and `rstdem run`'s first step): raw RST exports or points tables -> yield
// loci, flow function, CIs in a results folder (rst_analysis/analysis.hpp; docs/analysis.md).
#include <filesystem>
#include <optional>
#include <vector>

#include "rstdem/rst_analysis/analysis.hpp"

namespace rstdem::pipeline {

struct AnalyseStageOptions {
  std::vector<std::filesystem::path> inputs;  ///< raw exports, folders (recursive *.csv) or points tables
  std::filesystem::path out;                  ///< summary.json, points.csv, qc.csv, analysis.h5
  rst::AnalysisSettings settings;
  std::optional<rst::Rst01Parameters> rst01;  ///< RST-01.pc inputs (a force column per normal stress)
  bool quiet = false;                         ///< no summary table on stdout
};

void analyse_stage(const AnalyseStageOptions& o);

}  // namespace rstdem::pipeline
