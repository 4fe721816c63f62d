// The HTML report (html_report.hpp): one section per result file of the stages, each a member of Builder.
#include "rstdem/pipeline/report/html_report.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>

#include "html_page.hpp"
#include "rstdem/common/atomic_file.hpp"
#include "rstdem/rst_analysis/io.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rstdem::pipeline {
namespace {
using namespace report;

struct Builder {
  explicit Builder(const ReportOptions& opt) : o(opt) {}
  const ReportOptions& o;
  const fs::path& dir = o.dir;
  const viz::FigureOptions& fig = o.figure;
  const std::string& ci = o.ci_key;
  const std::string ci_text = ci == "ci95" ? "95 % CI" : "80 % CI";
  const int max_curves = o.max_curves;
  const std::vector<fs::path>& model_curves = o.model_curves;
  Page p;
  json summary;
  bool has_summary = false;

  RenderRequest req(const std::string& kind) const {
    RenderRequest r;
    r.kind = kind;
    r.in = {dir};
    r.ci_key = ci;
    return r;
  }
  void loci();
  void silo();
  void qc();
  void comparison();
  void calibration();
  void dem_health(const json& j);
  void diagnosis();
  void curves();
  void shear_band();
  void bed();
  std::string html() const;
};

// Yield loci and flow function, per group and per locus (summary.json of `rstdem analyse`).
void Builder::loci() {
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
}

// Hopper design: only when `rstdem silo` wrote dir/silo.json (a design step after the main job).
void Builder::silo() {
  if (!fs::is_regular_file(dir / "silo.json")) return;
  {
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
}

// The trials the analysis excluded, with their reasons (qc.csv).
void Builder::qc() {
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
}

// Model vs measurement per test condition (comparison.csv of `rstdem compare`).
void Builder::comparison() {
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
}

// Replays with an unsettled preshear (DemReplayEvaluator): a fit leaning on them fits bed states, not physics.
void Builder::dem_health(const json& j) {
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
}

// The calibrated parameters and the fit's DEM health (calibration.json, contour.json).
void Builder::calibration() {
  p.section("calibration", "Calibration");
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
}

// The verdict, the ranking of the effects, ties and the proposed next tests (diagnosis.json).
void Builder::diagnosis() {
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
}

// Shear curves: the measured exports listed in summary.json, plus replayed ones if given.
void Builder::curves() {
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
}

// Shear band: a replay's summary.json (rstdem run copies it as replay_summary.json).
void Builder::shear_band() {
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
}

// The last particle frame of the replay's VTK output.
void Builder::bed() {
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
}

// The page around the sections: title, provenance, the list of sections without data.
std::string Builder::html() const {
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
  return html.str();
}

}  // namespace

ReportResult write_report(const ReportOptions& opt) {
  if (opt.ci_key != "ci80" && opt.ci_key != "ci95") throw std::runtime_error("--ci must be ci80 or ci95");
  if (!fs::is_directory(opt.dir)) throw std::runtime_error(opt.dir.string() + ": not a folder");
  Builder b(opt);
  b.has_summary = fs::is_regular_file(opt.dir / "summary.json");
  if (b.has_summary) b.summary = read_json(opt.dir / "summary.json");
  b.loci();
  b.silo();
  b.qc();
  b.comparison();
  b.calibration();
  b.diagnosis();
  b.curves();
  b.shear_band();
  b.bed();
  const std::string page = b.html();

  ReportResult r;
  r.file = opt.out.empty() ? opt.dir / "report.html" : opt.out;
  if (r.file.has_parent_path()) fs::create_directories(r.file.parent_path());
  write_file_atomically(r.file, page);
  r.figures = b.p.figures;
  r.sections_without_data = b.p.missing;
  return r;
}

}  // namespace rstdem::pipeline
