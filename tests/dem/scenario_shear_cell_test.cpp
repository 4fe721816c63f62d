// Shear cell scenarios at test size: the Schulze procedure in the fast periodic box (data/configs/fast.ini),
// branching from the preshear checkpoint, resume, halved velocity, ageing during storage, quarter cell.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "rstdem/dem/scenarios/scenario_config.hpp"

namespace fs = std::filesystem;
using namespace rstdem::dem;
using namespace rstdem::dem::scenarios;

namespace {
// A small box (~250 particles) so each test runs in seconds; the physics settings are fast.ini's.
std::vector<std::string> small_box(std::vector<std::string> extra = {}) {
  std::vector<std::string> o = {"--cell.box_length_m", "0.016", "--cell.box_width_m", "0.012", "--cell.bed_height_m", "0.010"};
  o.insert(o.end(), extra.begin(), extra.end());
  return o;
}
ScenarioConfig fast(std::vector<std::string> extra = {}) {
  return load_scenario_config(std::string(RSTDEM_DATA_DIR) + "/configs/fast.ini", small_box(extra));
}
fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "rstdem_scenario_test";
  fs::create_directories(d);
  return d / name;
}
const StageReport& report(const ShearCell& c, StageKind k) {
  for (auto it = c.state.reports.rbegin(); it != c.state.reports.rend(); ++it)
    if (it->kind == static_cast<int>(k)) return *it;
  throw std::runtime_error("no such stage report");
}
}  // namespace

TEST(ScenarioShearCell, PresheartReachesSteadyStateAndShearFindsPeak) {
  const ScenarioConfig c = fast();
  ShearCell cell(c.cell);
  cell.build();
  const auto t0 = std::chrono::steady_clock::now();
  cell.run(ShearCell::preshear_program(4000.0));
  const auto t1 = std::chrono::steady_clock::now();
  const StageReport& pre = report(cell, StageKind::preshear);
  std::printf("particles %zu  dt %.3g s  steps %lld  preshear wall %.1f s  tau_pre %.0f Pa sigma_pre %.0f Pa  rho_b %.0f  h %.4f  I %.4f  err %.0f Pa\n",
              cell.bed_particle_count(), cell.sim.system.settings.dt_s, (long long)cell.sim.system.step,
              std::chrono::duration<double>(t1 - t0).count(), cell.state.tau_pre_Pa, cell.state.sigma_pre_Pa,
              pre.bulk_density_kg_m3, pre.lid_height_m, pre.inertial_number, pre.rms_stress_error_Pa);
  for (const auto& r : cell.state.reports)
    std::printf("  stage %d met %d t %.4f disp %.4f sigma %.0f tau %.0f\n", r.kind, r.criterion_met, r.end_time_s, r.displacement_m, r.sigma_Pa, r.tau_Pa);
  EXPECT_TRUE(pre.criterion_met) << "preshear did not reach steady state by the criterion";
  EXPECT_NEAR(cell.state.sigma_pre_Pa, 4000.0, 0.05 * 4000.0);
  EXPECT_GT(cell.state.tau_pre_Pa, 0.2 * 4000.0);
  EXPECT_LT(cell.state.tau_pre_Pa, 1.5 * 4000.0);
  cell.begin_program();
  cell.run(ShearCell::shear_point_program(1600.0, 0.0, 0.0));
  const StageReport& sh = report(cell, StageKind::shear);
  std::printf("shear wall total %.1f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count());
  for (const auto& r : cell.state.reports)
    std::printf("  stage %d met %d t %.4f disp %.4f sigma %.0f tau %.0f\n", r.kind, r.criterion_met, r.end_time_s, r.displacement_m, r.sigma_Pa, r.tau_Pa);
  EXPECT_TRUE(sh.criterion_met) << "no peak within the travel limit";
  EXPECT_NEAR(sh.sigma_Pa, 1600.0, 0.1 * 1600.0);
}
