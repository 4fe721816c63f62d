#pragma once
// Shared helpers for the contact-law tests: a material like the thesis' (reduced G = 1e6 Pa) and the
// kinematics of two equal spheres pressed along z.
#include <cmath>

#include "rstdem/dem/contact/law.hpp"
#include "rstdem/dem/material.hpp"

namespace rstdem::dem::contact::test {

inline Material thesis_like_material() {
  Material m;
  m.density_kg_m3 = 1070.0;
  m.shear_modulus_Pa = 1.0e6;
  m.poisson_ratio = 0.28;
  m.restitution = 0.1;
  m.static_friction = 0.5;
  m.rolling_friction = 0.3;
  m.rolling_damping_ratio = 0.3;
  m.plasticity_ratio = 0.75;
  m.slope_exponent = 1.5;
  m.tensile_exponent = 7.7;
  m.surface_energy_J_m2 = 5.0;
  m.pull_off_force_N = -0.005;
  return m;
}

/// E* of two spheres of the same material, written out independently of material.cpp.
inline double eff_youngs(const Material& m) {
  return m.youngs_modulus_Pa() / (2.0 * (1.0 - m.poisson_ratio * m.poisson_ratio));
}

inline double sphere_mass(const Material& m, double radius) { return m.density_kg_m3 * 4.0 / 3.0 * M_PI * std::pow(radius, 3); }

/// Two equal spheres of radius R, j below i, normal +z, given overlap and approach rate.
inline PairKinematics equal_spheres(const Material& m, double radius, double overlap, double overlap_rate, double dt) {
  PairKinematics k;
  k.normal = Vec3::UnitZ();
  k.overlap_m = overlap;
  k.overlap_rate_m_s = overlap_rate;
  k.rel_velocity_m_s = Vec3(0, 0, -overlap_rate);
  k.radius_i_m = radius;
  k.radius_j_m = radius;
  k.eff_radius_m = radius / 2;
  k.eff_mass_kg = sphere_mass(m, radius) / 2;
  k.dt_s = dt;
  return k;
}

}  // namespace rstdem::dem::contact::test
