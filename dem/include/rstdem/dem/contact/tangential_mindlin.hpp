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

#include "rstdem/dem/contact/lanes.hpp"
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
    project_keeping_length(n, spring);  // in the current tangent plane, length kept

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

  /// apply() for c.n contacts in SIMD lanes (lanes.hpp): the same operations in the same order as apply() with
  /// Eigen's 3-vector reductions ((x + y) + z); the sliding branch becomes a per-lane select.
  static constexpr unsigned lane_history = kLaneHistorySpring;
  static void apply_batch(const Params& p, const ContactLanes& lanes) {
    // Luding's reference reads the offset; a load under a select is not if-converted, so two loop instances.
    // (The same for the recording steps' |F_t|: an invariant flag in the loop stops the vectoriser.)
    const bool luding = p.adhesive_reference_weight != 0.0;
    if (lanes.want_tangential_magnitude) luding ? apply_lanes<true, true>(p, lanes) : apply_lanes<false, true>(p, lanes);
    else luding ? apply_lanes<true, false>(p, lanes) : apply_lanes<false, false>(p, lanes);
  }

  template <bool kLuding, bool kMagnitude>
  static void apply_lanes(const Params& p, const ContactLanes& lanes) {
    const ContactLanes c = lanes;  // a local copy: its pointers stay in registers (the stores cannot alias them)
    const double stiffness_per_radius = p.stiffness_multiplier * 8.0 * p.eff_shear_modulus_Pa;
    const double dt = c.dt_s;
    // parameters in locals: the lane stores could alias p
    const double friction = p.friction_coefficient, damping_factor = p.damping_factor;
    const double reference_weight = p.adhesive_reference_weight;
#pragma omp simd
    for (std::int32_t b = 0; b < c.n; ++b) {
      const double nx = c.nx[b], ny = c.ny[b], nz = c.nz[b];
      double sx = c.spring_x[b], sy = c.spring_y[b], sz = c.spring_z[b];
      lane_project_keeping_length(nx, ny, nz, sx, sy, sz);

      const double vx = c.vx[b], vy = c.vy[b], vz = c.vz[b];
      const double v_n = vx * nx + vy * ny + vz * nz;
      const double tvx = vx - v_n * nx, tvy = vy - v_n * ny, tvz = vz - v_n * nz;
      sx = sx + tvx * dt, sy = sy + tvy * dt, sz = sz + tvz * dt;

      const double stiffness = stiffness_per_radius * c.contact_radius[b];
      const double sfx = -stiffness * sx, sfy = -stiffness * sy, sfz = -stiffness * sz;
      const double spring_magnitude = std::sqrt(sfx * sfx + sfy * sfy + sfz * sfz);
      double reference = c.normal_force[b];
      if constexpr (kLuding) reference = reference + reference_weight * c.adhesive_offset[b];
      const double limit = friction * std::abs(reference);

      const bool sliding = spring_magnitude > limit;
      const double slide_scale = limit / spring_magnitude;
      const double damping = damping_factor * std::sqrt(stiffness * c.m_eff[b]);
      c.scratch_a[b] = damping;  // an unconditional use: GCC would sink the m* load into the sticking arm and
                                 // then not if-convert the loop (the load "could trap")
      const double fx = lane_select(sliding, sfx * slide_scale, sfx - damping * tvx);
      const double fy = lane_select(sliding, sfy * slide_scale, sfy - damping * tvy);
      const double fz = lane_select(sliding, sfz * slide_scale, sfz - damping * tvz);
      c.spring_x[b] = lane_select(sliding, -fx / stiffness, sx);
      c.spring_y[b] = lane_select(sliding, -fy / stiffness, sy);
      c.spring_z[b] = lane_select(sliding, -fz / stiffness, sz);

      c.fx[b] = c.fx[b] + fx, c.fy[b] = c.fy[b] + fy, c.fz[b] = c.fz[b] + fz;
      const double cx = ny * fz - nz * fy, cy = nz * fx - nx * fz, cz = nx * fy - ny * fx;
      const double ri = c.ri[b], rj = c.rj[b];
      const double lever_j = lane_select(std::isfinite(rj), rj, 0.0);
      c.tix[b] = c.tix[b] - ri * cx, c.tiy[b] = c.tiy[b] - ri * cy, c.tiz[b] = c.tiz[b] - ri * cz;
      c.tjx[b] = c.tjx[b] - lever_j * cx, c.tjy[b] = c.tjy[b] - lever_j * cy, c.tjz[b] = c.tjz[b] - lever_j * cz;
      if constexpr (kMagnitude) c.tangential_force[b] = std::sqrt(fx * fx + fy * fy + fz * fz);
    }
  }
};

}  // namespace rstdem::dem::contact::tangential
