#include "rstdem/rst_analysis/yield_locus.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace rstdem::rst {
namespace {
constexpr double kDeg = 180.0 / std::numbers::pi;

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}
}  // namespace

LinearFit fit_line(const std::vector<double>& sigma, const std::vector<double>& tau) {
  if (sigma.size() != tau.size()) throw std::invalid_argument("fit_line: sigma and tau differ in length");
  const int n = static_cast<int>(sigma.size());
  if (n < 2) throw std::invalid_argument("fit_line: need at least 2 shear points");
  // Centred sums instead of the raw Sxx - Sx^2/n of §1.2: algebraically identical, but free of cancellation.
  double mean_s = 0.0, mean_t = 0.0;
  for (int i = 0; i < n; ++i) mean_s += sigma[i], mean_t += tau[i];
  mean_s /= n;
  mean_t /= n;
  double sxx = 0.0, sxy = 0.0, syy = 0.0;
  for (int i = 0; i < n; ++i) {
    const double ds = sigma[i] - mean_s, dt = tau[i] - mean_t;
    sxx += ds * ds, sxy += ds * dt, syy += dt * dt;
  }
  if (!(sxx > 0.0)) throw std::invalid_argument("fit_line: all shear points have the same normal stress");
  LinearFit f;
  f.n = n;
  f.slope = sxy / sxx;
  f.tau_c_Pa = mean_t - f.slope * mean_s;
  double ss_res = 0.0, sum_s2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double r = tau[i] - f.tau_c_Pa - f.slope * sigma[i];
    ss_res += r * r;
    sum_s2 += sigma[i] * sigma[i];
  }
  if (n >= 3) {
    // se(a) = sqrt(n s^2 / D), se(tau_c) = sqrt(Sxx s^2 / D) with D = n * sxx (centred) (§1.2).
    const double s2 = ss_res / (n - 2);
    f.slope_se = std::sqrt(s2 / sxx);
    f.tau_c_se_Pa = std::sqrt(sum_s2 * s2 / (n * sxx));
  }
  if (syy > 0.0) f.r_squared = 1.0 - ss_res / syy;
  return f;
}

double unconfined_yield_strength(double tau_c, double a) { return 2.0 * tau_c * (std::sqrt(1.0 + a * a) + a); }

namespace {
// Discriminant tau_Y^2 - tau_pre^2 of §1.4; nullopt when the preshear point is above the locus. A relative
// 1e-9 tolerance lets the double root (tau_pre = tau_Y) survive rounding.
std::optional<double> circle_discriminant(double tau_c, double a, double sigma_pre, double tau_pre) {
  const double tau_y = tau_c + a * sigma_pre;
  double disc = tau_y * tau_y - tau_pre * tau_pre;
  if (disc < 0.0) {
    if (disc < -1e-9 * tau_y * tau_y) return std::nullopt;
    disc = 0.0;
  }
  return disc;
}
}  // namespace

std::optional<MohrCircle> steady_state_circle(double tau_c, double a, double sigma_pre, double tau_pre) {
  const auto disc = circle_discriminant(tau_c, a, sigma_pre, tau_pre);
  if (!disc) return std::nullopt;
  const double k = std::sqrt(1.0 + a * a);  // 1/cos(phi_lin)
  MohrCircle c;
  c.centre_Pa = k * k * sigma_pre + a * tau_c - k * std::sqrt(*disc);  // minus root: the smaller circle
  c.radius_Pa = (a * c.centre_Pa + tau_c) / k;                         // R = m sin(phi) + tau_c cos(phi)
  c.sigma_1_Pa = c.centre_Pa + c.radius_Pa;
  c.sigma_2_Pa = c.centre_Pa - c.radius_Pa;
  c.sigma_tangent_Pa = c.centre_Pa - a * (a * c.centre_Pa + tau_c) / (k * k);
  c.phi_e_deg = std::asin(c.radius_Pa / c.centre_Pa) * kDeg;  // sin(phi_e) = R/m (§1.5)
  return c;
}

std::optional<double> steady_state_sigma_1_larger_root(double tau_c, double a, double sigma_pre, double tau_pre) {
  const auto disc = circle_discriminant(tau_c, a, sigma_pre, tau_pre);
  if (!disc) return std::nullopt;
  const double k = std::sqrt(1.0 + a * a);
  const double m = k * k * sigma_pre + a * tau_c + k * std::sqrt(*disc);
  return m + (a * m + tau_c) / k;
}

double steady_state_friction_angle_deg(double sigma_pre, double tau_pre) { return std::atan(tau_pre / sigma_pre) * kDeg; }

std::string flow_class(double ff_c) {
  if (ff_c < 1.0) return "not flowing";
  if (ff_c < 2.0) return "very cohesive";
  if (ff_c < 4.0) return "cohesive";
  if (ff_c < 10.0) return "easy-flowing";
  return "free-flowing";
}

LocusQuantities derive_locus(const std::vector<double>& sigma_sh, const std::vector<double>& tau_sh,
                             std::optional<double> sigma_pre, std::optional<double> tau_pre,
                             std::optional<double> bulk_density, const std::optional<MohrCircle>& circle_override) {
  LocusQuantities q;
  if (tau_pre && sigma_pre && *sigma_pre > 0.0) q.phi_sf_deg = steady_state_friction_angle_deg(*sigma_pre, *tau_pre);
  if (sigma_sh.size() < 2) {
    q.warnings.push_back("only " + std::to_string(sigma_sh.size()) +
                         " shear point(s): no yield locus (need >= 2); tau_c, phi_lin, sigma_c, sigma_1, ff_c undefined");
    return q;
  }
  try {
    q.fit = fit_line(sigma_sh, tau_sh);
  } catch (const std::invalid_argument& e) {
    q.warnings.push_back(std::string("no yield locus: ") + e.what());
    return q;
  }
  const LinearFit& f = *q.fit;
  if (f.n == 2) q.warnings.push_back("2 shear points: the line is exact, no standard errors");
  q.phi_lin_deg = std::atan(f.slope) * kDeg;
  if (f.slope <= 0.0)
    q.warnings.push_back("slope " + fmt(f.slope) + " <= 0: shear strength does not rise with normal stress");
  if (f.slope < 0.0) {
    q.warnings.push_back("negative slope: sigma_c, sigma_1 and ff_c are not computed (non-physical locus)");
    return q;
  }
  const bool cohesive = f.tau_c_Pa > 0.0;
  if (cohesive) {
    q.sigma_c_Pa = unconfined_yield_strength(f.tau_c_Pa, f.slope);
  } else {
    q.warnings.push_back("tau_c " + fmt(f.tau_c_Pa) +
                         " Pa <= 0: no unconfined yield strength (sigma_c <= 0), ff_c unbounded; class free-flowing");
  }
  std::optional<MohrCircle> circle = circle_override;
  if (!circle) {
    if (!sigma_pre || !tau_pre) {
      q.warnings.push_back("no preshear point: sigma_1, sigma_2, phi_e and ff_c undefined");
    } else {
      circle = steady_state_circle(f.tau_c_Pa, f.slope, *sigma_pre, *tau_pre);
      if (!circle)
        q.warnings.push_back("preshear point (" + fmt(*sigma_pre) + ", " + fmt(*tau_pre) +
                             ") Pa lies above the linearized locus (tau_Y = " + fmt(f.tau_c_Pa + f.slope * *sigma_pre) +
                             " Pa): no steady-state Mohr circle, sigma_1 and ff_c undefined");
    }
  }
  if (circle) {
    q.sigma_1_Pa = circle->sigma_1_Pa;
    q.sigma_2_Pa = circle->sigma_2_Pa;
    q.phi_e_deg = circle->phi_e_deg;
    if (cohesive) {
      q.ff_c = circle->sigma_1_Pa / *q.sigma_c_Pa;
      q.flow_class = flow_class(*q.ff_c);
      if (bulk_density) q.ff_rho = *q.ff_c * *bulk_density / 1000.0;  // ff_rho = ff_c rho_b / 1000 kg/m3 (§1.5)
    } else {
      q.flow_class = "free-flowing";
    }
  }
  return q;
}

}  // namespace rstdem::rst
