// Trial reduction: preshear steady state and shear-to-failure peak (criteria: analysis.hpp, docs/analysis.md §3;
// rst-analysis.md §4 lists the public heuristics these follow).
#include <cmath>
#include <cstdio>

#include "rstdem/rst_analysis/analysis.hpp"

namespace rstdem::rst {
namespace {
std::string pct(double f) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f %%", 100.0 * f);
  return b;
}
std::string pa(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f Pa", v);
  return b;
}
// [begin, end) of the last run of `s` that ends at or before `limit`.
std::pair<std::size_t, std::size_t> last_run(const std::vector<Step>& steps, Step s, std::size_t limit) {
  std::size_t end = limit;
  while (end > 0 && steps[end - 1] != s) --end;
  std::size_t begin = end;
  while (begin > 0 && steps[begin - 1] == s) --begin;
  return {begin, end};
}
}  // namespace

TrialReduction reduce_trial(const Trial& trial, const SteadyStateCriterion& ss, const PeakCriterion& pk) {
  TrialReduction r;
  const Curve& c = trial.curve;
  const auto [sh_begin, sh_end] = last_run(c.step, Step::shear, c.size());
  if (sh_begin == sh_end) {
    r.failures.push_back("no shear step in the record");
  }
  // The preshear that consolidated this specimen is the last one before the shear to failure.
  const auto [pre_begin, pre_end] = last_run(c.step, Step::preshear, sh_begin == sh_end ? c.size() : sh_begin);
  if (pre_begin == pre_end) {
    r.notes.push_back("record has no preshear step: tau_pre unknown");
  } else if (static_cast<int>(pre_end - pre_begin) < ss.window_samples) {
    r.failures.push_back("preshear has " + std::to_string(pre_end - pre_begin) +
                         " samples, fewer than the steady-state window of " + std::to_string(ss.window_samples));
  } else {
    const std::size_t b = pre_end - ss.window_samples;
    const double n = ss.window_samples;
    double mt = 0, ms = 0, mx = 0;
    for (std::size_t i = b; i < pre_end; ++i) mt += c.tau_Pa[i], ms += c.sigma_Pa[i], mx += c.time_s[i];
    mt /= n, ms /= n, mx /= n;
    double var = 0, sxy = 0, sxx = 0;
    for (std::size_t i = b; i < pre_end; ++i) {
      const double dt = c.tau_Pa[i] - mt, dx = c.time_s[i] - mx;
      var += dt * dt, sxy += dx * dt, sxx += dx * dx;
    }
    const double rel_std = std::sqrt(var / (n - 1)) / std::abs(mt);
    // Drift = change of the fitted line across the window, relative to its mean (a slow creep passes the
    // std test but not this one).
    const double rel_drift = (sxx > 0 ? sxy / sxx : 0.0) * (c.time_s[pre_end - 1] - c.time_s[b]) / std::abs(mt);
    if (!(mt > 0.0)) {
      r.failures.push_back("preshear mean tau " + pa(mt) + " <= 0");
    } else if (rel_std > ss.max_rel_std || std::abs(rel_drift) > ss.max_rel_drift) {
      r.failures.push_back("preshear did not reach steady state (last " + std::to_string(ss.window_samples) +
                           " samples: rel std " + pct(rel_std) + ", drift " + pct(rel_drift) + "; limits " +
                           pct(ss.max_rel_std) + ", " + pct(ss.max_rel_drift) + ")");
    } else {
      r.tau_pre_Pa = mt;
      r.sigma_pre_Pa = ms;
    }
  }
  if (sh_begin == sh_end) return r;
  const int h = pk.smoothing_samples / 2;
  const int w = 2 * h + 1;
  const int n = static_cast<int>(sh_end - sh_begin);
  if (n < w + 2) {
    r.failures.push_back("shear step has " + std::to_string(n) + " samples: too few to find a peak");
    return r;
  }
  // Running sums: O(n) moving average.
  std::vector<double> smooth_tau(n, 0.0), smooth_sigma(n, 0.0);
  double st = 0, sg = 0;
  for (int i = 0; i < w; ++i) st += c.tau_Pa[sh_begin + i], sg += c.sigma_Pa[sh_begin + i];
  for (int j = h; j < n - h; ++j) {
    smooth_tau[j] = st / w, smooth_sigma[j] = sg / w;
    if (j + h + 1 < n) {
      st += c.tau_Pa[sh_begin + j + h + 1] - c.tau_Pa[sh_begin + j - h];
      sg += c.sigma_Pa[sh_begin + j + h + 1] - c.sigma_Pa[sh_begin + j - h];
    }
  }
  int jmax = h;
  for (int j = h; j < n - h; ++j)
    if (smooth_tau[j] > smooth_tau[jmax]) jmax = j;
  const double peak = smooth_tau[jmax];
  double after_min = peak;
  for (int j = jmax + 1; j < n - h; ++j) after_min = std::min(after_min, smooth_tau[j]);
  if (!(peak > 0.0)) {
    r.failures.push_back("shear step: maximum smoothed tau " + pa(peak) + " <= 0");
  } else if (after_min > (1.0 - pk.min_drop_fraction) * peak) {
    r.failures.push_back("no peak: smoothed tau never falls " + pct(pk.min_drop_fraction) + " below its maximum " +
                         pa(peak) + " before the end of the shear step");
  } else {
    r.tau_sh_Pa = peak;
    r.sigma_sh_Pa = smooth_sigma[jmax];
    r.time_peak_s = c.time_s[sh_begin + jmax];
  }
  return r;
}

}  // namespace rstdem::rst
