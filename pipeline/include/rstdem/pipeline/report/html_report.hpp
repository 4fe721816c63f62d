#pragma once
// The HTML report: one self-contained page (figures embedded as base64 PNG) with whatever a results folder holds,
// and a note for every section that has no data yet (sections and inputs: docs/viz.md, "Report").
#include <filesystem>
#include <string>
#include <vector>

#include "rstdem/viz/figures.hpp"

namespace rstdem::pipeline {

struct ReportOptions {
  std::filesystem::path dir;                       ///< results folder (summary.json, qc.csv, comparison.csv, ...)
  std::filesystem::path out;                       ///< the HTML file (empty: dir/report.html)
  std::vector<std::filesystem::path> model_curves; ///< replayed exports overlaid on the shear curves
  int max_curves = 6;                              ///< measured shear curves shown (from summary.json "inputs")
  std::string ci_key = "ci80";                     ///< "ci80" | "ci95"
  viz::FigureOptions figure;                       ///< size of every figure
};

struct ReportResult {
  std::filesystem::path file;
  int figures = 0;
  std::vector<std::string> sections_without_data;
};

/// Writes the page atomically (a temporary file renamed into place). A section whose input is missing gets a
/// "no data yet" note, one whose input cannot be read or rendered an error note: neither stops the report.
/// Throws std::runtime_error for a folder that does not exist or a bad ci_key.
ReportResult write_report(const ReportOptions& opt);

}  // namespace rstdem::pipeline
