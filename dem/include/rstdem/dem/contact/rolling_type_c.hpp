#pragma once
// Rolling resistance "type C": elastic-plastic spring-dashpot (EPSD) of Ai, Chen, Rotter & Ooi,
// Powder Technol. 206 (2011) 269-282, as EDEM "Type C" and LIGGGHTS `rolling_friction epsd` (contact-models.md §4):
//   k_r = 2.25 mu_r^2 R*^2 k_n,    M^k += -k_r omega_t dt,    |M^k| <= M_max = mu_r R* |F_n|,
//   M^d = -eta_r 2 sqrt(I_r k_r) omega_t while |M^k| < M_max, 0 once the limit is reached (LIGGGHTS: f = 0),
//   I_r = [1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2)]^-1 = [1/(1.4 m_i r_i^2) + 1/(1.4 m_j r_j^2)]^-1 (solid spheres).
// omega_t is the tangential part of omega_i - omega_j (torsion excluded); k_n is the normal model's S_n.
#include <Eigen/Core>
#include <cmath>

#include "rstdem/dem/contact/sub_model.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem::contact::rolling {

struct TypeC {
  struct Params {
    double rolling_friction = 0.0;  ///< mu_r (dimensionless; M_max = mu_r R* |F_n|)
    double damping_ratio = 0.0;     ///< eta_r
  };

  static Params make_params(const PairMaterial& pm) { return {pm.rolling_friction, pm.rolling_damping_ratio}; }

  /// I_r from the radii and m* alone: PairKinematics carries no individual masses, so both particles are taken to
  /// have the same density (one powder), m_i = m* (1 + (r_i/r_j)^3). For a wall (r_j = inf) I_r = 1.4 m_i r_i^2.
  static double equivalent_inertia_kg_m2(const PairKinematics& k) {
    const double ri = k.radius_i_m, rj = k.radius_j_m;
    const bool wall = !std::isfinite(rj);
    const double ratio3 = wall ? 0.0 : (ri / rj) * (ri / rj) * (ri / rj);
    const double mass_i = k.eff_mass_kg * (1.0 + ratio3);
    const double inv_i = 1.0 / (1.4 * mass_i * ri * ri);
    const double inv_j = wall ? 0.0 : 1.0 / (1.4 * k.eff_mass_kg * (1.0 + 1.0 / ratio3) * rj * rj);
    return 1.0 / (inv_i + inv_j);
  }

  static void apply(const Params& p, const PairKinematics& k, const NormalResponse& nr, ContactHistory& h,
                    PairForce& out) {
    const Vec3& n = k.normal;
    Eigen::Map<Vec3> spring_torque(h.rolling_torque_Nm);
    // Keep the stored torque in the tangent plane, length preserved (as the Mindlin spring).
    const double stored = spring_torque.norm();
    spring_torque -= spring_torque.dot(n) * n;
    const double projected = spring_torque.norm();
    spring_torque *= projected > 0.0 ? stored / projected : 0.0;

    const Vec3 rolling_velocity = k.rel_angular_velocity_rad_s - k.rel_angular_velocity_rad_s.dot(n) * n;
    const double r_star = k.eff_radius_m;
    const double stiffness = 2.25 * p.rolling_friction * p.rolling_friction * r_star * r_star * nr.stiffness_N_m;
    spring_torque -= stiffness * k.dt_s * rolling_velocity;

    const double limit = p.rolling_friction * r_star * std::abs(nr.force_N);
    const double magnitude = spring_torque.norm();
    Vec3 torque;
    if (magnitude > limit) {
      spring_torque *= limit / magnitude;
      torque = spring_torque;
    } else {
      const double damping = p.damping_ratio * 2.0 * std::sqrt(equivalent_inertia_kg_m2(k) * stiffness);
      torque = spring_torque - damping * rolling_velocity;
    }
    out.torque_on_i_Nm += torque;
    out.torque_on_j_Nm -= torque;
  }
};

}  // namespace rstdem::dem::contact::rolling
