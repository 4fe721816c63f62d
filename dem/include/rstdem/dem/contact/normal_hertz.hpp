#pragma once
// Hertz normal force with EDEM's restitution-based damping ("Hertz-Mindlin (no slip)", contact-models.md §3):
//   F_n = 4/3 E* sqrt(R*) delta^(3/2) + 2 sqrt(5/6) |beta| sqrt(S_n m*) d(delta)/dt,   S_n = 2 E* sqrt(R* delta).
// The total force is not clipped at zero: EDEM/LIGGGHTS (without limitForce) let the dashpot pull at the end
// of a fast separation; the restitution test (contact_hertz_test) measures e with exactly this force.
#include <algorithm>
#include <cmath>

#include "rstdem/dem/contact/lanes.hpp"
#include "rstdem/dem/contact/sub_model.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem::contact::normal {

struct Hertz {
  struct Params {
    double eff_youngs_modulus_Pa = 0.0;  ///< E*
    double damping_factor = 0.0;         ///< -2 sqrt(5/6) beta(e) >= 0
  };

  static Params make_params(const PairMaterial& pm) {
    return {pm.eff_youngs_modulus_Pa, restitution_damping_factor(pm.restitution)};
  }

  static NormalResponse compute(const Params& p, const PairKinematics& k, ContactHistory&) {
    const double overlap = std::max(k.overlap_m, 0.0);
    const double contact_radius = std::sqrt(k.eff_radius_m * overlap);
    const double stiffness = 2.0 * p.eff_youngs_modulus_Pa * contact_radius;  // S_n = dF/d(delta)
    const double elastic = (2.0 / 3.0) * stiffness * overlap;                // = 4/3 E* sqrt(R*) delta^1.5
    const double damping = p.damping_factor * std::sqrt(stiffness * k.eff_mass_kg) * k.overlap_rate_m_s;
    return {elastic + damping, stiffness, contact_radius, 0.0};
  }

  /// compute() for c.n contacts in SIMD lanes (lanes.hpp: same operations, same bits); no history.
  static constexpr unsigned lane_history = kLaneHistoryNone;
  static void compute_batch(const Params& p, const ContactLanes& lanes) {
    const ContactLanes c = lanes;  // a local copy: its pointers stay in registers (the stores cannot alias them)
    const double modulus2 = 2.0 * p.eff_youngs_modulus_Pa;
    const double damping_factor = p.damping_factor;  // in a local: the lane stores could alias p
#pragma omp simd
    for (std::int32_t b = 0; b < c.n; ++b) {
      const double overlap = lane_max(c.overlap[b], 0.0);
      const double contact_radius = std::sqrt(c.r_eff[b] * overlap);
      const double stiffness = modulus2 * contact_radius;
      const double elastic = (2.0 / 3.0) * stiffness * overlap;
      const double damping = damping_factor * std::sqrt(stiffness * c.m_eff[b]) * c.overlap_rate[b];
      c.normal_force[b] = elastic + damping;
      c.normal_stiffness[b] = stiffness;
      c.contact_radius[b] = contact_radius;
      c.adhesive_offset[b] = 0.0;
    }
  }

  static double interaction_range_m(const Params&, double, double) { return 0.0; }
  static constexpr bool touching_only = true;  ///< no force beyond touching (range 0): see declares_touching_only (sub_model.hpp)
};

}  // namespace rstdem::dem::contact::normal
