#pragma once
// Synthetic raw RST exports for the thesis' time-consolidation design (Kalpoe 2024, Tables 3.1, 3.2, 4.7).
// The thesis' raw trials are not public; this generator stands in for them. Every file is labelled synthetic.
// Noise model and defaults: data/README.md "Generator".
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "rstdem/rst_analysis/trial.hpp"

namespace rstdem::rst {

/// Generating (time) yield locus for one consolidation time.
struct GeneratingLocus {
  double consolidation_time_h;
  double tau_c_Pa;
  double phi_lin_deg;
};

struct SynthSettings {
  std::uint64_t seed = 20240;
  int replicates = 3;
  std::vector<double> sigma_sh_Pa{400.0, 800.0, 1600.0, 3200.0};
  /// Thesis Table 3.2/3.3 cohesion and phi_lin (0 h: c = 49 Pa, phi 38.9 deg as in the brief).
  std::vector<GeneratingLocus> loci{{0.0, 49.0, 38.9}, {0.5, 2209.0, 41.4}, {1.0, 2504.0, 45.6}};
  double sigma_pre_Pa = 4000.0;
  /// tau_pre is chosen so the t = 0 locus' steady-state circle has this sigma_1; also the storage stress.
  double sigma_1_Pa = 8611.0;
  // Noise (relative standard deviations unless the name says Pa). All replicate and point offsets are centred
  // (zero mean over replicates / over the kept trials of a level), so the means are exactly the generating loci.
  double replicate_rel_sd = 0.01;     ///< per-replicate locus shift, at the lowest and highest kept stress
  double point_rel_sd = 0.003;        ///< per-trial scatter about the replicate's locus
  double low_stress_rel_sd = 0.04;    ///< extra scatter for sigma_sh < 600 Pa (thesis §3.3: large scatter at 400 Pa)
  double tau_pre_rel_sd = 0.005;      ///< per-trial steady-state level
  double curve_noise_tau_Pa = 5.0;    ///< white measurement noise on every tau sample
  double curve_noise_sigma_Pa = 3.0;  ///< white measurement noise on every sigma sample
  bool defects = true;                ///< bench-transfer defects (time-consolidated trials only)
  double defect_probability_below_600_Pa = 0.5;
  double defect_probability_below_1200_Pa = 0.25;
  std::string reference_table;        ///< written into each header (path relative to the output folder)
};

/// tau_pre such that the steady-state circle through (sigma_pre, tau_pre) tangent to tau = c + tan(phi) sigma
/// has the given sigma_1 (bisection on the closed form of §1.4). Throws if sigma_1 is out of reach.
double tau_pre_for_sigma_1(double tau_c_Pa, double phi_lin_deg, double sigma_pre_Pa, double sigma_1_Pa);

/// Trials in a fixed order (time, sigma_sh, replicate); test ids like "t0.5h_s800Pa_r2".
std::vector<Trial> generate_rst_set(const SynthSettings& settings);
/// Writes <dir>/<test_id>.csv for every trial; returns the paths.
std::vector<std::filesystem::path> write_rst_set(const std::filesystem::path& dir, const std::vector<Trial>& trials);

/// The generator's own record of what it drew, for tests: per trial the generated peak and preshear level.
struct SynthTruth {
  std::string test_id;
  double tau_sh_Pa, tau_pre_Pa;
  bool defect;
};
std::vector<SynthTruth> generate_truth(const SynthSettings& settings);

}  // namespace rstdem::rst
