// Generator of synthetic raw exports (data/README.md "Generator"). Portable determinism: mt19937_64 (fully
// specified by the standard) + our own 53-bit uniform and Box-Muller normal, instead of the implementation-defined
// std::normal_distribution.
#include "rstdem/rst_analysis/synth.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <stdexcept>

#include "rstdem/rst_analysis/io.hpp"
#include "rstdem/rst_analysis/yield_locus.hpp"

namespace rstdem::rst {
namespace {
constexpr double kRad = std::numbers::pi / 180.0;

class Rng {
public:
  explicit Rng(std::uint64_t seed) : e_(seed) {}
  double uniform() { return static_cast<double>(e_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform(), r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * std::numbers::pi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }

private:
  std::mt19937_64 e_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// SplitMix64 finaliser: independent per-trial curve streams from (seed, index).
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::vector<double> centred_normals(Rng& rng, int n) {
  std::vector<double> z(n);
  double m = 0;
  for (auto& v : z) m += (v = rng.normal());
  m /= n;
  for (auto& v : z) v -= m;  // n = 1 gives 0: a single replicate is the generating locus itself
  return z;
}

std::string g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

struct Plan {
  Trial trial;
  SynthTruth truth;
};

std::vector<Plan> plan(const SynthSettings& s) {
  if (s.replicates < 1) throw std::invalid_argument("synth: replicates must be >= 1");
  if (s.sigma_sh_Pa.size() < 2) throw std::invalid_argument("synth: need >= 2 shear normal stresses");
  const GeneratingLocus* instant = nullptr;
  for (const auto& L : s.loci)
    if (L.consolidation_time_h == 0.0) instant = &L;
  if (!instant) throw std::invalid_argument("synth: the loci need a t = 0 h entry (it fixes tau_pre)");
  const double tau_pre = tau_pre_for_sigma_1(instant->tau_c_Pa, instant->phi_lin_deg, s.sigma_pre_Pa, s.sigma_1_Pa);
  Rng rng(s.seed);
  const int R = s.replicates;
  double s_lo = s.sigma_sh_Pa.front(), s_hi = s.sigma_sh_Pa.front();
  for (double x : s.sigma_sh_Pa) s_lo = std::min(s_lo, x), s_hi = std::max(s_hi, x);
  std::vector<Plan> out;
  for (const auto& L : s.loci) {
    const double a = std::tan(L.phi_lin_deg * kRad);
    auto line = [&](double sigma) { return L.tau_c_Pa + a * sigma; };
    // Replicate r's locus: the generating line shifted by an affine offset fixed at s_lo and s_hi, so each
    // replicate is itself a straight locus and the replicate mean is the generating one.
    const auto z_lo = centred_normals(rng, R), z_hi = centred_normals(rng, R);
    const auto tau_pre_z = centred_normals(rng, R * static_cast<int>(s.sigma_sh_Pa.size()));
    int k_pre = 0;
    for (double sigma_sh : s.sigma_sh_Pa) {
      std::vector<bool> defect(R, false);
      if (s.defects && L.consolidation_time_h > 0.0) {
        const double p = sigma_sh < 600.0 ? s.defect_probability_below_600_Pa
                         : sigma_sh < 1200.0 ? s.defect_probability_below_1200_Pa : 0.0;
        for (int r = 0; r < R; ++r) defect[r] = rng.uniform() < p;
      }
      // Per-trial scatter centred over the intact trials of this level (their mean stays on the locus).
      std::vector<double> z(R);
      int n_ok = 0;
      double mean = 0;
      for (int r = 0; r < R; ++r) {
        z[r] = rng.normal();
        if (!defect[r]) mean += z[r], ++n_ok;
      }
      if (n_ok > 0)
        for (int r = 0; r < R; ++r)
          if (!defect[r]) z[r] -= mean / n_ok;
      const double point_sd = std::hypot(s.point_rel_sd, sigma_sh < 600.0 ? s.low_stress_rel_sd : 0.0);
      for (int r = 0; r < R; ++r) {
        const double off_lo = s.replicate_rel_sd * line(s_lo) * z_lo[r], off_hi = s.replicate_rel_sd * line(s_hi) * z_hi[r];
        const double off = off_lo + (off_hi - off_lo) * (sigma_sh - s_lo) / (s_hi - s_lo);
        double tau_sh = (line(sigma_sh) + off) * (1.0 + point_sd * z[r]);
        const double u = rng.uniform();
        if (defect[r]) tau_sh = std::min(line(sigma_sh) * (0.35 + 0.3 * u), 1900.0);  // damaged bed: weak, < 2000 Pa
        Plan p;
        auto& m = p.trial.meta;
        m.test_id = "t" + g(L.consolidation_time_h) + "h_s" + g(sigma_sh) + "Pa_r" + std::to_string(r + 1);
        m.sample = "NaBH4 powder";
        m.procedure = L.consolidation_time_h > 0.0 ? "time_consolidation" : "yield_locus";
        m.replicate = r + 1;
        m.sigma_pre_Pa = s.sigma_pre_Pa;
        m.sigma_sh_Pa = sigma_sh;
        m.consolidation_time_h = L.consolidation_time_h;
        if (L.consolidation_time_h > 0.0) m.consolidation_stress_Pa = s.sigma_1_Pa;
        m.cell = "Schulze ring shear tester (synthetic record)";
        m.synthetic = true;
        m.synthetic_note = "(rstdem synth-rst, seed " + std::to_string(s.seed) + "; not a measurement)";
        m.reference_table = s.reference_table;
        m.extra.emplace_back("generating_tau_c_Pa", g(L.tau_c_Pa));
        m.extra.emplace_back("generating_phi_lin_deg", g(L.phi_lin_deg));
        m.extra.emplace_back("generated_defect", defect[r] ? "true" : "false");
        p.truth = {m.test_id, tau_sh, tau_pre * (1.0 + s.tau_pre_rel_sd * tau_pre_z[k_pre++]), defect[r]};
        out.push_back(std::move(p));
      }
    }
  }
  return out;
}

// Curve of one trial (data/README.md): preshear to steady state, shear back, optional storage, shear to a peak.
void build_curve(const SynthSettings& s, std::size_t index, Plan& p) {
  Rng rng(mix(s.seed ^ mix(index + 1)));
  Curve& c = p.trial.curve;
  const auto& m = p.trial.meta;
  const double dt = 1.0;                     // s per sample while shearing
  const double v = 2.0e-3 / 60.0;            // shear velocity 2 mm/min, in m/s
  double t = 0.0, x = 0.0, h = 0.0200;       // time, shear displacement, lid height (20 mm bed)
  auto push = [&](Step st, double sigma, double tau) {
    c.time_s.push_back(t);
    c.step.push_back(st);
    c.sigma_Pa.push_back(sigma + s.curve_noise_sigma_Pa * rng.normal());
    c.tau_Pa.push_back(tau + s.curve_noise_tau_Pa * rng.normal());
    c.displacement_m.push_back(x);
    c.lid_height_m.push_back(h);
  };
  const int n_pre = 150, n_back = 15, n_shear = 100, i_peak = 45;
  const double tau_pre = p.truth.tau_pre_Pa;
  for (int i = 0; i < n_pre; ++i) {  // first-order approach to steady flow, time constant 20 samples
    push(Step::preshear, m.sigma_pre_Pa, tau_pre * (1.0 - std::exp(-(i + 1) / 20.0)));
    t += dt, x += v * dt, h -= 4e-4 / 20.0 * std::exp(-(i + 1) / 20.0);
  }
  for (int i = 0; i < n_back; ++i) {  // reverse rotation until tau ~ 0
    push(Step::shear_back, m.sigma_pre_Pa, tau_pre * (1.0 - (i + 1.0) / n_back));
    t += dt, x -= 0.2 * v * dt;
  }
  if (m.consolidation_time_h > 0.0) {  // storage at rest under the consolidation stress, one sample per 5 min
    const int n_store = static_cast<int>(std::round(m.consolidation_time_h * 3600.0 / 300.0));
    for (int i = 0; i <= n_store; ++i) {
      push(Step::consolidation, *m.consolidation_stress_Pa, 0.0);
      t += (i < n_store ? 300.0 : dt);
      h -= 5e-5 / (n_store + 1);
    }
  }
  const double peak = p.truth.tau_sh_Pa;
  for (int i = 0; i < n_shear; ++i) {
    const double f = static_cast<double>(i + 1) / i_peak;
    // Parabolic rise to the peak (zero slope there), then softening by 10 % towards a residual level.
    const double tau = (i + 1 <= i_peak) ? peak * (1.0 - (1.0 - f) * (1.0 - f))
                                         : peak * (1.0 - 0.1 * (1.0 - std::exp(-(i + 1 - i_peak) / 12.0)));
    push(Step::shear, m.sigma_sh_Pa, tau);
    t += dt, x += v * dt, h += (i + 1 <= i_peak ? 2e-6 : 0.0);
  }
}
}  // namespace

double tau_pre_for_sigma_1(double c, double phi_deg, double sigma_pre, double sigma_1) {
  const double a = std::tan(phi_deg * kRad);
  // sigma_1 rises monotonically with tau_pre from 0 (circle = sigma_pre point) to tau_Y (the double root).
  double lo = 0.0, hi = c + a * sigma_pre;
  auto s1 = [&](double tp) { return steady_state_circle(c, a, sigma_pre, tp)->sigma_1_Pa; };
  const double s_at_0 = s1(lo), s_at_y = s1(hi);
  if (!((sigma_1 - s_at_0) * (sigma_1 - s_at_y) <= 0.0))
    throw std::invalid_argument("tau_pre_for_sigma_1: sigma_1 " + g(sigma_1) + " Pa outside [" + g(std::min(s_at_0, s_at_y)) +
                                ", " + g(std::max(s_at_0, s_at_y)) + "] Pa");
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if ((s1(mid) - sigma_1) * (s_at_0 - sigma_1) > 0.0) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<Trial> generate_rst_set(const SynthSettings& s) {
  auto plans = plan(s);
  std::vector<Trial> out;
  out.reserve(plans.size());
  for (std::size_t i = 0; i < plans.size(); ++i) {
    build_curve(s, i, plans[i]);
    out.push_back(std::move(plans[i].trial));
  }
  return out;
}

std::vector<SynthTruth> generate_truth(const SynthSettings& s) {
  std::vector<SynthTruth> out;
  for (auto& p : plan(s)) out.push_back(p.truth);
  return out;
}

std::vector<std::filesystem::path> write_rst_set(const std::filesystem::path& dir, const std::vector<Trial>& trials) {
  std::filesystem::create_directories(dir);
  std::vector<std::filesystem::path> paths;
  for (const auto& t : trials) {
    paths.push_back(dir / (t.meta.test_id + ".csv"));
    write_export(paths.back(), t);
  }
  return paths;
}

}  // namespace rstdem::rst
