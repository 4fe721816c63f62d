#pragma once
// Mindlin tangential spring with Coulomb limit, as EDEM's Hertz-Mindlin (no slip) (contact-models.md §3):
//   S_t = 8 G* a (a = sqrt(R* delta) from the normal model, times an optional stiffness multiplier),
//   F_t = -S_t xi - 2 sqrt(5/6) |beta| sqrt(S_t m*) v_t  while sticking,  |F_t| = mu F_ref when sliding,
// with xi the accumulated tangential displacement (history). The Coulomb test uses the spring force only and
// damping is dropped while sliding (LIGGGHTS tangential history), so the sliding force is exactly mu F_ref.
// F_ref = |F_n| (total_normal) or |F_n - f0 + k_adh delta^chi| (elastic_adhesive, Luding 2008), see material.hpp.
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross()
#include <cmath>

#include "rstdem/dem/contact/sub_model.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem::contact::tangential {

struct Mindlin {
  struct Params {
    double eff_shear_modulus_Pa = 0.0;       ///< G*
    double stiffness_multiplier = 1.0;       ///< S_t = multiplier * 8 G* a
    double damping_factor = 0.0;             ///< -2 sqrt(5/6) beta(e) >= 0
    double friction_coefficient = 0.0;       ///< mu_s
    double adhesive_reference_weight = 0.0;  ///< 1: add the normal model's adhesive offset to F_n (Luding)
  };

  static Params make_params(const PairMaterial& pm) {
    return {pm.eff_shear_modulus_Pa, pm.tangential_stiffness_multiplier, restitution_damping_factor(pm.restitution),
            pm.static_friction, pm.friction_reference == FrictionReference::elastic_adhesive ? 1.0 : 0.0};
  }

  static void apply(const Params& p, const PairKinematics& k, const NormalResponse& nr, ContactHistory& h,
                    PairForce& out) {
    const Vec3& n = k.normal;
    Eigen::Map<Vec3> spring(h.tangential_spring_m);
    // Keep the spring in the current tangent plane: project out the normal part and restore the length
    // (LAMMPS granular "rotate history"), so a turning normal neither creates nor destroys stored energy.
    const double stored_length = spring.norm();
    spring -= spring.dot(n) * n;
    const double projected_length = spring.norm();
    spring *= projected_length > 0.0 ? stored_length / projected_length : 0.0;

    const Vec3 tangential_velocity = k.rel_velocity_m_s - k.rel_velocity_m_s.dot(n) * n;
    spring += tangential_velocity * k.dt_s;

    const double stiffness = p.stiffness_multiplier * 8.0 * p.eff_shear_modulus_Pa * nr.contact_radius_m;
    const Vec3 spring_force = -stiffness * spring;
    const double spring_magnitude = spring_force.norm();
    // The offset is only read for Luding's reference: EEPA leaves it NaN (uncomputed) otherwise.
    const double reference = p.adhesive_reference_weight != 0.0
                                 ? nr.force_N + p.adhesive_reference_weight * nr.adhesive_offset_N
                                 : nr.force_N;
    const double limit = p.friction_coefficient * std::abs(reference);

    Vec3 force;
    const bool sliding = spring_magnitude > limit;
    if (sliding) {
      force = spring_force * (limit / spring_magnitude);
      spring = -force / stiffness;  // spring_magnitude > 0 implies stiffness > 0
    } else {
      force = spring_force - p.damping_factor * std::sqrt(stiffness * k.eff_mass_kg) * tangential_velocity;
    }

    out.force_on_i_N += force;
    // Contact point at -R_i n from i and +R_j n from j (pair.hpp); a wall (R_j = inf) takes no torque.
    const Vec3 n_cross_f = n.cross(force);
    const double lever_j = std::isfinite(k.radius_j_m) ? k.radius_j_m : 0.0;
    out.torque_on_i_Nm -= k.radius_i_m * n_cross_f;
    out.torque_on_j_Nm -= lever_j * n_cross_f;
    out.tangential_force_N = force.norm();
    out.sliding = sliding;
  }
};

}  // namespace rstdem::dem::contact::tangential
