#pragma once
// The contact force loop, a template over the contact law: one instantiation per law combination, every law
// call inlined (no virtual call per contact). Particle-particle pairs come from the half list (each pair once,
// Newton's third law applied here); particle-wall pairs from the wall list.
#include <cmath>
#include <limits>
#include <vector>

#include "rstdem/dem/mesh.hpp"
#include "rstdem/dem/system.hpp"

namespace rstdem::dem {

/// Law parameters per material pair: particle_pair[a * n_materials + b], particle_wall[a * n_wall_materials + w].
template <class Law>
struct LawTables {
  using Params = typename Law::Params;
  int n_materials = 1;
  int n_wall_materials = 1;
  std::vector<Params> particle_pair;
  std::vector<Params> particle_wall;
};

// flatten: inline the whole law into the loop (GCC otherwise keeps e.g. the Mindlin update as a call per contact).
template <class Law, bool kRecord>
[[gnu::flatten]] void compute_forces(System& s, const LawTables<Law>& t) {
  using contact::PairForce;
  using contact::PairKinematics;
  Particles& P = s.particles;
  const std::size_t n = P.size();
  const Vec3* __restrict x = P.position_m.data();
  const Vec3* __restrict v = P.velocity_m_s.data();
  const Vec3* __restrict w = P.angular_velocity_rad_s.data();
  const double* __restrict rad = P.radius_m.data();
  const double* __restrict mass = P.mass_kg.data();
  const std::int32_t* __restrict mat = P.material.data();
  Vec3* __restrict f = P.force_N.data();
  Vec3* __restrict tq = P.torque_Nm.data();
  PairList& L = s.pairs;
  const std::int32_t* __restrict first = L.first.data();
  const std::int32_t* __restrict nj = L.j.data();
  const std::uint8_t* __restrict img = L.image.data();
  std::uint8_t* __restrict touching = L.touching.data();
  ContactHistory* __restrict hist = L.history.data();
  const ImageTransform* images = s.images().data();
  const int M = t.n_materials;
  const typename Law::Params* pp = t.particle_pair.data();
  const double dt = s.settings.dt_s;
  ContactRecord& rec = s.record;
  if constexpr (kRecord) {
    rec.force_on_i_N.assign(L.size(), Vec3::Zero());
    rec.normal_force_N.assign(L.size(), 0.0);
    rec.tangential_force_N.assign(L.size(), 0.0);
    rec.overlap_m.assign(L.size(), 0.0);
  }

  PairKinematics k;
  k.dt_s = dt;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t kb = first[i], ke = first[i + 1];
    if (kb == ke) continue;
    const Vec3 xi = x[i], vi = v[i], wi = w[i];
    const double ri = rad[i], mi = mass[i];
    const typename Law::Params* pp_i = pp + mat[i] * M;
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    for (std::int32_t kk = kb; kk < ke; ++kk) {
      const auto j = static_cast<std::size_t>(nj[kk]);
      const std::uint8_t code = img[kk];
      const ImageTransform& im = images[code];
      const Vec3 xj = code ? im.apply(x[j]) : x[j];
      const Vec3 d = xi - xj;
      const double r2 = d.squaredNorm();
      const double rj = rad[j];
      const typename Law::Params& prm = pp_i[mat[j]];
      const double cut = ri + rj + Law::interaction_range_m(prm, ri, rj);
      if (r2 >= cut * cut) {
        if (touching[kk]) {
          hist[kk] = ContactHistory{};
          touching[kk] = 0;
        }
        continue;
      }
      const double dist = std::sqrt(r2);
      if (!(dist > 0.0)) continue;  // coincident centres: no defined normal (cannot arise from a valid state)
      const Vec3 nrm = d * (1.0 / dist);
      Vec3 vj = v[j], wj = w[j];
      if (code && im.rotated) {
        vj = im.rotation * vj;
        wj = im.rotation * wj;
      }
      k.normal = nrm;
      k.overlap_m = ri + rj - dist;
      k.rel_velocity_m_s = vi - vj - (ri * wi + rj * wj).cross(nrm);
      k.overlap_rate_m_s = -k.rel_velocity_m_s.dot(nrm);
      k.rel_angular_velocity_rad_s = wi - wj;
      k.radius_i_m = ri;
      k.radius_j_m = rj;
      k.eff_radius_m = ri * rj / (ri + rj);
      const double mj = mass[j];
      k.eff_mass_kg = mi * mj / (mi + mj);
      touching[kk] = 1;
      const PairForce pf = Law::compute(prm, k, hist[kk]);
      fi += pf.force_on_i_N;
      ti += pf.torque_on_i_Nm;
      if (code && im.rotated) {
        f[j] -= im.rotation.transpose() * pf.force_on_i_N;
        tq[j] += im.rotation.transpose() * pf.torque_on_j_Nm;
      } else {
        f[j] -= pf.force_on_i_N;
        tq[j] += pf.torque_on_j_Nm;
      }
      if constexpr (kRecord) {
        rec.force_on_i_N[kk] = pf.force_on_i_N;
        rec.normal_force_N[kk] = pf.normal_force_N;
        rec.tangential_force_N[kk] = pf.tangential_force_N;
        rec.overlap_m[kk] = k.overlap_m;
      }
    }
    f[i] += fi;
    tq[i] += ti;
  }

  // Particle-wall contacts (the wall is body j with infinite radius and mass).
  WallList& WL = s.wall_contacts;
  if constexpr (kRecord) {
    rec.wall_force_on_particle_N.assign(WL.size(), Vec3::Zero());
    rec.wall_normal_force_N.assign(WL.size(), 0.0);
    rec.wall_tangential_force_N.assign(WL.size(), 0.0);
    rec.wall_overlap_m.assign(WL.size(), 0.0);
  }
  const int MW = t.n_wall_materials;
  for (std::size_t c = 0; c < WL.size(); ++c) {
    const auto i = static_cast<std::size_t>(WL.particle[c]);
    Wall& wall = s.walls[static_cast<std::size_t>(WL.wall[c])];
    const typename Law::Params& prm = t.particle_wall[static_cast<std::size_t>(mat[i] * MW + wall.material)];
    const double ri = rad[i];
    const Vec3 r = x[i] - wall.point_m;
    double dist;
    Vec3 nrm;
    if (wall.shape == WallShape::Plane) {
      dist = r.dot(wall.normal);
      nrm = wall.normal;
    } else if (wall.shape == WallShape::Mesh) {
      // One contact per (particle, mesh): the closest point over all triangles (mesh.hpp, out of line).
      if (!mesh_closest(wall, x[i], dist, nrm)) continue;
    } else {
      const Vec3 radial = r - r.dot(wall.normal) * wall.normal;
      const double rho = radial.norm();
      if (!(rho > 0.0)) continue;  // on the axis: only possible far from an inner wall's surface
      if (wall.shape == WallShape::CylinderInside) {
        dist = wall.radius_m - rho;
        nrm = -radial / rho;
      } else {
        dist = rho - wall.radius_m;
        nrm = radial / rho;
      }
    }
    const double range = Law::interaction_range_m(prm, ri, std::numeric_limits<double>::infinity());
    if (!(dist < ri + range)) {
      if (WL.touching[c]) {
        WL.history[c] = ContactHistory{};
        WL.touching[c] = 0;
      }
      continue;
    }
    const Vec3 contact_point = x[i] - ri * nrm;
    const Vec3 wall_velocity = wall.velocity_m_s + wall.angular_velocity_rad_s.cross(contact_point - wall.point_m);
    k.normal = nrm;
    k.overlap_m = ri - dist;
    k.rel_velocity_m_s = v[i] - ri * w[i].cross(nrm) - wall_velocity;
    k.overlap_rate_m_s = -k.rel_velocity_m_s.dot(nrm);
    k.rel_angular_velocity_rad_s = w[i];
    k.radius_i_m = ri;
    k.radius_j_m = std::numeric_limits<double>::infinity();
    k.eff_radius_m = ri;
    k.eff_mass_kg = mass[i];
    WL.touching[c] = 1;
    const PairForce pf = Law::compute(prm, k, WL.history[c]);
    f[i] += pf.force_on_i_N;
    tq[i] += pf.torque_on_i_Nm;
    // Reaction on the wall: the force at the contact point plus the pure couple (e.g. rolling resistance).
    const Vec3 couple = pf.torque_on_i_Nm - (-ri * nrm).cross(pf.force_on_i_N);
    wall.force_N -= pf.force_on_i_N;
    wall.torque_Nm += (contact_point - wall.point_m).cross(-pf.force_on_i_N) - couple;
    if constexpr (kRecord) {
      rec.wall_force_on_particle_N[c] = pf.force_on_i_N;
      rec.wall_normal_force_N[c] = pf.normal_force_N;
      rec.wall_tangential_force_N[c] = pf.tangential_force_N;
      rec.wall_overlap_m[c] = k.overlap_m;
    }
  }
  if constexpr (kRecord) s.record_valid = true;
}

}  // namespace rstdem::dem
