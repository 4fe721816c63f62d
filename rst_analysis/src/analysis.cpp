// Shear points -> QC -> yield loci -> time yield loci -> replicate statistics (docs/analysis.md).
#include "rstdem/rst_analysis/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <tuple>

#include "rstdem/common/error.hpp"

namespace rstdem::rst {
namespace fs = std::filesystem;

namespace {
std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}
std::string num0(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.0f", v);
  return b;
}
bool same(double a, double b, double rel = 1e-9) { return std::abs(a - b) <= rel * std::max({std::abs(a), std::abs(b), 1e-12}); }

// Points tables carry measured preshear stresses; groups need a nominal level, so round to 3 significant digits.
double nominal_3sig(double v) {
  if (v == 0.0) return 0.0;
  const double p = std::pow(10.0, std::floor(std::log10(std::abs(v))) - 2.0);
  return std::round(v / p) * p;
}

// "t0.5h_pre4000Pa_r1"; with a moisture level "t0.5h_pre4000Pa_w2wt_r1" (ids without moisture stay as before).
std::string make_locus_id(double t_h, double sigma_pre, int replicate, const std::optional<double>& moisture) {
  return "t" + num(t_h) + "h_pre" + num(sigma_pre) + "Pa" + (moisture ? "_w" + num(*moisture) + "wt" : std::string()) +
         "_r" + std::to_string(replicate);
}
std::string moisture_text(const std::optional<double>& w) { return w ? num(*w) + " wt%" : std::string("not given"); }
bool same_moisture(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || same(*a, *b));
}

std::optional<double> mean_of(const std::vector<double>& v) {
  if (v.empty()) return std::nullopt;
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}
}  // namespace

AnalysisInput load_inputs(const std::vector<fs::path>& inputs, const std::optional<Rst01Parameters>& rst01) {
  AnalysisInput in;
  for (const auto& p : inputs) in.inputs.push_back(p.string());
  std::map<std::string, std::string> id_file;
  auto add_trial = [&](Trial t) {
    auto [it, fresh] = id_file.emplace(t.meta.test_id, t.source_file);
    if (!fresh)
      throw InputError(t.source_file, 0, "test_id", "test id '" + t.meta.test_id + "' also used by " + it->second);
    in.trials.push_back(std::move(t));
  };
  // Files are parsed in parallel (OpenMP) into per-file slots, then merged in input order, so results and the
  // reported error (the first failing file in order) do not depend on the thread count.
  const auto files = expand_inputs(inputs);
  struct Parsed {
    std::vector<Trial> trials;
    std::vector<PointRow> rows;
    std::exception_ptr error;
  };
  std::vector<Parsed> parsed(files.size());
#pragma omp parallel for schedule(dynamic, 8)
  for (std::ptrdiff_t i = 0; i < static_cast<std::ptrdiff_t>(files.size()); ++i) {
    const auto& f = files[i];
    try {
      switch (detect_input_kind(f)) {
        case InputKind::raw_export: parsed[i].trials.push_back(read_export(f)); break;
        case InputKind::points_table: parsed[i].rows = read_points_table(f); break;
        case InputKind::rst01:
          if (!rst01)
            throw InputError(f.string(), 1, "sigma_sh_Pa",
                             "RST-01.pc time series (time + force columns) detected: give its normal stresses with "
                             "--rst01-sigma-sh-Pa (and the lever geometry if not the GFZ defaults)");
          parsed[i].trials = read_rst01(f, *rst01);
          break;
      }
    } catch (...) {
      parsed[i].error = std::current_exception();
    }
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (parsed[i].error) std::rethrow_exception(parsed[i].error);
    for (auto& t : parsed[i].trials) add_trial(std::move(t));
    for (auto& r : parsed[i].rows) {
      in.table_rows.push_back(std::move(r));
      in.table_files.push_back(files[i].string());
    }
  }
  return in;
}

AnalysisResult analyse(const AnalysisInput& input, const AnalysisSettings& st) {
  AnalysisResult res;
  res.settings = st;
  res.inputs = input.inputs;

  // 1. Shear points from trials and table rows.
  for (std::size_t i = 0; i < input.trials.size(); ++i) {
    const Trial& t = input.trials[i];
    PointRecord p;
    p.trial_id = t.meta.test_id;
    p.file = t.source_file;
    p.trial_index = static_cast<int>(i);
    p.consolidation_time_h = t.meta.consolidation_time_h;
    p.replicate = t.meta.replicate;
    p.sigma_pre_nominal_Pa = t.meta.sigma_pre_Pa;
    p.sigma_sh_nominal_Pa = t.meta.sigma_sh_Pa;
    p.moisture_wt_pct = t.meta.moisture_wt_pct;
    p.locus_id = make_locus_id(p.consolidation_time_h, p.sigma_pre_nominal_Pa, p.replicate, p.moisture_wt_pct);
    p.bulk_density_kg_m3 = st.bulk_density_kg_m3 ? st.bulk_density_kg_m3 : t.meta.bulk_density_kg_m3;
    const TrialReduction red = reduce_trial(t, st.steady, st.peak);
    p.sigma_pre_Pa = red.sigma_pre_Pa, p.tau_pre_Pa = red.tau_pre_Pa;
    p.sigma_sh_Pa = red.sigma_sh_Pa, p.tau_sh_Pa = red.tau_sh_Pa;
    p.exclusions = red.failures;
    p.notes = red.notes;
    res.points.push_back(std::move(p));
  }
  struct FirstSeen {
    double t_h;
    std::optional<double> moisture;
  };
  std::map<std::string, FirstSeen> table_locus;  // locus -> its first row's time and moisture
  for (std::size_t i = 0; i < input.table_rows.size(); ++i) {
    const PointRow& r = input.table_rows[i];
    const std::string& file = input.table_files[i];
    auto [it, fresh] = table_locus.emplace(r.locus_id, FirstSeen{r.consolidation_time_h, r.moisture_wt_pct});
    if (!fresh && !same(it->second.t_h, r.consolidation_time_h))
      throw InputError(file, r.line, "consolidation_time_h",
                       "locus '" + r.locus_id + "' mixes consolidation times " + num(it->second.t_h) + " and " +
                           num(r.consolidation_time_h) + " h");
    if (!fresh && !same_moisture(it->second.moisture, r.moisture_wt_pct))
      throw InputError(file, r.line, "moisture_wt_pct",
                       "locus '" + r.locus_id + "' mixes moisture contents " + moisture_text(it->second.moisture) +
                           " and " + moisture_text(r.moisture_wt_pct));
    PointRecord p;
    p.trial_id = r.trial_id.empty() ? fs::path(file).stem().string() + ":" + std::to_string(r.line) : r.trial_id;
    p.file = file;
    p.line = r.line;
    p.locus_id = r.locus_id;
    p.consolidation_time_h = r.consolidation_time_h;
    p.replicate = r.replicate.value_or(0);
    p.sigma_pre_nominal_Pa = nominal_3sig(r.sigma_pre_Pa);
    p.sigma_sh_nominal_Pa = r.sigma_sh_Pa;
    p.moisture_wt_pct = r.moisture_wt_pct;
    p.sigma_pre_Pa = r.sigma_pre_Pa, p.tau_pre_Pa = r.tau_pre_Pa;
    p.sigma_sh_Pa = r.sigma_sh_Pa, p.tau_sh_Pa = r.tau_sh_Pa;
    p.bulk_density_kg_m3 = st.bulk_density_kg_m3;
    res.points.push_back(std::move(p));
  }

  // 2. QC rules (detector failures are already recorded as exclusions).
  for (auto& p : res.points) {
    for (double level : st.qc.exclude_sigma_sh_Pa)
      if (std::abs(p.sigma_sh_nominal_Pa - level) <= 0.01 * std::abs(level))
        p.exclusions.push_back("sigma_sh " + num(p.sigma_sh_nominal_Pa) + " Pa level excluded (--exclude-sigma-sh-Pa " +
                               num(level) + ")");
    if (p.consolidation_time_h > 0.0 && st.qc.defect_threshold_Pa > 0.0 && p.tau_sh_Pa &&
        *p.tau_sh_Pa < st.qc.defect_threshold_Pa)
      p.exclusions.push_back("time-consolidated tau_sh " + num0(*p.tau_sh_Pa) + " Pa < " + num(st.qc.defect_threshold_Pa) +
                             " Pa (bench-transfer defect rule)");
  }

  // 3. Loci: every locus id seen, even if QC removed all its points (it then carries a warning).
  std::map<std::string, std::vector<const PointRecord*>> by_locus;
  for (const auto& p : res.points) by_locus[p.locus_id].push_back(&p);
  for (auto& [id, pts] : by_locus) {
    LocusResult L;
    L.locus_id = id;
    L.consolidation_time_h = pts.front()->consolidation_time_h;
    L.replicate = pts.front()->replicate;
    L.sigma_pre_nominal_Pa = pts.front()->sigma_pre_nominal_Pa;
    L.moisture_wt_pct = pts.front()->moisture_wt_pct;
    std::vector<const PointRecord*> kept;
    for (auto* p : pts)
      if (p->kept()) kept.push_back(p);
    std::sort(kept.begin(), kept.end(), [](auto* a, auto* b) {
      return std::tie(*a->sigma_sh_Pa, a->trial_id) < std::tie(*b->sigma_sh_Pa, b->trial_id);
    });
    std::vector<double> sp, tp, rho;
    for (auto* p : kept) {
      L.sigma_sh_Pa.push_back(*p->sigma_sh_Pa);
      L.tau_sh_Pa.push_back(*p->tau_sh_Pa);
      L.trial_ids.push_back(p->trial_id);
      if (p->sigma_pre_Pa && p->tau_pre_Pa) sp.push_back(*p->sigma_pre_Pa), tp.push_back(*p->tau_pre_Pa);
      if (p->bulk_density_kg_m3) rho.push_back(*p->bulk_density_kg_m3);
    }
    // Each shear point had its own preshear at the same sigma_pre; the locus' preshear point is their mean.
    L.sigma_pre_Pa = mean_of(sp);
    L.tau_pre_Pa = mean_of(tp);
    L.bulk_density_kg_m3 = mean_of(rho);
    if (pts.size() != kept.size())
      L.q.warnings.push_back(std::to_string(pts.size() - kept.size()) + " of " + std::to_string(pts.size()) +
                             " shear point(s) excluded by QC (see qc.csv)");
    res.loci.push_back(std::move(L));
  }
  std::sort(res.loci.begin(), res.loci.end(), [](const LocusResult& a, const LocusResult& b) {
    return std::tie(a.consolidation_time_h, a.sigma_pre_nominal_Pa, a.moisture_wt_pct, a.replicate, a.locus_id) <
           std::tie(b.consolidation_time_h, b.sigma_pre_nominal_Pa, b.moisture_wt_pct, b.replicate, b.locus_id);
  });

  // 4. Instantaneous loci first: their steady-state circle is sigma_1 for the time loci of the same preshear (§2).
  std::map<std::string, MohrCircle> circle_of;
  auto derive = [&](LocusResult& L, const std::optional<MohrCircle>& override_circle) {
    auto pre_warnings = std::move(L.q.warnings);
    L.q = derive_locus(L.sigma_sh_Pa, L.tau_sh_Pa, L.sigma_pre_Pa, L.tau_pre_Pa, L.bulk_density_kg_m3, override_circle);
    L.q.warnings.insert(L.q.warnings.begin(), pre_warnings.begin(), pre_warnings.end());
  };
  for (auto& L : res.loci) {
    if (L.consolidation_time_h != 0.0) continue;
    L.sigma_1_source = "own preshear";
    derive(L, std::nullopt);
    if (L.q.fit && L.sigma_pre_Pa && L.tau_pre_Pa)
      if (auto c = steady_state_circle(L.q.fit->tau_c_Pa, L.q.fit->slope, *L.sigma_pre_Pa, *L.tau_pre_Pa))
        if (L.q.sigma_1_Pa) circle_of[L.locus_id] = *c;
  }
  for (auto& L : res.loci) {
    if (L.consolidation_time_h == 0.0) continue;
    std::optional<MohrCircle> circle;
    std::string note;
    std::vector<const MohrCircle*> group;
    for (const auto& I : res.loci) {
      if (I.consolidation_time_h != 0.0 || !same(I.sigma_pre_nominal_Pa, L.sigma_pre_nominal_Pa) ||
          !same_moisture(I.moisture_wt_pct, L.moisture_wt_pct))
        continue;
      auto it = circle_of.find(I.locus_id);
      if (it == circle_of.end()) continue;
      group.push_back(&it->second);
      if (L.replicate > 0 && I.replicate == L.replicate && !circle) {
        circle = it->second;
        L.sigma_1_source = "instantaneous locus " + I.locus_id;
      }
    }
    if (!circle && !group.empty()) {
      MohrCircle m;
      for (auto* c : group) m.sigma_1_Pa += c->sigma_1_Pa / group.size(), m.sigma_2_Pa += c->sigma_2_Pa / group.size();
      m.centre_Pa = 0.5 * (m.sigma_1_Pa + m.sigma_2_Pa);
      m.radius_Pa = 0.5 * (m.sigma_1_Pa - m.sigma_2_Pa);
      m.phi_e_deg = std::asin(m.radius_Pa / m.centre_Pa) * 180.0 / std::numbers::pi;
      circle = m;
      L.sigma_1_source = "instantaneous group mean (t = 0 h, sigma_pre " + num(L.sigma_pre_nominal_Pa) + " Pa, " +
                         (L.moisture_wt_pct ? "moisture " + moisture_text(L.moisture_wt_pct) + ", " : std::string()) +
                         std::to_string(group.size()) + " loci)";
    }
    if (!circle) {
      L.sigma_1_source = "none";
      note = "no instantaneous (t = 0 h) locus with sigma_pre " + num(L.sigma_pre_nominal_Pa) + " Pa" +
             (L.moisture_wt_pct ? ", moisture " + moisture_text(L.moisture_wt_pct) : std::string()) +
             " and a steady-state circle: sigma_1 and ff_c,t undefined";
    }
    derive(L, circle);
    if (!circle) {
      // derive_locus would otherwise complain about the missing preshear circle in its own words; one reason is enough.
      auto& w = L.q.warnings;
      w.erase(std::remove_if(w.begin(), w.end(), [](const std::string& s) {
                return s.find("steady-state Mohr circle") != std::string::npos || s.rfind("no preshear point", 0) == 0;
              }), w.end());
      w.push_back(note);
      L.q.sigma_1_Pa.reset(), L.q.sigma_2_Pa.reset(), L.q.phi_e_deg.reset(), L.q.ff_c.reset(), L.q.ff_rho.reset();
      L.q.flow_class.reset();
    }
  }

  // 5. Groups over replicates: derived quantities per replicate, then mean and t-intervals (§5). Moisture is part
  // of the key (absent = its own level), so a dried and a humid sample are never pooled.
  std::map<std::tuple<double, double, std::optional<double>>, std::vector<const LocusResult*>> by_group;
  for (const auto& L : res.loci)
    by_group[{L.consolidation_time_h, L.sigma_pre_nominal_Pa, L.moisture_wt_pct}].push_back(&L);
  static const char* kQuantities[] = {"tau_c_Pa", "slope", "phi_lin_deg", "sigma_c_Pa", "sigma_1_Pa", "sigma_2_Pa",
                                      "phi_e_deg", "phi_sf_deg", "ff_c", "ff_rho", "tau_pre_Pa"};
  for (const auto& [key, loci] : by_group) {
    GroupResult g;
    g.consolidation_time_h = std::get<0>(key);
    g.sigma_pre_Pa = std::get<1>(key);
    g.moisture_wt_pct = std::get<2>(key);
    for (auto* L : loci) g.locus_ids.push_back(L->locus_id);
    for (const char* qn : kQuantities) {
      std::vector<double> v;
      const std::string q = qn;
      for (auto* L : loci) {
        std::optional<double> x;
        if (q == "tau_c_Pa" && L->q.fit) x = L->q.fit->tau_c_Pa;
        else if (q == "slope" && L->q.fit) x = L->q.fit->slope;
        else if (q == "phi_lin_deg") x = L->q.phi_lin_deg;
        else if (q == "sigma_c_Pa") x = L->q.sigma_c_Pa;
        else if (q == "sigma_1_Pa") x = L->q.sigma_1_Pa;
        else if (q == "sigma_2_Pa") x = L->q.sigma_2_Pa;
        else if (q == "phi_e_deg") x = L->q.phi_e_deg;
        else if (q == "phi_sf_deg") x = L->q.phi_sf_deg;
        else if (q == "ff_c") x = L->q.ff_c;
        else if (q == "ff_rho") x = L->q.ff_rho;
        else if (q == "tau_pre_Pa") x = L->tau_pre_Pa;
        if (x) v.push_back(*x);
      }
      if (v.empty()) {
        g.quantities[q] = std::nullopt;
        if (q != "ff_rho") g.warnings.push_back(q + ": no replicate has a value");
        continue;
      }
      if (v.size() != loci.size())
        g.warnings.push_back(q + ": " + std::to_string(v.size()) + " of " + std::to_string(loci.size()) +
                             " replicate loci have a value");
      if (v.size() < 2) g.warnings.push_back(q + ": one replicate, no standard deviation or confidence interval");
      g.quantities[q] = replicate_stats(v, st.ci_levels);
    }
    if (g.quantities["ff_c"]) {
      g.flow_class = flow_class(g.quantities["ff_c"]->mean);
    } else {
      std::set<std::string> classes;
      for (auto* L : loci)
        if (L->q.flow_class) classes.insert(*L->q.flow_class);
      if (classes.size() == 1) g.flow_class = *classes.begin();
      else g.warnings.push_back("flow class undefined (no mean ff_c)");
    }
    res.groups.push_back(std::move(g));
  }

  // 6. Shear points over replicates (Table 4.7-style means per normal stress).
  std::map<std::tuple<double, double, std::optional<double>, double>, std::vector<double>> by_level;
  for (const auto& p : res.points)
    if (p.kept())
      by_level[{p.consolidation_time_h, p.sigma_pre_nominal_Pa, p.moisture_wt_pct, p.sigma_sh_nominal_Pa}].push_back(*p.tau_sh_Pa);
  for (const auto& [k, v] : by_level)
    res.shear_points.push_back(
        {std::get<0>(k), std::get<1>(k), std::get<3>(k), replicate_stats(v, st.ci_levels), std::get<2>(k)});

  // 7. Reference comparison: explicit table, else one named in the exports (relative to the export's folder).
  fs::path ref = st.reference_table;
  if (ref.empty())
    for (const auto& t : input.trials)
      if (!t.meta.reference_table.empty()) {
        ref = fs::path(t.source_file).parent_path() / t.meta.reference_table;
        break;
      }
  if (!ref.empty()) {
    if (fs::exists(ref)) res.reference_check = reference_check(res, ref, st.reference_tolerance);
    else res.warnings.push_back("reference table " + ref.string() + " not found: no reference check");
  }
  return res;
}

nlohmann::json reference_check(const AnalysisResult& res, const fs::path& table, double tol) {
  const auto rows = [&] {
    std::ifstream in(table);
    if (!in) throw InputError(table.string(), 0, "", "cannot open reference table");
    std::vector<std::pair<long, std::vector<std::string>>> out;
    std::string line;
    long ln = 0;
    while (std::getline(in, line)) {
      ++ln;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      out.emplace_back(ln, split_csv_line(line));
    }
    return out;
  }();
  if (rows.empty()) throw InputError(table.string(), 1, "consolidation_time_h", "empty reference table");
  const auto& header = rows.front().second;
  auto col = [&](const std::string& n) {
    auto it = std::find(header.begin(), header.end(), n);
    if (it == header.end()) throw InputError(table.string(), rows.front().first, n, "column missing in reference table");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t c_t = col("consolidation_time_h"), c_c = col("cohesion_Pa"), c_s1 = col("sigma_1_Pa"),
                    c_sc = col("sigma_c_Pa"), c_ff = col("ff_c"), c_phi = col("phi_lin_deg");
  nlohmann::json out = {{"table", table.string()}, {"tolerance_rel", tol}, {"rows", nlohmann::json::array()}};
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const auto& [ln, f] = rows[r];
    auto val = [&](std::size_t c, const std::string& name) {
      if (c >= f.size()) throw InputError(table.string(), ln, name, "missing field");
      return parse_double(f[c], table.string(), ln, name);
    };
    const double t = val(c_t, "consolidation_time_h"), coh = val(c_c, "cohesion_Pa"), s1 = val(c_s1, "sigma_1_Pa"),
                 sc = val(c_sc, "sigma_c_Pa"), ff = val(c_ff, "ff_c"), phi = val(c_phi, "phi_lin_deg");
    const double a = std::tan(phi * std::numbers::pi / 180.0);
    const double sc_recomputed = unconfined_yield_strength(coh, a);
    const double sc_rel = (sc - sc_recomputed) / sc_recomputed;
    const bool consistent = std::abs(sc_rel) <= tol;
    nlohmann::json row = {{"consolidation_time_h", t},
                          {"reference", {{"cohesion_Pa", coh}, {"sigma_1_Pa", s1}, {"sigma_c_Pa", sc}, {"ff_c", ff}, {"phi_lin_deg", phi}}},
                          {"sigma_c_recomputed_Pa", sc_recomputed},
                          {"ff_c_recomputed", s1 / sc_recomputed},
                          {"sigma_c_reference_vs_recomputed_rel", sc_rel},
                          {"internally_consistent", consistent}};
    const GroupResult* g = nullptr;
    for (const auto& gr : res.groups)
      if (same(gr.consolidation_time_h, t, 1e-6)) {
        g = &gr;
        break;
      }
    nlohmann::json notes = nlohmann::json::array();
    if (!consistent)
      notes.push_back("reference row internally inconsistent: its sigma_c " + num(sc) + " Pa differs by " +
                      num(std::round(1000 * sc_rel) / 10) + " % from 2 c (1 + sin phi_lin)/cos phi_lin = " +
                      num0(sc_recomputed) + " Pa computed from its own cohesion and phi_lin; sigma_c and ff_c of "
                      "this row cannot be reproduced by a consistent analysis");
    bool all_within = g != nullptr;
    nlohmann::json comp = nlohmann::json::object();
    if (g) {
      auto cmp = [&](const std::string& key, const std::string& qname, double refv) {
        const auto& q = g->quantities.at(qname);
        if (!q) {
          comp[key] = {{"reference", refv}, {"analysis", nullptr}, {"rel_diff", nullptr}, {"within_tolerance", false}};
          all_within = false;
          return;
        }
        const double rel = (q->mean - refv) / refv;
        const bool ok = std::abs(rel) <= tol;
        comp[key] = {{"reference", refv}, {"analysis", q->mean}, {"rel_diff", rel}, {"within_tolerance", ok}};
        all_within = all_within && ok;
      };
      cmp("tau_c_Pa", "tau_c_Pa", coh);
      cmp("phi_lin_deg", "phi_lin_deg", phi);
      cmp("sigma_1_Pa", "sigma_1_Pa", s1);
      cmp("sigma_c_Pa", "sigma_c_Pa", sc);
      cmp("ff_c", "ff_c", ff);
    } else {
      notes.push_back("no analysed group with consolidation time " + num(t) + " h");
    }
    row["comparison"] = comp;
    row["status"] = !consistent ? "inconsistent reference row" : all_within ? "reproduced" : "differs";
    row["notes"] = notes;
    out["rows"].push_back(row);
  }
  return out;
}

}  // namespace rstdem::rst
