#pragma once
// The interface every contact sub-model implements (LAMMPS `pair granular` style: normal, tangential, rolling).
//
// A sub-model is a struct with a nested `Params` (material-pair quantities precomputed once, see material.hpp)
// and static functions; ContactLaw<Normal, Tangential, Rolling> (law.hpp) calls them in that order. The normal
// model runs first and reports, besides its force, the per-contact quantities the others need (stiffness,
// contact radius, adhesive offset), so no sub-model reaches into another's parameters or history fields.
#include <cmath>
#include <concepts>

#include "rstdem/dem/contact/pair.hpp"

namespace rstdem::dem {
struct PairMaterial;  // material.hpp: mixed properties of one material pair
}

namespace rstdem::dem::contact {

/// What the normal sub-model hands to the tangential and rolling sub-models for one contact and step.
struct NormalResponse {
  double force_N = 0.0;              ///< total signed normal force incl. damping and adhesion, > 0 repulsive
  double stiffness_N_m = 0.0;        ///< S_n = dF/d(delta) of the elastic loading curve (2 E* sqrt(R* delta) for n = 1.5)
  double contact_radius_m = 0.0;     ///< a = sqrt(R* delta): Mindlin S_t = 8 G* a
  double adhesive_offset_N = 0.0;    ///< >= 0: |F_n + offset| is Luding's friction reference (0 without adhesion;
                                     ///< NaN from EEPA when the material does not use that reference: not computed)
};

/// EDEM Hertz-Mindlin damping (Tsuji et al. 1992): F_d = -2 sqrt(5/6) beta sqrt(S m*) v, beta = ln e / sqrt(ln^2 e + pi^2).
/// Returns the positive factor -2 sqrt(5/6) beta (0 for e = 1), so that F_d = factor * sqrt(S m*) * (approach rate).
inline double restitution_damping_factor(double restitution) {
  const double log_e = std::log(restitution);
  return -2.0 * std::sqrt(5.0 / 6.0) * log_e / std::sqrt(log_e * log_e + M_PI * M_PI);
}

/// A history vector (Mindlin spring, type C spring torque) kept in the current tangent plane with its length: the
/// normal part projected out, then the stored length restored (0 if nothing is left), so that a turning normal
/// neither creates nor destroys stored energy (LAMMPS granular "rotate history"). One-contact form;
/// lane_project_keeping_length (lanes.hpp) is the same operations on components.
template <class V>
inline void project_keeping_length(const Vec3& n, V&& v) {
  const double stored_length = v.norm();
  v -= v.dot(n) * n;
  const double projected_length = v.norm();
  v *= projected_length > 0.0 ? stored_length / projected_length : 0.0;
}

template <class M>
concept NormalSubModel = requires(const typename M::Params& p, const PairKinematics& k, ContactHistory& h,
                                  const PairMaterial& pm) {
  { M::compute(p, k, h) } -> std::same_as<NormalResponse>;
  { M::interaction_range_m(p, 1.0, 1.0) } -> std::convertible_to<double>;
  { M::make_params(pm) } -> std::same_as<typename M::Params>;
};

/// Tangential and rolling sub-models add their force/torque to `out` (which already holds the normal force).
template <class M>
concept SecondarySubModel = requires(const typename M::Params& p, const PairKinematics& k, const NormalResponse& n,
                                     ContactHistory& h, PairForce& out, const PairMaterial& pm) {
  { M::apply(p, k, n, h, out) } -> std::same_as<void>;
  { M::make_params(pm) } -> std::same_as<typename M::Params>;
};

/// Whether a normal model declares that it acts only while touching (interaction range 0): the engine's neighbour
/// test is then r < R_i + R_j without the material table (force_loop.hpp, pass 1). Not declared: false, and the
/// engine asks the model for its range per pair.
template <class M>
constexpr bool declares_touching_only() {
  if constexpr (requires { M::touching_only; }) return bool(M::touching_only);
  else return false;
}

}  // namespace rstdem::dem::contact
