#pragma once
// INI sections of the shear-cell scenarios: [cell], [procedure], [consolidation], [output] (docs/replay.md,
// "Configuration"), composed with the DEM model's sections (dem/config.hpp) through ini::Config.
#include <filesystem>
#include <string>
#include <vector>

#include "rstdem/common/ini.hpp"
#include "rstdem/dem/config.hpp"
#include "rstdem/dem/scenarios/shear_cell.hpp"

namespace rstdem::dem::scenarios {

/// Time consolidation "after" (Kalpoe 2024, eq 4.8/4.9): parameters as functions of consolidation time t [h],
///   mu(t) = scale * poly_mu(t),  Delta_gamma(t) = scale * poly_gamma(t)  [J/m^2],  0 <= t <= max_time_h,
/// polynomial coefficients highest power first. The thesis' values are model-scale (coarse-grained, factor 7):
/// mu is not scaled by coarse_grain() (material.hpp), Delta_gamma is divided by the factor to get the real value.
struct AfterRelation {
  double scale = 0.52;
  std::vector<double> static_friction_coefficients{-1.37, 2.62, 0.462};
  std::vector<double> surface_energy_coefficients_J_m2{-14.3, 27.5, 5.00};
  double max_time_h = 1.0;
  double static_friction(double t_h) const;
  double surface_energy_J_m2(double t_h) const;  ///< model scale
};

enum class ConsolidationMethod { after, during };
const char* to_string(ConsolidationMethod m);

struct ConsolidationSettings {
  ConsolidationMethod method = ConsolidationMethod::after;
  AfterRelation after;
};

struct OutputSettings {
  double checkpoint_every_wall_s = 60.0;
};

struct ScenarioConfig {
  CellConfig cell;                      ///< DEM model + [cell] + [procedure] + storage part of [consolidation]
  ConsolidationSettings consolidation;
  OutputSettings output;
  std::string path;                     ///< the INI file
};

boost::program_options::options_description scenario_options();
/// Reads the DEM sections and the scenario sections; InputError with file/line/key on invalid values.
ScenarioConfig read_scenario_config(const ini::Config& cfg);
ScenarioConfig load_scenario_config(const std::string& path, const std::vector<std::string>& overrides = {});

/// The "after" model for consolidation time t: [material] static_friction and surface_energy replaced by the
/// relation (model-scale values converted to real scale), coarse graining re-applied. t = 0 with the thesis'
/// relation gives mu 0.24, 2.6 J/m^2 (model scale), its 0 h set. Throws InputError outside [0, max_time_h].
DemConfig consolidated_after(const DemConfig& base, const AfterRelation& relation, double consolidation_time_h);

/// `rstdem bed`: a time-consolidated bed ("after" parameters for t), filled, settled and compressed to
/// `stress_Pa` in the configured cell; written as a checkpoint (System state at the root, readable by
/// System::load_checkpoint; scenario state under /cell; parameters as attributes under /bed).
struct BedResult {
  double static_friction = 0.0, surface_energy_model_J_m2 = 0.0, bulk_density_kg_m3 = 0.0, lid_height_m = 0.0;
  double sigma_Pa = 0.0;
  std::size_t particles = 0;
};
BedResult make_consolidated_bed(const ScenarioConfig& config, double consolidation_time_h, double stress_Pa,
                                const std::filesystem::path& out, const RunHooks& hooks = {});

}  // namespace rstdem::dem::scenarios
