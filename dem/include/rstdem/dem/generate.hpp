#pragma once
// Particle generation: portable random numbers, truncated normal size distributions (by number or by volume),
// and insertion without overlap into a box or an annulus sector.
#include <cstdint>
#include <random>
#include <vector>

#include "rstdem/dem/material.hpp"
#include "rstdem/dem/system.hpp"

namespace rstdem::dem {

/// std::mt19937_64 (its output sequence is fixed by the standard) with our own uniform and normal transforms,
/// so a seed gives the same particles with every standard library (std::*_distribution are not portable).
class PortableRng {
public:
  explicit PortableRng(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  ///< [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  std::mt19937_64& engine() { return engine_; }

private:
  std::mt19937_64 engine_;
};

/// Standard normal CDF and its inverse (Acklam's rational approximation, refined by one Halley step).
double normal_cdf(double z);
double normal_quantile(double p);

/// A normal distribution of diameters truncated to [min_diameter_m, max_diameter_m]. `volume_weighted`:
/// mean/std describe the volume (mass) distribution q3, as laser diffraction reports it; sampling then
/// draws by number with weight d^-3 so that the generated packing has that volume distribution.
struct SizeDistribution {
  double mean_diameter_m = 0.0, std_diameter_m = 0.0;
  double min_diameter_m = 0.0, max_diameter_m = 0.0;
  bool volume_weighted = false;

  /// Truncation at the given quantiles of the untruncated normal (the thesis uses 10 % / 90 %).
  static SizeDistribution at_quantiles(double mean_m, double std_m, double lower_q, double upper_q, bool volume_weighted);
  /// From the (already coarse-grained) [particles] section: min/max as given, else mean +- 3 std.
  static SizeDistribution from_sizes(const ParticleSizes& model_scale_sizes, bool volume_weighted);

  double sample(PortableRng& rng) const;
};

/// `count` diameters.
std::vector<double> sample_diameters(const SizeDistribution& d, PortableRng& rng, std::size_t count);
/// Diameters until their total sphere volume reaches `solid_volume_m3` (the last one crosses it).
std::vector<double> sample_diameters_for_volume(const SizeDistribution& d, PortableRng& rng, double solid_volume_m3);

/// Insertion region: a box [lo, hi], or an annulus sector (axis z through axis_point_m, radii, angles, z range).
struct InsertionRegion {
  bool annulus = false;
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();            ///< box; for the annulus only lo.z / hi.z are used
  Vec3 axis_point_m = Vec3::Zero();
  double inner_radius_m = 0.0, outer_radius_m = 0.0;
  double start_rad = 0.0, angle_rad = 0.0;
};

/// Random sequential insertion of spheres of the given diameters (largest first) without overlap with each
/// other or with particles already in `system`, fully inside the region (a sector only needs the centre
/// inside its angles when it is periodic). Adds them to `system`; throws if a sphere does not fit within
/// `max_attempts_per_particle` (no silent dropping). Returns the ids.
std::vector<std::int64_t> insert_without_overlap(System& system, const InsertionRegion& region,
                                                 std::vector<double> diameters_m, int material, PortableRng& rng,
                                                 int max_attempts_per_particle = 10000);

}  // namespace rstdem::dem
