#pragma once
// The synth stage (`rstdem synth`): a measured-like dataset (raw exports with replicates, noise and optional defect
// trials) from DEM replays of a test design with hidden effects switched on, plus out/synth.json (the truth);
// `rstdem analyse out` reads it like measurements (docs/calibration.md, "Synthetic data").
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rstdem::pipeline {

struct SynthOptions {
  std::string config;                          ///< DEM scenario config
  std::vector<std::string> overrides;          ///< `--section.key VALUE` for the model
  std::vector<std::filesystem::path> tests;    ///< plans or exports giving the design
  std::vector<std::string> effects;            ///< NAME=VALUE (registry effect amplitude) or KEY=VALUE
  std::string noise = "0";                     ///< replicate noise: SD in Pa ("120") or percent ("5%")
  int replicates = 0;                          ///< per condition (0: the plan's, at least 3)
  int defects = 0;                             ///< time-consolidated trials damaged in the bench transfer
  std::uint64_t seed = 1;                      ///< noise seed
  unsigned jobs = 0;                           ///< replay groups run concurrently (0: cores)
  std::filesystem::path out;
};

/// Replays the design, writes the exports and synth.json, prints the analyse command with the DEM's own criteria;
/// returns synth.json. std::invalid_argument naming the option for a bad effect, noise or defect count.
nlohmann::json synth_stage(const SynthOptions& o);

}  // namespace rstdem::pipeline
