#pragma once
// The shared shear-box benchmark, the same case as /work/shared/peers/liggghts-shear.in: 10044 spheres
// d = 2 mm on an 18 x 18 x 31 jittered simple-cubic lattice (2.2 mm), periodic x/y (39.6 mm), floor z = 0,
// settle, then shear (bottom 2 d frozen, top 2 d layer at 0.2 m/s in x, free in z).
#include <cstdint>
#include <string>
#include <vector>

#include "rstdem/dem/simulation.hpp"

namespace rstdem::dem {

struct ShearBoxOptions {
  std::int64_t settle_steps = 10000;
  std::int64_t shear_steps = 10000;
  std::string contact = "hertz";   ///< "hertz" (Hertz-Mindlin) or "eepa_type_c" (liggghts-shear-eepa.in)
  std::uint64_t seed = 15485863;   ///< lattice jitter (the LIGGGHTS input's seed; the generators differ)
  int threads = 1;
  std::string save_settled_path;   ///< write a checkpoint after settling (optional)
  std::string load_settled_path;   ///< start from such a checkpoint: no settling phase
};

struct ShearBoxPhase {
  double wall_time_s = 0.0;
  double particle_steps_per_s = 0.0;
  std::int64_t rebuilds = 0;
  double rebuild_time_s = 0.0;
  double mean_neighbours = 0.0;        ///< half-list entries per particle at the end
  double coordination_number = 0.0;    ///< at the end
  double kinetic_energy_J = 0.0;
  double cpu_time_s = 0.0;             ///< process CPU time (less sensitive to other load than wall time)
  double mixed_fraction = 0.0;         ///< threads > 1: share of particles summed through the slots (force_loop.hpp)
  double late_fraction = 0.0;          ///< threads > 1: share of particles kicked after the barrier (ForceScratch::late)
  double force_time_s = 0.0;           ///< wall-clock time in the force evaluations
  double rebuild_parallel_time_s = 0.0;  ///< threads > 1: the rebuilds' time in parallel regions
  /// threads > 1: [3 t + k] thread t's busy time in the pair passes (k = 0), the gather (1), the walls (2)
  std::vector<double> thread_busy_s;
};

struct ShearBoxResult {
  std::size_t particles_start = 0, particles_end = 0;
  ShearBoxPhase settle, shear;
  double bed_top_m = 0.0;
};

/// Builds the initial state (lattice, walls, periodicity, law) into `sim`.
void build_shear_box(Simulation& sim, const ShearBoxOptions& options);
/// Freezes the bottom 2 d and drives the top 2 d layer (LIGGGHTS: fix freeze / velocity set + setforce 0 0 NULL).
void start_shear(Simulation& sim, double top_speed_m_s = 0.2);
ShearBoxResult run_shear_box(const ShearBoxOptions& options);

}  // namespace rstdem::dem
