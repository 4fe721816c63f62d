#pragma once
// Composition of one contact law from a normal, a tangential and a rolling sub-model (template policies, so the
// engine's inner loop inlines everything: no virtual call). Usage by the engine:
//
//   using Law = contact::HertzMindlin;                       // or registry.hpp: dispatch on the config
//   const Law::Params pp = contact::make_particle_params<Law>(material, contact_options);   // once per run
//   const Law::Params pw = contact::make_wall_params<Law>(material, wall, contact_options);
//   ... per contact, while k.overlap_m > -Law::interaction_range_m(pp, Ri, Rj):
//   const PairForce f = Law::compute(pp, kinematics, history);   // history updated in place
//   ... once separated beyond the range: history = {};
//
// A sub-model that needs extra behaviour on top of another (e.g. a liquid bridge added to EEPA) is written as a
// new normal policy wrapping the existing one (normal::WithLiquidBridge<normal::Eepa>), so no inner loop changes.
#include "rstdem/dem/contact/normal_eepa.hpp"
#include "rstdem/dem/contact/normal_hertz.hpp"
#include "rstdem/dem/contact/lanes.hpp"
#include "rstdem/dem/contact/pair.hpp"
#include "rstdem/dem/contact/rolling_none.hpp"
#include "rstdem/dem/contact/rolling_type_c.hpp"
#include "rstdem/dem/contact/sub_model.hpp"
#include "rstdem/dem/contact/tangential_mindlin.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem::contact {

template <class Normal, class Tangential, class Rolling>
struct ContactLaw {
  static_assert(NormalSubModel<Normal>, "Normal must provide Params, make_params, compute, interaction_range_m");
  static_assert(SecondarySubModel<Tangential>, "Tangential must provide Params, make_params, apply");
  static_assert(SecondarySubModel<Rolling>, "Rolling must provide Params, make_params, apply");

  struct Params {
    typename Normal::Params normal;
    typename Tangential::Params tangential;
    typename Rolling::Params rolling;
  };

  /// Precompute the material-pair parameters of every sub-model (once per material pair, not per contact).
  static Params make_params(const PairMaterial& pm) {
    return {Normal::make_params(pm), Tangential::make_params(pm), Rolling::make_params(pm)};
  }

  /// Force of one contact; updates the history in place. Inlined: no virtual call.
  static inline PairForce compute(const Params& p, const PairKinematics& k, ContactHistory& h) {
    const NormalResponse normal = Normal::compute(p.normal, k, h);
    PairForce out;
    out.normal_force_N = normal.force_N;
    out.force_on_i_N = normal.force_N * k.normal;  // n points from j to i: repulsion pushes i along +n
    Tangential::apply(p.tangential, k, normal, h, out);
    Rolling::apply(p.rolling, k, normal, h, out);
    return out;
  }

  /// All three sub-models have a batch form (lanes.hpp): the engine evaluates touching pairs in SIMD lanes.
  static constexpr bool has_batch = requires(const Params& p, const ContactLanes& c) {
    Normal::compute_batch(p.normal, c);
    Tangential::apply_batch(p.tangential, c);
    Rolling::apply_batch(p.rolling, c);
  };

  static_assert(!has_batch || requires {
    Normal::lane_history;
    Tangential::lane_history;
    Rolling::lane_history;
  }, "a sub-model with a batch form declares the history lanes it uses (lane_history, lanes.hpp)");
  /// The history fields the batch forms read and write (LaneHistory): the engine gathers and stores back these.
  static constexpr unsigned lane_history = [] {
    if constexpr (has_batch) return Normal::lane_history | Tangential::lane_history | Rolling::lane_history;
    else return 0u;
  }();

  /// The normal model's batch form reads the aged pull-off (contact/ageing.hpp): the engine gathers that lane too.
  static constexpr bool lanes_read_aged_adhesion = requires { Normal::reads_aged_adhesion; };

  /// compute() for c.n contacts in lanes, same bits per lane (tests/dem/contact_lanes_test.cpp).
  static void compute_batch(const Params& p, const ContactLanes& lanes)
    requires has_batch
  {
    const ContactLanes c = lanes;  // a local copy: its pointers stay in registers (the stores cannot alias them)
    Normal::compute_batch(p.normal, c);
#pragma omp simd
    for (std::int32_t b = 0; b < c.n; ++b) {
      c.fx[b] = c.normal_force[b] * c.nx[b], c.fy[b] = c.normal_force[b] * c.ny[b], c.fz[b] = c.normal_force[b] * c.nz[b];
      c.tix[b] = 0.0, c.tiy[b] = 0.0, c.tiz[b] = 0.0, c.tjx[b] = 0.0, c.tjy[b] = 0.0, c.tjz[b] = 0.0;
      c.tangential_force[b] = 0.0;
    }
    Tangential::apply_batch(p.tangential, c);
    Rolling::apply_batch(p.rolling, c);
  }

  static constexpr bool touching_only = declares_touching_only<Normal>();  ///< sub_model.hpp

  /// Interaction range beyond touching (0 for the core laws; > 0 for e.g. liquid bridges): the engine calls
  /// compute while overlap_m > -range and resets the history to {} once the pair separates beyond it.
  static double interaction_range_m(const Params& p, double radius_i_m, double radius_j_m) {
    return Normal::interaction_range_m(p.normal, radius_i_m, radius_j_m);
  }
};

using HertzMindlin = ContactLaw<normal::Hertz, tangential::Mindlin, rolling::None>;
using EepaMindlin = ContactLaw<normal::Eepa, tangential::Mindlin, rolling::None>;
using EepaMindlinTypeC = ContactLaw<normal::Eepa, tangential::Mindlin, rolling::TypeC>;
using HertzMindlinTypeC = ContactLaw<normal::Hertz, tangential::Mindlin, rolling::TypeC>;

/// Parameters of a particle-particle contact of `material` (model scale, i.e. after coarse_grain()).
template <class Law>
typename Law::Params make_particle_params(const Material& material, const ContactOptions& options) {
  return Law::make_params(particle_pair(material, options));
}

/// Parameters of a particle-wall contact: wall friction/restitution/moduli, no adhesion, lambda_p = 0.
/// Use a Hertz law for walls (thesis: Hertz-Mindlin); an EEPA law given these parameters is elastic without adhesion.
template <class Law>
typename Law::Params make_wall_params(const Material& material, const WallMaterial& wall, const ContactOptions& options) {
  return Law::make_params(particle_wall_pair(material, wall, options));
}

}  // namespace rstdem::dem::contact
