#pragma once
// The DEM model's INI sections [material], [wall], [particles], [contact], [simulation] (keys and defaults:
// docs/contact-models.md "Configuration"), read and validated into the structs of material.hpp.
//
// Composable with other modules' sections through ini::Config (common/ini.hpp):
//   po::options_description schema;  schema.add(dem::dem_options()).add(my_engine_options());
//   const auto cfg = ini::Config::load(path, schema, overrides);
//   const dem::DemConfig dem = dem::read_dem_config(cfg);
#include <boost/program_options.hpp>

#include "rstdem/common/ini.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem {

/// Everything the contact laws and the time step need, as given (real scale) and as simulated (model scale).
struct DemConfig {
  Material material;            ///< [material], real particles
  WallMaterial wall;            ///< [wall]
  ParticleSizes particles;      ///< [particles], real particles
  ContactOptions contact;       ///< [contact]
  SimulationOptions simulation; ///< [simulation]
  CoarseGrained model;          ///< coarse_grain(material, particles): what the simulation uses
  bool has_time_step = false;   ///< false when no particle size is known (no [particles] diameters, no radius_m)
  TimeStep time_step;           ///< chosen/checked step for the smallest model-scale particle
};

/// The option descriptions of the five sections (names "section.key").
boost::program_options::options_description dem_options();

/// Read and validate. Throws InputError naming file, line and key (e.g. lambda_p outside [0, 1), restitution
/// outside (0, 1], negative diameters, time step above the stable limit).
DemConfig read_dem_config(const ini::Config& cfg);

/// Smallest model-scale radius: min diameter / 2, else mean diameter / 2, else [contact] radius_m; 0 if none.
double smallest_model_radius_m(const DemConfig& c);

const char* to_string(NormalModel m);
const char* to_string(RollingModel m);
const char* to_string(FrictionReference r);

}  // namespace rstdem::dem
