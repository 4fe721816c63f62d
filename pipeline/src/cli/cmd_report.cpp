// rstdem report --in DIR [--out DIR/report.html]: one self-contained HTML page (figures embedded as base64 PNG)
// with whatever the folder's results allow, and a note for every section that has no data yet.
#include "rstdem/common/text.hpp"
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include <boost/program_options.hpp>

#include "rstdem/common/error.hpp"
#include "rstdem/pipeline/report/render_inputs.hpp"
#include "rstdem/rst_analysis/io.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rstdem::pipeline {

namespace {

std::string esc(const std::string& s) { return markup_escape(s); }

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16 | static_cast<unsigned char>(in[i + 1]) << 8 |
                       static_cast<unsigned char>(in[i + 2]);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16 | static_cast<unsigned char>(in[i + 1]) << 8;
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

std::string fmt(double v, int prec = 4) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream o;
  if (std::abs(v) >= 1000 && std::abs(v) < 1e9) {
    o << std::fixed << std::setprecision(0) << v;  // stresses in Pa: whole pascals, no exponent
  } else {
    o.precision(prec);
    o << v;
  }
  return o.str();
}
std::string jnum(const json& j, const char* k, int prec = 4) {
  return j.is_object() && j.contains(k) && j[k].is_number() ? fmt(j[k].get<double>(), prec) : "–";
}
std::string jstr(const json& j, const char* k) {
  return j.is_object() && j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : "–";
}
// "mean [lo, hi]" of a quantities entry.
std::string with_ci(const json& q, const char* k, const std::string& ci) {
  if (!q.contains(k) || !q[k].is_object()) return "–";
  const json& e = q[k];
  std::string s = jnum(e, "mean");
  if (e.contains(ci) && e[ci].is_array() && e[ci].size() == 2 && e[ci][0].is_number() && e[ci][1].is_number())
    s += " [" + fmt(e[ci][0].get<double>()) + ", " + fmt(e[ci][1].get<double>()) + "]";
  return s;
}
std::string warnings(const json& j) {
  std::string s;
  for (const auto& w : j.value("warnings", json::array()))
    if (w.is_string()) s += (s.empty() ? "" : "; ") + w.get<std::string>();
  return s;
}

std::vector<std::map<std::string, std::string>> read_csv_rows(const fs::path& f) {
  std::ifstream in(f);
  if (!in) throw std::runtime_error("cannot open " + f.string());
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto cells = rst::split_csv_line(line);
    if (header.empty()) {
      header = cells;
      continue;
    }
    std::map<std::string, std::string> r;
    for (std::size_t k = 0; k < header.size(); ++k) r[header[k]] = k < cells.size() ? cells[k] : "";
    rows.push_back(std::move(r));
  }
  return rows;
}

class Page {
public:
  std::ostringstream body;
  std::vector<std::string> missing;  // section titles without data
  int figures = 0;

  void section(const std::string& id, const std::string& title) {
    body << "<section id=\"" << id << "\">\n<h2>" << esc(title) << "</h2>\n";
    current_ = title;
  }
  void end() { body << "</section>\n"; }
  void no_data(const std::string& what) {
    body << "<p class=\"nodata\">No data yet: " << esc(what) << "</p>\n";
    missing.push_back(current_);
  }
  void error(const std::string& what, const std::exception& e) {
    body << "<p class=\"error\">" << esc(what) << ": " << esc(e.what()) << "</p>\n";
    std::cerr << "rstdem report: " << what << ": " << e.what() << "\n";
  }
  // Render a figure and embed it; a failure is reported in the page, not fatal to the report.
  void figure(RenderRequest r, const std::string& caption, const viz::FigureOptions& opt) {
    r.opt.width = opt.width;
    r.opt.height = opt.height;
    try {
      const viz::Figure f = render_figure(r);
      const fs::path tmp = fs::temp_directory_path() / ("rstdem_report_" + std::to_string(::getpid()) + "_" +
                                                        std::to_string(figures) + ".png");
      f.save(tmp);
      std::ifstream png(tmp, std::ios::binary);
      std::stringstream ss;
      ss << png.rdbuf();
      fs::remove(tmp);
      body << "<figure><img alt=\"" << esc(r.kind) << "\" data-kind=\"" << esc(r.kind) << "\" width=\"" << f.image.width
           << "\" height=\"" << f.image.height << "\" src=\"data:image/png;base64," << base64(ss.str())
           << "\"><figcaption>" << esc(caption) << "</figcaption></figure>\n";
      ++figures;
    } catch (const std::exception& e) {
      error("figure " + r.kind + " could not be rendered", e);
    }
  }
  void paragraph(const std::string& text, const std::string& cls = "") {
    body << "<p" << (cls.empty() ? "" : " class=\"" + cls + "\"") << ">" << esc(text) << "</p>\n";
  }
  void table(const std::string& cls, const std::vector<std::string>& head,
             const std::vector<std::vector<std::string>>& rows) {
    body << "<table class=\"" << cls << "\"><thead><tr>";
    for (const auto& h : head) body << "<th>" << esc(h) << "</th>";
    body << "</tr></thead><tbody>\n";
    for (const auto& r : rows) {
      body << "<tr>";
      for (const auto& c : r) body << "<td>" << esc(c) << "</td>";
      body << "</tr>\n";
    }
    body << "</tbody></table>\n";
  }

private:
  std::string current_;
};

const char* kStyle = R"css(
body { font-family: "DejaVu Sans", Arial, sans-serif; max-width: 1100px; margin: 2em auto; color: #111; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: .9em; }
th, td { border: 1px solid #bbb; padding: .25em .5em; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0; } img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; }
.nodata { color: #8a5a00; background: #fff6e0; padding: .5em; }
.error { color: #a00; background: #fee; padding: .5em; }
.fail { color: #a00; font-weight: bold; }
)css";

// Sets data-images-loaded on <body> so a headless browser (and the test) can tell every figure decoded.
const char* kScript = R"js(
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.every(function (i) { return i.complete && i.naturalWidth > 0; });
  document.body.dataset.imagesLoaded = ok ? 'all' : 'broken';
  document.body.dataset.imageCount = String(imgs.length);
  document.body.dataset.tableCount = String(document.getElementsByTagName('table').length);
});
)js";

}  // namespace

int cmd_report(int argc, char** argv) {
  namespace po = boost::program_options;
  std::string in_s, out_s;
  std::vector<std::string> model_curves;
  viz::FigureOptions fig;
  std::string ci = "ci80";
  int max_curves = 6;
  po::options_description opts("rstdem report --in DIR [--out DIR/report.html]: self-contained HTML report\noptions");
  opts.add_options()("help,h", "this help")("in", po::value(&in_s)->required(),
                                            "results folder (summary.json, points.csv, qc.csv, comparison.csv, "
                                            "contour.json, particle frames; any subset)")(
      "out", po::value(&out_s), "output HTML (default DIR/report.html)")(
      "model-curves", po::value(&model_curves)->multitoken(), "replayed export CSVs to overlay on the shear curves")(
      "max-curves", po::value(&max_curves)->default_value(6), "measured shear curves shown (from summary inputs)")(
      "ci", po::value(&ci)->default_value("ci80"), "confidence interval shown: ci80 | ci95")(
      "width", po::value(&fig.width)->default_value(1600), "figure width (px)")(
      "height", po::value(&fig.height)->default_value(1200), "figure height (px)");
  po::variables_map vm;
  po::store(po::parse_command_line(argc, argv, opts), vm);
  if (vm.count("help")) {
    std::cout << opts << "\nSections and inputs: docs/viz.md, \"Report\".\n";
    return 0;
  }
  po::notify(vm);
  if (ci != "ci80" && ci != "ci95") throw std::runtime_error("--ci must be ci80 or ci95");
  const fs::path dir(in_s);
  if (!fs::is_directory(dir)) throw std::runtime_error(in_s + ": not a folder");
  const fs::path out = out_s.empty() ? dir / "report.html" : fs::path(out_s);
  const std::string ci_text = ci == "ci95" ? "95 % CI" : "80 % CI";

  Page p;
  json summary;
  const bool has_summary = fs::is_regular_file(dir / "summary.json");
  if (has_summary) summary = read_json(dir / "summary.json");
  auto req = [&](const std::string& kind) {
    RenderRequest r;
    r.kind = kind;
    r.in = {dir};
    r.ci_key = ci;
    return r;
  };

  // --- analysis summary
  p.section("loci", "Yield loci and flow function");
  if (!has_summary) {
    p.no_data("summary.json (written by `rstdem analyse`)");
  } else {
    p.figure(req("yield-loci"), "Yield loci / time yield loci: shear points (mean, " + ci_text +
                                    "), fitted loci, steady-state and σc Mohr circles; one colour per consolidation time.",
             fig);
    p.figure(req("flow-function"), "Flow function σc over σ₁ with Jenike's ffc = 1, 2, 4, 10 lines.", fig);
    std::vector<std::vector<std::string>> rows;
    for (const auto& g : summary.value("groups", json::array())) {
      const json q = g.value("quantities", json::object());
      rows.push_back({jnum(g, "consolidation_time_h"), jnum(g, "sigma_pre_Pa"), jnum(g, "n_replicates"),
                      with_ci(q, "tau_c_Pa", ci), with_ci(q, "phi_lin_deg", ci), with_ci(q, "sigma_c_Pa", ci),
                      with_ci(q, "sigma_1_Pa", ci), with_ci(q, "ff_c", ci), jstr(g, "flow_class"), warnings(g)});
    }
    p.body << "<h3>Per group (mean [" << esc(ci_text) << "] over replicates)</h3>\n";
    p.table("groups", {"t (h)", "σpre (Pa)", "n", "τc (Pa)", "φlin (°)", "σc (Pa)", "σ₁ (Pa)", "ffc", "flow class", "warnings"},
            rows);
    rows.clear();
    for (const auto& l : summary.value("loci", json::array()))
      rows.push_back({jstr(l, "locus_id"), jnum(l, "consolidation_time_h"), jnum(l, "replicate"), jnum(l, "n_points"),
                      jnum(l, "tau_c_Pa"), jnum(l, "phi_lin_deg"), jnum(l, "r_squared"), jnum(l, "sigma_c_Pa"),
                      jnum(l, "sigma_1_Pa"), jnum(l, "ff_c"), jstr(l, "flow_class"), jstr(l, "sigma_1_source"),
                      warnings(l)});
    p.body << "<h3>Per locus</h3>\n";
    p.table("loci", {"locus", "t (h)", "replicate", "points", "τc (Pa)", "φlin (°)", "R²", "σc (Pa)", "σ₁ (Pa)", "ffc",
                     "flow class", "σ₁ from", "warnings"},
            rows);
  }
  p.end();

  // --- hopper design: only when `rstdem silo` wrote DIR/silo.json (a design step after the main job)
  if (fs::is_regular_file(dir / "silo.json")) {
    p.section("silo", "Hopper design (Jenike)");
    try {
      const json silo = read_json(dir / "silo.json");
      p.figure(req("silo"), "Flow functions (dashed: as extended for design, docs/silo.md) with the ff line and the "
                            "critical points; one colour per storage time, squares simulated.", fig);
      std::vector<std::vector<std::string>> rows;
      for (const auto& d : silo.value("designs", json::array()))
        rows.push_back({jnum(d, "consolidation_time_h"), jstr(d, "flow_function_source"), jstr(d, "hopper"),
                        jnum(d, "mass_flow_half_angle_deg"), jnum(d, "design_half_angle_deg"), jnum(d, "flow_factor"),
                        jnum(d, "sigma_crit_Pa"), jnum(d, "outlet_min_m", 3), jnum(d, "rho_b_kg_m3"), jstr(d, "status")});
      p.table("silo", {"t (h)", "flow function", "hopper", "θ limit (°)", "θ design (°)", "ff", "σcrit (Pa)",
                       "outlet (m)", "ρb (kg/m³)", "status"},
              rows);
      rows.clear();
      for (const auto& t : silo.value("next_tests", json::array()))
        rows.push_back({jnum(t, "consolidation_time_h"), jnum(t, "sigma_pre_Pa"), jnum(t, "expected_sigma_1_Pa")});
      if (!rows.empty()) {
        p.body << "<h3>Preshear levels that would complete the flow functions</h3>\n";
        p.table("silo-next", {"t (h)", "σpre (Pa)", "expected σ₁ (Pa)"}, rows);
      }
    } catch (const std::exception& e) {
      p.error("silo.json could not be read", e);
    }
    p.end();
  }

  // --- QC
  p.section("qc", "Quality control");
  if (fs::is_regular_file(dir / "qc.csv")) {
    try {
      const auto rows = read_csv_rows(dir / "qc.csv");
      std::vector<std::vector<std::string>> ex;
      for (const auto& r : rows)
        if (r.count("status") && r.at("status") == "excluded")
          ex.push_back({r.count("trial_id") ? r.at("trial_id") : "", r.count("file") ? r.at("file") : "",
                        r.count("consolidation_time_h") ? r.at("consolidation_time_h") : "",
                        r.count("sigma_sh_Pa") ? r.at("sigma_sh_Pa") : "", r.count("tau_sh_Pa") ? r.at("tau_sh_Pa") : "",
                        r.count("reason") ? r.at("reason") : ""});
      p.body << "<p>" << rows.size() << " trials read, " << rows.size() - ex.size() << " kept, " << ex.size()
             << " excluded.</p>\n";
      p.table("qc", {"trial", "file", "t (h)", "σsh (Pa)", "τsh (Pa)", "reason"}, ex);
    } catch (const std::exception& e) {
      p.error("qc.csv could not be read", e);
    }
  } else {
    p.no_data("qc.csv (written by `rstdem analyse`)");
  }
  p.end();

  // --- model vs measurement
  p.section("comparison", "Model vs measurement");
  if (fs::is_regular_file(dir / "comparison.csv")) {
    try {
      const auto pts = read_comparison_csv(dir / "comparison.csv");
      p.figure(req("parity"), "Model over measured τsh with the measurement's 80 % CI.", fig);
      p.figure(req("residuals"), "Residual per test condition; vermillion diamonds outside their CI bar mark where the model fails.",
               fig);
      std::vector<std::vector<std::string>> rows;
      double se = 0, ae = 0;
      int n = 0, outside = 0;
      for (const auto& q : pts) {
        const double res = q.model_Pa - q.measured_Pa;
        const bool out_ci = std::isfinite(res) && std::isfinite(q.ci_low_Pa) &&
                            (q.model_Pa < q.ci_low_Pa || q.model_Pa > q.ci_high_Pa);
        if (std::isfinite(res)) {
          se += res * res;
          ae += std::abs(res);
          ++n;
          outside += out_ci;
        }
        rows.push_back({q.condition, fmt(q.consolidation_time_h), fmt(q.sigma_sh_Pa), fmt(q.measured_Pa),
                        "[" + fmt(q.ci_low_Pa) + ", " + fmt(q.ci_high_Pa) + "]", fmt(q.model_Pa), fmt(res),
                        std::isfinite(res) ? (out_ci ? "outside" : "inside") : "–"});
      }
      p.body << "<p>" << n << " conditions with a model value; RMSE " << fmt(n ? std::sqrt(se / n) : NAN)
             << " Pa, mean absolute error " << fmt(n ? ae / n : NAN) << " Pa; <span class=\""
             << (outside ? "fail" : "") << "\">" << outside << " outside the 80 % CI</span>.</p>\n";
      p.table("comparison", {"condition", "t (h)", "σsh (Pa)", "measured (Pa)", "80 % CI (Pa)", "model (Pa)",
                             "residual (Pa)", "vs CI"},
              rows);
    } catch (const std::exception& e) {
      p.error("comparison.csv could not be read", e);
    }
  } else {
    p.no_data("comparison.csv (written by `rstdem compare`)");
  }
  p.end();

  // --- calibration
  p.section("calibration", "Calibration");
  auto num = [](const json& v, int prec = 4) {
    if (!v.is_number()) return std::string("–");
    std::ostringstream os;
    os.precision(prec);
    os << v.get<double>();
    return os.str();
  };
  // replays with an unsettled preshear (DemReplayEvaluator): a fit leaning on them fits bed states, not physics
  auto dem_health = [&](const json& j) {
    if (!j.contains("dem_runs")) return;
    const json& r = j["dem_runs"];
    const auto bad = r.value("preshear_not_steady", 0), all = r.value("distinct", 0), rerun = r.value("preshear_rerun", 0);
    if (rerun > 0)
      p.paragraph(std::to_string(rerun) + " of " + std::to_string(all) +
                  " DEM replays did not settle within the preshear travel limit and were replayed with a longer one "
                  "(adaptive preshear, docs/calibration.md).");
    if (bad > 0)
      p.paragraph("Warning: " + std::to_string(bad) + " of " + std::to_string(all) +
                  " DEM replays did not reach a steady preshear even then; their shear strengths are those of unsettled "
                  "beds and were left out of the fits (listed with their reasons in the JSON, \"excluded_evaluations\").");
    const auto off = r.value("stress_off_target", 0);
    if (off > 0)
      p.paragraph("Warning: in " + std::to_string(off) + " of " + std::to_string(all) +
                  " DEM replays the lid servo did not hold a target normal stress where tau is read; their tau belongs to "
                  "another normal stress (the replays' warnings).");
  };
  bool any_calibration = false;
  if (fs::is_regular_file(dir / "calibration.json")) {
    any_calibration = true;
    try {
      std::ifstream in(dir / "calibration.json");
      const json c = json::parse(in);
      p.paragraph("Method: " + c.value("method", std::string("?")) + "; model: " + c.value("evaluator", std::string("?")) +
                  "; " + num(c.value("n_dem_runs", json()), 6) + " DEM-equivalent runs.");
      std::vector<std::vector<std::string>> rows;
      for (const auto& q : c.value("parameters", json::array()))
        rows.push_back({q.value("name", std::string()), num(q.value("value", json())), num(q.value("std", json()), 2),
                        q.value("unit", std::string())});
      p.table("calibration", {"parameter", "value", "std", "unit"}, rows);
      std::string effects;
      for (const auto& e : c.value("effects", json::array())) effects += (effects.empty() ? "" : ", ") + e.get<std::string>();
      p.paragraph("Normalised RMSE " + num(c.value("nrmse_before", json()), 3) + " before, " + num(c.value("nrmse_after", json()), 3) +
                  " after" + (effects.empty() ? std::string() : " (with " + effects + ")") + ".");
      dem_health(c);
    } catch (const std::exception& e) {
      p.error("calibration.json could not be read", e);
    }
  }
  if (fs::is_regular_file(dir / "contour.json")) {
    any_calibration = true;
    p.figure(req("contour"), "Simulated τsh over the parameter grid; bold: iso-lines of the measured targets; "
                             "dot: their intersection (the calibrated parameter set).",
             fig);
  }
  if (!any_calibration) p.no_data("contour.json or calibration.json (written by `rstdem calibrate`)");
  p.end();

  // --- diagnosis
  p.section("diagnosis", "Diagnosis: which physical effect is missing");
  if (fs::is_regular_file(dir / "diagnosis.json")) {
    try {
      std::ifstream in(dir / "diagnosis.json");
      const json d = json::parse(in);
      const std::string verdict = d.value("verdict", std::string("?"));
      std::string head = "Verdict: " + verdict;
      if (d.contains("effect") && d["effect"].is_string()) head += " (" + d["effect"].get<std::string>() + ")";
      std::string changes;
      for (const auto& c : d.value("changes", json::array()))
        changes += (changes.empty() ? "" : " and ") + c.value("effect", std::string()) +
                   (c.value("direction", std::string()) == "weaker" ? " weaker" : "");
      head += ". Normalised RMSE after calibrating the free parameters " + num(d.value("nrmse_free", json()), 3) + ", " +
              (changes.empty() ? std::string("with the effect ") : "with " + changes + " ") +
              num(d.value("nrmse_with_effect", json()), 3) + ", noise level " + num(d.value("noise_nrmse", json()), 3) +
              "; " + num(d.value("n_dem_runs", json()), 6) + " DEM-equivalent runs.";
      p.paragraph(head, "verdict");
      for (const auto& r : d.value("reasons", json::array()))
        if (r.is_string()) p.paragraph(r.get<std::string>() + ".");
      dem_health(d);
      std::vector<std::vector<std::string>> rows;
      for (const auto& c : d.value("ranking", json::array())) {
        const json refit = c.value("refit", json::object());
        rows.push_back({c.value("effect", std::string()) + (c.value("direction", std::string()) == "weaker" ? " (weaker)" : ""),
                        refit.contains("delta_bic") ? num(refit["delta_bic"], 3) : std::string("-"),
                        num(c.value("explained_fraction", json()), 3), c.value("sentence", std::string())});
      }
      p.table("diagnosis", {"effect", "Delta BIC after refit", "linear screen", "finding"}, rows);
      for (const auto& t : d.value("ties", json::array())) {
        std::string names;
        for (const auto& e : t.value("effects", json::array())) names += (names.empty() ? "" : ", ") + e.get<std::string>();
        p.paragraph("Not separable on this test design: " + names + " (similarity " + num(t.value("similarity", json()), 3) + ").");
      }
      for (const auto& t : d.value("next_tests", json::array()))
        if (t.contains("sentence"))
          p.paragraph("Next test: " + t["sentence"].get<std::string>() + "." +
                      (t.contains("plan") ? " Plan file: " + t["plan"].get<std::string>() + "." : std::string()));
    } catch (const std::exception& e) {
      p.error("diagnosis.json could not be read", e);
    }
  } else {
    p.no_data("diagnosis.json (written by `rstdem diagnose`)");
  }
  p.end();

  // --- shear curves: the measured exports listed in summary.json, plus replayed ones if given
  p.section("curves", "Shear curves");
  {
    std::vector<fs::path> measured;
    if (has_summary)
      for (const auto& f : summary.value("inputs", json::array())) {
        if (!f.is_string() || static_cast<int>(measured.size()) >= max_curves) continue;
        fs::path path = f.get<std::string>();
        if (path.is_relative() && !fs::exists(path)) path = dir / path;
        // a folder input stands for its files, in the order analyse reads them (sorted by name)
        std::vector<fs::path> files;
        if (fs::is_directory(path)) {
          for (const auto& e : fs::directory_iterator(path))
            if (e.is_regular_file()) files.push_back(e.path());
          std::sort(files.begin(), files.end());
        } else {
          files.push_back(path);
        }
        for (const fs::path& file : files) {
          if (static_cast<int>(measured.size()) >= max_curves) break;
          try {
            if (fs::is_regular_file(file) && rst::detect_input_kind(file) == rst::InputKind::raw_export)
              measured.push_back(file);
          } catch (const std::exception&) {
            // not an export (e.g. a points table): nothing to plot
          }
        }
      }
    if (measured.empty() && model_curves.empty()) {
      p.no_data("raw export files (listed in summary.json \"inputs\") or --model-curves");
    } else {
      RenderRequest r = req("curves");
      r.in = measured;
      for (const auto& m : model_curves) r.model.emplace_back(m);
      if (r.in.empty()) std::swap(r.in, r.model);
      r.step = "shear";  // the shear-to-failure step, where measured and replayed peaks are compared
      p.figure(r, "Shear stress during the shear-to-failure step; measured solid, replayed dashed.", fig);
    }
  }
  p.end();

  // --- shear band: a replay's summary.json (rstdem run copies it as replay_summary.json)
  p.section("shear-band", "Shear band");
  {
    std::optional<fs::path> bands;
    for (const fs::path& f : {dir / "replay_summary.json", dir / "summary.json"})
      if (!bands && fs::is_regular_file(f) && read_json(f).contains("shear_bands")) bands = f;
    if (bands) {
      RenderRequest r = req("shear-band");
      r.in = {*bands};
      p.figure(r, "Mean grain velocity over the bed height in the shear to failure, as a fraction of the bottom's: "
                  "the band is where it falls from 1 to 0; its width in mean diameters in the legend (docs/replay.md, "
                  "\"Shear band\").", fig);
    } else {
      p.no_data("a replay's summary.json with \"shear_bands\" (replay_summary.json, copied there by rstdem run)");
    }
  }
  p.end();

  // --- particle bed
  p.section("bed", "Particle bed");
  {
    std::optional<fs::path> frames;
    for (const fs::path& d : {dir, dir / "vtk"})
      if (fs::is_directory(d)) try {
          locate_particle_frame(d);
          frames = d;
          break;
        } catch (const std::exception&) {
        }
    if (frames) {
      RenderRequest r = req("bed");
      r.in = {*frames};
      p.figure(r, "Last particle frame coloured by displacement since the start of its stage (shear band).", fig);
    } else {
      p.no_data("particle frames (*_particles.pvd / .vtp written by the replay's VTK output)");
    }
  }
  p.end();

  // --- assemble
  std::ostringstream html;
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char stamp[64];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rstdem report: " << esc(dir.string())
       << "</title>\n<style>" << kStyle << "</style>\n<script>" << kScript << "</script></head>\n<body>\n"
       << "<h1>rstdem report</h1>\n<p>Results folder <code>" << esc(fs::absolute(dir).string()) << "</code>, generated "
       << stamp << ".";
  if (has_summary) {
    html << " Analysis by " << esc(jstr(summary, "tool")) << " " << esc(jstr(summary, "version")) << ", "
         << summary.value("inputs", json::array()).size() << " input file(s)";
    if (summary.contains("qc"))
      html << "; " << jnum(summary["qc"], "n_kept") << " of " << jnum(summary["qc"], "n_trials") << " trials kept";
    html << ".";
  }
  html << "</p>\n";
  if (!p.missing.empty()) {
    html << "<p class=\"nodata\" id=\"missing\">Sections without data yet: ";
    for (std::size_t k = 0; k < p.missing.size(); ++k) html << (k ? ", " : "") << esc(p.missing[k]);
    html << ".</p>\n";
  }
  html << p.body.str() << "</body></html>\n";
  if (out.has_parent_path()) fs::create_directories(out.parent_path());
  const fs::path tmp = out.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << html.str();
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, out);
  std::cout << "wrote " << out.string() << " (" << p.figures << " figures; "
            << (p.missing.empty() ? std::string("all sections have data") : std::to_string(p.missing.size()) + " sections without data")
            << ")\n";
  return 0;
}

}  // namespace rstdem::pipeline
