#pragma once
// Building blocks of the HTML report (html_report.cpp): the page with its sections, tables and embedded figures,
// and the formatting of numbers read from the results' JSON. Internal to the report stage.
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rstdem/pipeline/report/render_inputs.hpp"

namespace rstdem::pipeline::report {

std::string esc(const std::string& s);
std::string base64(const std::string& in);
/// Stresses in Pa as whole pascals (no exponent) from 1000 on, otherwise `prec` significant digits; "–" for NaN.
std::string fmt(double v, int prec = 4);
/// A number / string field of a JSON object, "–" when absent or of another type.
std::string jnum(const nlohmann::json& j, const char* k, int prec = 4);
std::string jstr(const nlohmann::json& j, const char* k);
/// Any JSON number with `prec` significant digits ("–" otherwise).
std::string num(const nlohmann::json& v, int prec = 4);
/// "mean [lo, hi]" of a summary.json quantities entry.
std::string with_ci(const nlohmann::json& q, const char* k, const std::string& ci);
/// An entry's "warnings", joined by "; ".
std::string warnings(const nlohmann::json& j);
/// A CSV file with a header line (qc.csv) as rows keyed by column name; '#' lines and blank lines skipped.
std::vector<std::map<std::string, std::string>> read_csv_rows(const std::filesystem::path& f);

extern const char* const kStyle;
/// Sets data-images-loaded on <body> so a headless browser (and the test) can tell every figure decoded.
extern const char* const kScript;

class Page {
public:
  std::ostringstream body;
  std::vector<std::string> missing;  // section titles without data
  int figures = 0;

  void section(const std::string& id, const std::string& title);
  void end() { body << "</section>\n"; }
  void no_data(const std::string& what);
  void error(const std::string& what, const std::exception& e);
  /// Renders a figure and embeds it; a failure is reported in the page, not fatal to the report.
  void figure(RenderRequest r, const std::string& caption, const viz::FigureOptions& opt);
  void paragraph(const std::string& text, const std::string& cls = "");
  void table(const std::string& cls, const std::vector<std::string>& head,
             const std::vector<std::vector<std::string>>& rows);

private:
  std::string current_;
};

}  // namespace rstdem::pipeline::report
