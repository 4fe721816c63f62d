#include "rstdem/dem/generate.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <unordered_map>

namespace rstdem::dem {

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); }

double normal_quantile(double p) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("normal_quantile: p must be in (0, 1)");
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00};
  const double pl = 0.02425;
  double x;
  if (p < pl) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - pl) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  // One Halley step brings the relative error to ~1e-15.
  const double e = normal_cdf(x) - p;
  const double u = e * std::sqrt(2 * std::numbers::pi) * std::exp(0.5 * x * x);
  return x - u / (1 + 0.5 * x * u);
}

SizeDistribution SizeDistribution::at_quantiles(double mean_m, double std_m, double lower_q, double upper_q, bool vw) {
  if (!(mean_m > 0 && std_m >= 0 && lower_q > 0 && lower_q < upper_q && upper_q < 1))
    throw std::invalid_argument("SizeDistribution: need mean > 0, std >= 0, 0 < lower_q < upper_q < 1");
  SizeDistribution d{mean_m, std_m, mean_m + std_m * normal_quantile(lower_q), mean_m + std_m * normal_quantile(upper_q), vw};
  if (!(d.min_diameter_m > 0)) throw std::invalid_argument("SizeDistribution: lower quantile gives a diameter <= 0");
  return d;
}

SizeDistribution SizeDistribution::from_sizes(const ParticleSizes& s, bool vw) {
  SizeDistribution d{s.mean_diameter_m, s.std_diameter_m, s.min_diameter_m, s.max_diameter_m, vw};
  if (!(d.min_diameter_m > 0)) d.min_diameter_m = std::max(s.mean_diameter_m - 3 * s.std_diameter_m, 0.05 * s.mean_diameter_m);
  if (!(d.max_diameter_m > 0)) d.max_diameter_m = s.mean_diameter_m + 3 * s.std_diameter_m;
  if (!(d.mean_diameter_m > 0 && d.min_diameter_m <= d.max_diameter_m))
    throw std::invalid_argument("SizeDistribution: [particles] needs mean_diameter_m > 0 and min <= max");
  return d;
}

double SizeDistribution::sample(PortableRng& rng) const {
  if (std_diameter_m == 0.0 || min_diameter_m == max_diameter_m) return std::clamp(mean_diameter_m, min_diameter_m, max_diameter_m);
  const double f_lo = normal_cdf((min_diameter_m - mean_diameter_m) / std_diameter_m);
  const double f_hi = normal_cdf((max_diameter_m - mean_diameter_m) / std_diameter_m);
  for (int attempt = 0; attempt < 1000000; ++attempt) {
    // Inverse CDF restricted to [F(lo), F(hi)]: exact truncation, no rejection of the normal itself.
    const double u = f_lo + (f_hi - f_lo) * rng.uniform();
    const double dd = std::clamp(mean_diameter_m + std_diameter_m * normal_quantile(std::clamp(u, 1e-300, 1 - 1e-16)),
                                 min_diameter_m, max_diameter_m);
    if (!volume_weighted) return dd;
    const double w = std::pow(min_diameter_m / dd, 3);  // number density = volume density / d^3
    if (rng.uniform() < w) return dd;
  }
  throw std::runtime_error("SizeDistribution::sample: rejection sampling did not terminate");
}

std::vector<double> sample_diameters(const SizeDistribution& d, PortableRng& rng, std::size_t count) {
  std::vector<double> out(count);
  for (double& x : out) x = d.sample(rng);
  return out;
}

std::vector<double> sample_diameters_for_volume(const SizeDistribution& d, PortableRng& rng, double volume) {
  std::vector<double> out;
  double total = 0.0;
  while (total < volume) {
    out.push_back(d.sample(rng));
    total += std::numbers::pi / 6.0 * std::pow(out.back(), 3);
  }
  return out;
}

std::vector<std::int64_t> insert_without_overlap(System& s, const InsertionRegion& g, std::vector<double> diam,
                                                 int material, PortableRng& rng, int max_attempts) {
  std::sort(diam.begin(), diam.end(), std::greater<>());
  const double d_max = diam.empty() ? 0.0 : diam.front();
  double cell = d_max;
  for (double r : s.particles.radius_m) cell = std::max(cell, 2 * r);
  if (!(cell > 0)) return {};
  // Hash grid over all spheres (existing + inserted) for the overlap test.
  std::unordered_map<std::int64_t, std::vector<std::int32_t>> grid;
  std::vector<Vec3> pos;
  std::vector<double> rad;
  auto key = [&](const Vec3& x, int dx = 0, int dy = 0, int dz = 0) {
    const auto i = static_cast<std::int64_t>(std::floor(x.x() / cell)) + dx, j = static_cast<std::int64_t>(std::floor(x.y() / cell)) + dy,
               k = static_cast<std::int64_t>(std::floor(x.z() / cell)) + dz;
    return (i & 0x1FFFFF) | ((j & 0x1FFFFF) << 21) | ((k & 0x1FFFFF) << 42);
  };
  auto add = [&](const Vec3& x, double r) {
    grid[key(x)].push_back(static_cast<std::int32_t>(pos.size()));
    pos.push_back(x);
    rad.push_back(r);
  };
  for (std::size_t i = 0; i < s.particles.size(); ++i) add(s.particles.position_m[i], s.particles.radius_m[i]);
  // Periodic images are not checked here: regions are expected to keep one radius from periodic faces,
  // or overlaps across them are resolved by the first steps (they are small by construction).
  std::vector<std::int64_t> ids;
  for (double dd : diam) {
    const double r = 0.5 * dd;
    bool placed = false;
    for (int attempt = 0; attempt < max_attempts && !placed; ++attempt) {
      Vec3 x;
      if (!g.annulus) {
        for (int a = 0; a < 3; ++a) x[a] = rng.uniform(g.lo[a] + r, g.hi[a] - r);
      } else {
        const double r_in = g.inner_radius_m + r, r_out = g.outer_radius_m - r;
        const double rho = std::sqrt(rng.uniform(r_in * r_in, r_out * r_out));  // uniform in area
        const double th = g.start_rad + g.angle_rad * rng.uniform();
        x = g.axis_point_m + Vec3(rho * std::cos(th), rho * std::sin(th), 0.0);
        x.z() = rng.uniform(g.lo.z() + r, g.hi.z() - r);
      }
      bool free = true;
      for (int dx = -1; dx <= 1 && free; ++dx)
        for (int dy = -1; dy <= 1 && free; ++dy)
          for (int dz = -1; dz <= 1 && free; ++dz) {
            const auto it = grid.find(key(x, dx, dy, dz));
            if (it == grid.end()) continue;
            for (std::int32_t o : it->second) {
              const double rs = r + rad[static_cast<std::size_t>(o)];
              if ((pos[static_cast<std::size_t>(o)] - x).squaredNorm() < rs * rs) { free = false; break; }
            }
          }
      if (!free) continue;
      add(x, r);
      ids.push_back(s.add_particle(x, r, material));
      placed = true;
    }
    if (!placed)
      throw std::runtime_error("insert_without_overlap: no free place for a sphere of diameter " + std::to_string(dd) +
                               " m after " + std::to_string(max_attempts) + " attempts (" + std::to_string(ids.size()) +
                               " of " + std::to_string(diam.size()) + " inserted): enlarge the region or insert fewer");
  }
  return ids;
}

}  // namespace rstdem::dem
