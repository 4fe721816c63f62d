// DEM replay orchestration (replay.hpp; docs/replay.md).
#include "rstdem/pipeline/replay/replay.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "rstdem/common/error.hpp"
#include "rstdem/common/h5.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/common/text.hpp"
#include "rstdem/dem/scenarios/scenario_config.hpp"
#include "rstdem/rst_analysis/io.hpp"
#include "rstdem/pipeline/replay/frames.hpp"
#include "rstdem/viz/vtk_series.hpp"

namespace rstdem::pipeline {
namespace fs = std::filesystem;
namespace po = boost::program_options;
using dem::scenarios::CellConfig;
using dem::scenarios::ConsolidationMethod;
using dem::scenarios::ScenarioConfig;
using dem::scenarios::ShearCell;
using dem::scenarios::StageKind;

namespace {
std::vector<double> number_list(const ini::Config& cfg, const std::string& key) {
  std::istringstream in(cfg.get<std::string>(key));
  std::vector<double> v;
  std::string t;
  while (in >> t) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != t.size()) cfg.fail(key, "'" + t + "' is not a number");
    v.push_back(x);
  }
  if (v.empty()) cfg.fail(key, "empty list");
  return v;
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

bool is_plan(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    const auto b = line.find_first_not_of(" \t");
    if (b != std::string::npos && line.compare(b, 6, "[plan]") == 0) return true;
  }
  return false;
}

std::string moisture_tag(const std::optional<double>& w) { return w ? "_w" + num(*w) + "wt" : std::string(); }
}  // namespace

std::string replay_group_key(const ReplayCondition& c, bool time_changes_parameters) {
  // "after": the consolidation time changes the parameters from the filling on (thesis), so it is its own group.
  // A moisture level changes the liquid bridges from the filling on: its own group too (own preshear checkpoint).
  const double t = time_changes_parameters ? c.consolidation_time_h : 0.0;
  return "pre" + num(c.sigma_pre_Pa) + "Pa" + moisture_tag(c.moisture_wt_pct) + "_t" + num(t) + "h_rep" +
         std::to_string(c.replicate);
}

std::vector<std::string> condition_overrides(const std::vector<std::string>& overrides, const ReplayCondition& c) {
  std::vector<std::string> ov = overrides;
  if (c.moisture_wt_pct) ov.insert(ov.end(), {std::string(kMoistureOverride), shortest_number(*c.moisture_wt_pct)});
  return ov;
}

namespace {

// A run's own checkpoint (in progress or finished) if it exists, else a new program from the state `from`.
void resume_or_start(ShearCell& cell, const fs::path& own, const fs::path& from) {
  if (fs::exists(own)) {
    cell.load(own);
  } else {
    cell.load(from);
    cell.begin_program();
  }
}

rst::Trial make_trial(const ReplayCondition& c, const ShearCell& cell, const ScenarioConfig& sc, const std::string& config_path) {
  rst::Trial t;
  rst::TrialMetadata& m = t.meta;
  m.test_id = c.test_id;
  // the measured sample's name (an export replayed) or the plan's, else the model's: "DEM replay of <config>"
  m.sample = !c.sample.empty() ? c.sample : "DEM replay of " + fs::path(config_path).stem().string();
  m.procedure = c.consolidation_time_h > 0 ? "time_consolidation" : "yield_locus";
  m.replicate = c.replicate;
  m.sigma_pre_Pa = c.sigma_pre_Pa;
  m.sigma_sh_Pa = c.sigma_sh_Pa;
  m.consolidation_time_h = c.consolidation_time_h;
  if (c.consolidation_time_h > 0) m.consolidation_stress_Pa = c.consolidation_stress_Pa;
  m.moisture_wt_pct = c.moisture_wt_pct;
  const auto& g = sc.cell.geometry;
  const bool box = g.mode == dem::scenarios::CellMode::periodic_box;
  for (const auto& r : cell.state.reports)
    if (r.kind == static_cast<int>(StageKind::preshear)) m.bulk_density_kg_m3 = r.bulk_density_kg_m3;
  m.cell = box ? "DEM periodic shear box " + num(g.box_length_m) + " x " + num(g.box_width_m) + " m, tau = F_x / A"
               : "DEM annular sector " + num(g.sector_angle_deg) + " deg, r_i " + num(g.inner_radius_m) + " m, r_o " +
                     num(g.outer_radius_m) + " m, tau = 3 T / (theta (r_o^3 - r_i^3))";
  m.cell_area_m2 = cell.state.area_m2;
  m.synthetic = true;
  m.synthetic_note = "DEM replay (rstdem replay), config " + config_path + ", seed " + std::to_string(sc.cell.dem.simulation.seed);
  m.extra.emplace_back("torque_convention", box ? "tau = F_x / A (unrolled annulus, uniform tau)"
                                                : "uniform tau: tau = 3 T / (theta (r_o^3 - r_i^3))");
  m.extra.emplace_back("consolidation_method", c.consolidation_time_h > 0 ? dem::scenarios::to_string(sc.consolidation.method) : "none");
  m.extra.emplace_back("particles", std::to_string(cell.bed_particle_count()));
  const dem::scenarios::CellCurve& k = cell.state.curve;
  rst::Curve& cv = t.curve;
  cv.time_s = k.time_s;
  cv.sigma_Pa = k.sigma_Pa;
  cv.tau_Pa = k.tau_Pa;
  cv.displacement_m = k.displacement_m;
  cv.lid_height_m = k.lid_height_m;
  for (std::uint8_t s : k.step) cv.step.push_back(static_cast<rst::Step>(s));  // same codes (shear_cell.hpp)
  return t;
}

struct Progress {
  bool on = false;
  std::string label;
  std::string stage;
  std::chrono::steady_clock::time_point stage_start = std::chrono::steady_clock::now();
  void operator()(const std::string& st, double sim_t, double frac) {
    if (!on) return;
    const auto now = std::chrono::steady_clock::now();
    if (st != stage) stage = st, stage_start = now;
    const double el = std::chrono::duration<double>(now - stage_start).count();
    const double eta = frac > 0.02 ? el * (1.0 - frac) / frac : NAN;
    std::fprintf(stderr, "[replay] %s  stage %-10s  sim t %.4f s  %3.0f %% of limit  ETA(stage limit) %s\n", label.c_str(),
                 st.c_str(), sim_t, 100.0 * frac, std::isnan(eta) ? "?" : (num(std::round(eta)) + " s").c_str());
  }
};

}  // namespace

ReplayPlan read_plan(const fs::path& path) {
  po::options_description schema;
  schema.add_options()("plan.name", po::value<std::string>()->default_value(path.stem().string()), "plan name")(
      "plan.sigma_pre_Pa", po::value<std::string>(), "preshear normal stresses (list)")(
      "plan.sigma_sh_Pa", po::value<std::string>(), "shear-to-failure normal stresses (list)")(
      "plan.consolidation_time_h", po::value<std::string>()->default_value("0"), "consolidation times (list)")(
      "plan.consolidation_stress_Pa", po::value<double>()->default_value(0.0), "consolidation stress sigma_1")(
      "plan.moisture_wt_pct", po::value<std::string>(), "sample moisture contents in wt% (list; default: not set)")(
      "plan.replicates", po::value<int>()->default_value(1), "replicates (different seeds)")(
      "plan.sample", po::value<std::string>()->default_value(""), "sample name of the replayed curves (default: the config's)");
  const ini::Config cfg = ini::Config::load(path.string(), schema);
  ReplayPlan plan;
  plan.name = cfg.get<std::string>("plan.name");
  const auto pres = number_list(cfg, "plan.sigma_pre_Pa");
  for (double pre : pres)
    if (!(pre > 0)) cfg.fail("plan.sigma_pre_Pa", "each value must be > 0");
  const auto shs = number_list(cfg, "plan.sigma_sh_Pa");
  std::vector<std::optional<double>> moistures{std::nullopt};
  if (cfg.given("plan.moisture_wt_pct")) {
    moistures.clear();
    for (double w : number_list(cfg, "plan.moisture_wt_pct")) {
      if (!(w >= 0)) cfg.fail("plan.moisture_wt_pct", "each value must be >= 0 wt%");
      moistures.push_back(w);
    }
  }
  const auto times = number_list(cfg, "plan.consolidation_time_h");
  const double stress = cfg.get<double>("plan.consolidation_stress_Pa");
  const int reps = cfg.get<int>("plan.replicates");
  if (reps < 1) cfg.fail("plan.replicates", "must be >= 1");
  // Each sigma_sh pairs with every sigma_pre above it; a sigma_pre without any sigma_sh below it, or a sigma_sh
  // that no sigma_pre exceeds, would silently drop tests: both are errors.
  for (double s : shs) {
    if (!(s > 0)) cfg.fail("plan.sigma_sh_Pa", "each value must be > 0");
    if (std::none_of(pres.begin(), pres.end(), [&](double pre) { return s < pre; }))
      cfg.fail("plan.sigma_sh_Pa", "value " + num(s) + " Pa is not below any sigma_pre_Pa (each must lie in (0, sigma_pre_Pa))");
  }
  for (double pre : pres)
    if (std::none_of(shs.begin(), shs.end(), [&](double s) { return s < pre; }))
      cfg.fail("plan.sigma_pre_Pa", "sigma_pre " + num(pre) + " Pa has no sigma_sh_Pa below it (no shear point)");
  for (double t : times) {
    if (!(t >= 0)) cfg.fail("plan.consolidation_time_h", "must be >= 0");
    if (t > 0 && !(stress > 0)) cfg.fail("plan.consolidation_stress_Pa", "required (> 0) when a consolidation time is > 0");
  }
  // Order: replicate, sigma_pre, moisture, time, sigma_sh (a plan with one sigma_pre and no moisture keeps the
  // order and test ids it always had).
  for (int r = 1; r <= reps; ++r)
    for (double pre : pres)
      for (const auto& w : moistures)
        for (double t : times)
          for (double s : shs) {
            if (!(s < pre)) continue;
            ReplayCondition c;
            c.sigma_pre_Pa = pre;
            c.sigma_sh_Pa = s;
            c.consolidation_time_h = t;
            c.consolidation_stress_Pa = t > 0 ? stress : 0.0;
            c.replicate = r;
            c.moisture_wt_pct = w;
            c.sample = cfg.get<std::string>("plan.sample");
            c.test_id = plan.name + "_t" + num(t) + "h_pre" + num(pre) + "Pa_sh" + num(s) + "Pa" + moisture_tag(w) + "_r" +
                        std::to_string(r);
            c.source = path.string();
            plan.conditions.push_back(c);
          }
  return plan;
}

ReplayPlan load_tests(const std::vector<fs::path>& inputs) {
  ReplayPlan plan;
  for (const fs::path& p : rst::expand_inputs(inputs)) {
    if (is_plan(p)) {
      ReplayPlan sub = read_plan(p);
      plan.name = plan.name.empty() ? sub.name : plan.name + "+" + sub.name;
      plan.conditions.insert(plan.conditions.end(), sub.conditions.begin(), sub.conditions.end());
      continue;
    }
    const rst::Trial t = rst::read_export(p);
    ReplayCondition c;
    c.test_id = "dem_" + t.meta.test_id;
    c.sigma_pre_Pa = t.meta.sigma_pre_Pa;
    c.sigma_sh_Pa = t.meta.sigma_sh_Pa;
    c.consolidation_time_h = t.meta.consolidation_time_h;
    c.consolidation_stress_Pa = t.meta.consolidation_stress_Pa.value_or(0.0);
    c.replicate = t.meta.replicate;
    c.moisture_wt_pct = t.meta.moisture_wt_pct;
    c.sample = t.meta.sample;
    c.source = p.string();
    if (plan.name.empty()) plan.name = "exports";
    plan.conditions.push_back(c);
  }
  return plan;
}

std::vector<TestCondition> test_conditions(const ReplayPlan& plan, bool distinct) {
  std::vector<TestCondition> out;
  std::set<std::string> labels;
  for (const auto& rc : plan.conditions) {
    TestCondition c;
    c.consolidation_time_h = rc.consolidation_time_h;
    c.sigma_pre_Pa = rc.sigma_pre_Pa;
    c.sigma_sh_Pa = rc.sigma_sh_Pa;
    if (rc.consolidation_stress_Pa > 0) c.storage_stress_Pa = rc.consolidation_stress_Pa;
    c.moisture_wt_pct = rc.moisture_wt_pct;
    if (distinct && !labels.insert(c.label()).second) continue;
    out.push_back(c);
  }
  return out;
}

rst::AnalysisSettings replay_analysis_settings(const std::string& config_path, const std::vector<std::string>& overrides) {
  const ScenarioConfig sc = dem::scenarios::load_scenario_config(config_path, overrides);
  rst::AnalysisSettings st;
  st.steady.window_samples = sc.cell.procedure.steady_window_samples;
  st.steady.max_rel_std = sc.cell.procedure.steady_max_rel_std;
  st.steady.max_rel_drift = sc.cell.procedure.steady_max_rel_drift;
  st.peak.smoothing_samples = sc.cell.procedure.peak_smoothing_samples;
  st.qc.defect_threshold_Pa = 0.0;  // the thesis' defect rule is about bench-transfer damage, which a replay has not
  st.warning_stream = nullptr;      // a replay's warnings go to its summary.json (a fit runs hundreds of replays)
  return st;
}

rst::TrialReduction reduce_point(ReplayPoint& p, const rst::AnalysisSettings& settings) {
  rst::TrialReduction red = rst::reduce_trial(p.trial, settings.steady, settings.peak);
  p.tau_sh_Pa = red.tau_sh_Pa;
  p.sigma_sh_Pa = red.sigma_sh_Pa;
  p.tau_pre_Pa = red.tau_pre_Pa;
  p.sigma_pre_Pa = red.sigma_pre_Pa;
  p.max_shear_tau_Pa = red.peak_tau_Pa;
  p.failures = red.failures;
  return red;
}

nlohmann::json shear_bands_json(const std::vector<ReplayPoint>& points) {
  // docs/results-format.md "shear_bands": the band of each point's shear to failure, in m and in mean diameters
  nlohmann::json out = nlohmann::json::array();
  for (const ReplayPoint& p : points) {
    const auto& b = p.shear_band;
    if (!b.valid) continue;
    const double d = p.mean_diameter_m > 0 ? p.mean_diameter_m : NAN;
    out.push_back({{"test_id", p.condition.test_id}, {"step", "shear"}, {"height_m", b.height_m},
                   {"velocity_ratio", b.velocity_ratio}, {"bed_height_m", b.bed_height_m},
                   {"bed_height_d", b.bed_height_m / d}, {"centre_m", b.centre_m}, {"centre_d", b.centre_m / d},
                   {"width_m", b.width_m()}, {"width_d", b.width_m() / d}, {"lower_edge_in_bed", b.lower_in_bed},
                   {"upper_edge_in_bed", b.upper_in_bed}, {"mean_diameter_m", p.mean_diameter_m},
                   {"fits_in_bed", b.lower_in_bed && b.upper_in_bed}});
  }
  return out;
}

ReplayResult replay(const std::string& config_path, const std::vector<std::string>& overrides, const ReplayPlan& plan,
                    const ReplayOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (opt.out_dir.empty()) throw std::invalid_argument("replay: out_dir is required (checkpoints)");
  if (plan.conditions.empty()) throw std::invalid_argument("replay: the plan has no conditions");
  const ScenarioConfig base = dem::scenarios::load_scenario_config(config_path, overrides);
  const fs::path work = opt.out_dir / "work";
  fs::create_directories(work);
  ReplayResult result;
  result.config_path = config_path;
  const ConsolidationMethod method = base.consolidation.method;

  std::map<std::string, int> seen_ids;
  for (const auto& c : plan.conditions)
    if (++seen_ids[c.test_id] > 1) throw std::invalid_argument("replay: duplicate test id " + c.test_id);
  // A moisture level is a config override (the liquid-bridge model's water content), so the scenario config is
  // reloaded once per level with the extra override; conditions without moisture use the base config.
  std::map<double, ScenarioConfig> config_of_moisture;
  auto config_for = [&](const ReplayCondition& c) -> const ScenarioConfig& {
    if (!c.moisture_wt_pct) return base;
    auto it = config_of_moisture.find(*c.moisture_wt_pct);
    if (it == config_of_moisture.end())
      it = config_of_moisture
               .emplace(*c.moisture_wt_pct, dem::scenarios::load_scenario_config(config_path, condition_overrides(overrides, c)))
               .first;
    return it->second;
  };

  for (const ReplayCondition& c : plan.conditions) {
    // Per-condition model: with "after", a consolidation time t > 0 replaces mu and the surface energy by the
    // relations at t; t = 0 (the instantaneous locus) uses the config's own [material] values (the 0 h set).
    const ScenarioConfig& cbase = config_for(c);
    ScenarioConfig sc = cbase;
    if (method == ConsolidationMethod::after && c.consolidation_time_h > 0)
      sc.cell.dem = dem::scenarios::consolidated_after(cbase.cell.dem, cbase.consolidation.after, c.consolidation_time_h);
    sc.cell.dem.simulation.seed = cbase.cell.dem.simulation.seed + (c.replicate - 1);
    const std::string gkey = replay_group_key(c, method == ConsolidationMethod::after);
    const fs::path presheared = work / (gkey + "_presheared.h5");
    Progress progress{opt.progress, c.test_id, {}};
    std::size_t sample_counter = 0;
    // One ParaView series per simulated run (the preshear of a group, each branch), so simulated time increases
    // within a series; the displacement field is measured from the start of the current stage (shear bands).
    auto run_with_hooks = [&](ShearCell& cell, const std::vector<dem::scenarios::Stage>& program, const fs::path& ckpt,
                              const std::string& series) {
      dem::scenarios::RunHooks hooks;
      std::unique_ptr<viz::VtkSeriesWriter> vtk;
      if (opt.vtk_every_samples > 0) {
        vtk = std::make_unique<viz::VtkSeriesWriter>(opt.out_dir / "vtk", series);
        // Contacts, stress and plastic overlap in the frames need the per-contact record of the sampled step;
        // recording only writes outputs, the trajectory is the same as without VTK.
        cell.sim.record_every_n_steps = 1;
      }
      std::string stage_of_reference;
      StageReference reference;
      hooks.progress = [&](const std::string& s, double t, double f) { progress(s, t, f); };
      hooks.checkpoint = [&] { cell.save(ckpt); };
      hooks.checkpoint_every_wall_s = base.output.checkpoint_every_wall_s;
      hooks.interrupt = opt.interrupt;
      if (vtk)
        hooks.on_sample = [&](const std::string& s) {
          if (s != stage_of_reference) stage_of_reference = s, reference = stage_reference(cell.sim.system);
          if (++sample_counter % static_cast<std::size_t>(opt.vtk_every_samples) != 0) return;
          viz::ParticleFrame particles = particle_frame(cell.sim, &reference);
          particles.stage = c.test_id + ":" + s;
          const viz::ContactFrame contacts = contact_frame(cell.sim.system);
          const viz::WallFrame walls = wall_frame(cell.sim.system);
          vtk->write(cell.sim.system.time_s, particles, &contacts, &walls);
        };
      cell.run(program, hooks);
    };
    if (!fs::exists(presheared)) {
      const fs::path in_progress = work / (gkey + "_preshear_progress.h5");
      ShearCell cell(sc.cell);
      if (fs::exists(in_progress)) cell.load(in_progress);
      else cell.build();
      progress.label = gkey + " preshear, " + std::to_string(cell.bed_particle_count()) + " particles";
      run_with_hooks(cell, ShearCell::preshear_program(c.sigma_pre_Pa), in_progress, gkey + "_preshear");
      cell.save(presheared);
      fs::remove(in_progress);
    }
    // "during": the points of one time yield locus share the load + storage from the preshear checkpoint, so they
    // branch from one stored bed (the storage is deterministic: the same bits as storing per point, test
    // ScenarioShearCell.BranchFromStoredBedEqualsStraightRunBitwise); this saves (points - 1) storage stages.
    const bool storage = c.consolidation_time_h > 0 && c.consolidation_stress_Pa > 0 && method == ConsolidationMethod::during;
    fs::path start = presheared;
    if (storage) {
      const std::string skey = gkey + "_stored" + num(c.consolidation_stress_Pa) + "Pa_" + num(c.consolidation_time_h) + "h";
      start = work / (skey + ".h5");
      if (!fs::exists(start)) {
        const fs::path in_progress = work / (skey + "_progress.h5");
        ShearCell cell(sc.cell);
        resume_or_start(cell, in_progress, presheared);
        progress.label = skey;
        run_with_hooks(cell, ShearCell::storage_program(c.consolidation_stress_Pa, 3600.0 * c.consolidation_time_h),
                       in_progress, skey);
        cell.save(start);
        fs::remove(in_progress);
      }
    }
    const fs::path branch = work / (c.test_id + (storage ? "_from_stored.h5" : ".h5"));
    ShearCell cell(sc.cell);
    resume_or_start(cell, branch, start);
    const auto program = ShearCell::shear_to_failure_program(c.sigma_sh_Pa);
    progress.label = c.test_id;
    ReplayPoint pt;
    if (cell.state.stage_index < static_cast<int>(program.size())) {
      run_with_hooks(cell, program, branch, c.test_id);
      cell.save(branch);
      const dem::ForceScratch& fs = cell.sim.system.force_scratch;
      if (cell.sim.threads > 1 && fs.mixed_threads == cell.sim.threads) {
        const double n = static_cast<double>(cell.sim.system.particles.size());
        pt.mixed_fraction = static_cast<double>(fs.mixed_particles.size()) / n;
        pt.late_fraction = static_cast<double>(fs.late_particles.size()) / n;
      }
    }
    pt.condition = c;
    pt.trial = make_trial(c, cell, sc, config_path);
    pt.particles = cell.bed_particle_count();
    pt.shear_band = dem::scenarios::shear_band(cell.state.shear_profile);
    pt.mean_diameter_m = cell.state.mean_diameter_m;
    // The speed check (docs/replay.md, "Particle speed check"). After the settling (free fall), a bed particle
    // moves with the driven surfaces (bottom bars at the outer radius, the lid at its speed limit) or, when a
    // force chain gives way, at the speed scale of the stress it carried, sqrt(sigma / rho_p) (the inertial
    // number's); well beyond both is no rearrangement but an unstable contact (a time step too large for the
    // smallest particles under load).
    const dem::scenarios::CellGeometry& geo = sc.cell.geometry;
    const dem::scenarios::ProcedureSettings& proc = sc.cell.procedure;
    const double bottom_speed = proc.shear_velocity_m_s * (geo.mode == dem::scenarios::CellMode::annular_sector
                                                               ? 2.0 * geo.outer_radius_m / (geo.inner_radius_m + geo.outer_radius_m)
                                                               : 1.0);
    const std::size_t preshear_stages = ShearCell::preshear_program(c.sigma_pre_Pa).size();
    for (std::size_t k = 0; k < cell.state.reports.size(); ++k) {
      const auto& r = cell.state.reports[k];
      const auto kind = static_cast<StageKind>(r.kind);
      // The preshear program's stages are shared by the group's points: named (and warned about) once, by the
      // group, at the group's stress; the point's own stages at the largest stress of the condition.
      const bool shared = k < preshear_stages;
      const std::string run = shared ? gkey : c.test_id;
      const double sigma_max = shared ? c.sigma_pre_Pa : std::max({c.sigma_pre_Pa, c.sigma_sh_Pa, c.consolidation_stress_Pa});
      const double stress_speed = std::sqrt(sigma_max / sc.cell.dem.model.material.density_kg_m3);
      const double reference_speed = std::max({bottom_speed, proc.servo_max_speed_m_s, stress_speed});
      const double speed_limit = proc.speed_check_ratio * reference_speed;
      if (kind != StageKind::settle && r.max_particle_speed_m_s > speed_limit) {
        const std::string w = run + ": stage " + dem::scenarios::stage_name(kind) + " (ended at t = " + num(r.end_time_s) +
                              " s): a bed particle reached " + num(r.max_particle_speed_m_s) + " m/s, more than " +
                              num(proc.speed_check_ratio) + " x " + num(reference_speed) +
                              " m/s (the larger of the fastest driven surface and sqrt(sigma / rho_p) at " +
                              num(sigma_max) + " Pa): time step too large for the smallest particles under load?";
        if (std::find(result.warnings.begin(), result.warnings.end(), w) == result.warnings.end()) result.warnings.push_back(w);
      }
      if (kind == StageKind::stress && !r.criterion_met) {
        // a stress change that ran to its time limit: the servo could not bring sigma within the tolerance
        const auto& cv = cell.state.curve;
        double target = 0;
        for (std::size_t i = 0; i < cv.size() && cv.time_s[i] <= r.end_time_s + 1e-12; ++i) target = cv.sigma_target_Pa[i];
        if (target > 0) {
          const std::string w = run + ": stage stress (to " + num(target) + " Pa) ended at its time limit of " +
                                num(proc.stress_max_time_s) + " s at " + num(r.sigma_Pa) + " Pa, " +
                                num(std::round(1000.0 * (r.sigma_Pa - target) / target) / 10.0) + " % off the target " +
                                "(tolerance " + num(100.0 * proc.stress_tolerance) + " %): the lid servo cannot hold it";
          if (std::find(result.warnings.begin(), result.warnings.end(), w) == result.warnings.end()) result.warnings.push_back(w);
        }
      }
      if (r.kind == static_cast<int>(StageKind::preshear)) {
        pt.max_particle_speed_preshear_m_s = r.max_particle_speed_m_s;
        pt.steady_state_reached = r.criterion_met;
        pt.bulk_density_kg_m3 = r.bulk_density_kg_m3;
        pt.lid_height_m = r.lid_height_m;
        pt.inertial_number_preshear = r.inertial_number;
        pt.rms_stress_error_preshear_Pa = r.rms_stress_error_Pa;
      }
      if (r.kind == static_cast<int>(StageKind::shear)) {
        pt.peak_found = r.criterion_met;
        pt.inertial_number_shear = r.inertial_number;
        pt.max_particle_speed_shear_m_s = r.max_particle_speed_m_s;
      }
    }
    result.points.push_back(std::move(pt));
  }

  // Reduce and analyse exactly as `rstdem analyse` would (same criteria as the DEM stages).
  const rst::AnalysisSettings settings = replay_analysis_settings(config_path, overrides);
  rst::AnalysisInput input;
  const fs::path curves = opt.out_dir / "curves";
  if (opt.write_outputs) fs::create_directories(curves);
  for (ReplayPoint& p : result.points) {
    const rst::TrialReduction red = reduce_point(p, settings);
    // the stresses the servo achieved where the analysis reads tau (steady preshear window, peak) against their
    // targets: a tau read at another normal stress is a point of another locus
    const double tol = base.cell.procedure.stress_tolerance;
    auto off = [&](const std::optional<double>& got, double want, const char* what) {
      if (!got || !(want > 0) || std::abs(*got - want) <= tol * want) return;
      const std::string w = p.condition.test_id + ": " + what + " " + num(*got) + " Pa for a target of " + num(want) + " Pa (" +
                            num(std::round(1000.0 * (*got - want) / want) / 10.0) + " %, tolerance " + num(100.0 * tol) +
                            " %): the lid servo does not hold the normal stress there";
      result.warnings.push_back(w);
    };
    off(red.sigma_pre_Pa, p.condition.sigma_pre_Pa, "sigma in the steady preshear window");
    off(red.sigma_sh_Pa, p.condition.sigma_sh_Pa, "sigma at the shear peak");
    const fs::path file = curves / (p.condition.test_id + ".csv");
    if (opt.write_outputs) {
      rst::write_export(file, p.trial);
      p.trial.source_file = file.string();
    }
    input.inputs.push_back(file.string());
    input.trials.push_back(p.trial);
  }
  rst::AnalysisResult analysis = rst::analyse(input, settings);
  for (const std::string& w : result.warnings) analysis.warnings.push_back("replay: " + w);
  analysis.extensions["shear_bands"] = shear_bands_json(result.points);
  result.summary = rst::summary_json(analysis);
  if (opt.write_outputs) {
    rst::write_results(opt.out_dir, analysis, input);
    h5::write_atomically(opt.out_dir / "replay.h5", [&](hid_t f) {
      h5::set_attr(f, "config", config_path);
      h5::set_attr(f, "plan", plan.name);
      for (const ReplayPoint& p : result.points) {
        h5::Handle g = h5::require_group(f, "points/" + p.condition.test_id);
        const rst::Curve& cv = p.trial.curve;
        h5::write(g, "time_s", cv.time_s);
        h5::write(g, "sigma_Pa", cv.sigma_Pa);
        h5::write(g, "tau_Pa", cv.tau_Pa);
        h5::write(g, "displacement_m", cv.displacement_m);
        h5::write(g, "lid_height_m", cv.lid_height_m);
        std::vector<std::uint8_t> steps;
        for (rst::Step s : cv.step) steps.push_back(static_cast<std::uint8_t>(s));
        h5::write(g, "step", steps);
        h5::set_attr(g, "sigma_pre_Pa", p.condition.sigma_pre_Pa);
        h5::set_attr(g, "sigma_sh_Pa", p.condition.sigma_sh_Pa);
        h5::set_attr(g, "consolidation_time_h", p.condition.consolidation_time_h);
        if (p.condition.moisture_wt_pct) h5::set_attr(g, "moisture_wt_pct", *p.condition.moisture_wt_pct);
        h5::set_attr(g, "tau_sh_Pa", p.tau_sh_Pa.value_or(NAN));
        h5::set_attr(g, "tau_pre_Pa", p.tau_pre_Pa.value_or(NAN));
        h5::set_attr(g, "bulk_density_kg_m3", p.bulk_density_kg_m3);
        h5::set_attr(g, "lid_height_m", p.lid_height_m);
        h5::set_attr(g, "inertial_number_preshear", p.inertial_number_preshear);
        h5::set_attr(g, "inertial_number_shear", p.inertial_number_shear);
        h5::set_attr(g, "rms_stress_error_preshear_Pa", p.rms_stress_error_preshear_Pa);
        h5::set_attr(g, "max_particle_speed_preshear_m_s", p.max_particle_speed_preshear_m_s);
        h5::set_attr(g, "max_particle_speed_shear_m_s", p.max_particle_speed_shear_m_s);
        h5::set_attr(g, "steady_state_reached", std::int64_t{p.steady_state_reached});
        h5::set_attr(g, "peak_found", std::int64_t{p.peak_found});
        h5::set_attr(g, "particles", static_cast<std::int64_t>(p.particles));
        if (p.shear_band.valid) {
          h5::write(g, "shear_band_height_m", p.shear_band.height_m);
          h5::write(g, "shear_band_velocity_ratio", p.shear_band.velocity_ratio);
        }
      }
    });
  }
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return result;
}

void print_replay_table(const ReplayResult& r, const std::filesystem::path& out_dir) {
  std::printf("%-48s %10s %10s %10s %10s %8s %6s %6s\n", "test_id", "sigma_sh", "tau_sh", "tau_pre", "rho_b", "I_pre", "steady", "peak");
  for (const ReplayPoint& p : r.points)
    std::printf("%-48s %10.1f %10.1f %10.1f %10.1f %8.5f %6s %6s\n", p.condition.test_id.c_str(), p.condition.sigma_sh_Pa,
                p.tau_sh_Pa.value_or(NAN), p.tau_pre_Pa.value_or(NAN), p.bulk_density_kg_m3, p.inertial_number_preshear,
                p.steady_state_reached ? "yes" : "NO", p.peak_found ? "yes" : "NO");
  for (const ReplayPoint& p : r.points)
    if (p.mixed_fraction > 0.0)
      std::printf("threads, %s: %.1f %% of the particles mixed, %.1f %% kicked after the barrier (the branch's last "
                  "neighbour list)\n",
                  p.condition.test_id.c_str(), 100.0 * p.mixed_fraction, 100.0 * p.late_fraction);
  for (const std::string& w : r.warnings) std::fprintf(stderr, "rstdem replay: warning: %s\n", w.c_str());
  std::printf("particles %zu, wall time %.1f s; results: %s/{curves/,summary.json,replay.h5}\n",
              r.points.empty() ? std::size_t{0} : r.points.front().particles, r.wall_time_s, out_dir.c_str());
}

}  // namespace rstdem::pipeline
