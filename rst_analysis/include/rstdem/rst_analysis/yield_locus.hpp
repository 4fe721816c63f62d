#pragma once
// Linearized yield locus, unconfined yield strength, steady-state Mohr circle and Jenike flow classes.
// Equations: docs/analysis.md and /work/shared/reference/rst-analysis.md §1 (cited there as §1.x).
#include <optional>
#include <string>
#include <vector>

namespace rstdem::rst {

/// Ordinary least squares tau = tau_c + slope * sigma over the shear points only (§1.2).
struct LinearFit {
  int n = 0;
  double slope = 0.0;                 ///< tan(phi_lin)
  double tau_c_Pa = 0.0;              ///< intercept (cohesion)
  std::optional<double> slope_se;     ///< needs n >= 3
  std::optional<double> tau_c_se_Pa;  ///< needs n >= 3
  std::optional<double> r_squared;    ///< undefined when all tau are equal
};

/// Throws std::invalid_argument for n < 2 or when all sigma are equal (no line through the points).
LinearFit fit_line(const std::vector<double>& sigma_Pa, const std::vector<double>& tau_Pa);

/// sigma_c = 2 tau_c (1 + sin phi)/cos phi = 2 tau_c (sqrt(1+a^2) + a)  (§1.3).
double unconfined_yield_strength(double tau_c_Pa, double slope);

/// The steady-state Mohr circle through the preshear point, centre on the sigma axis, tangent to the
/// linearized locus; the smaller root of the quadratic (§1.4).
struct MohrCircle {
  double centre_Pa = 0.0;      ///< m
  double radius_Pa = 0.0;      ///< R
  double sigma_1_Pa = 0.0;     ///< m + R
  double sigma_2_Pa = 0.0;     ///< m - R
  double sigma_tangent_Pa = 0.0;  ///< tangent point on the locus, < sigma_pre for the physical root
  double phi_e_deg = 0.0;      ///< sin phi_e = R / m
};

/// Returns nullopt when the preshear point lies above the extrapolated locus (tau_pre > tau_c + a sigma_pre):
/// no circle through it can touch the locus.
std::optional<MohrCircle> steady_state_circle(double tau_c_Pa, double slope, double sigma_pre_Pa, double tau_pre_Pa);

/// The rejected larger root (documented and tested only so the choice of root stays visible).
std::optional<double> steady_state_sigma_1_larger_root(double tau_c_Pa, double slope, double sigma_pre_Pa,
                                                        double tau_pre_Pa);

/// phi_sf = atan(tau_pre / sigma_pre) (§1.5).
double steady_state_friction_angle_deg(double sigma_pre_Pa, double tau_pre_Pa);

/// Jenike classes (§1.5), lower edge inclusive: ff_c < 1 "not flowing", 1 <= ff_c < 2 "very cohesive",
/// 2 <= ff_c < 4 "cohesive", 4 <= ff_c < 10 "easy-flowing", ff_c >= 10 "free-flowing".
std::string flow_class(double ff_c);

/// Everything derived from one yield locus. Missing values are nullopt and come with a warning.
struct LocusQuantities {
  std::optional<LinearFit> fit;
  std::optional<double> phi_lin_deg, sigma_c_Pa, sigma_1_Pa, sigma_2_Pa, phi_e_deg, phi_sf_deg, ff_c, ff_rho;
  std::optional<std::string> flow_class;
  std::vector<std::string> warnings;
};

/// Fit the shear points and derive all quantities. The steady-state circle uses (sigma_pre, tau_pre) with this
/// locus, unless `sigma_1_override` (with sigma_2, phi_e) is given: time yield loci take sigma_1 from the
/// instantaneous locus (§2), so the caller passes that circle in.
LocusQuantities derive_locus(const std::vector<double>& sigma_sh_Pa, const std::vector<double>& tau_sh_Pa,
                             std::optional<double> sigma_pre_Pa, std::optional<double> tau_pre_Pa,
                             std::optional<double> bulk_density_kg_m3,
                             const std::optional<MohrCircle>& circle_override = std::nullopt);

}  // namespace rstdem::rst
