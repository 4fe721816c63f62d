#include "rstdem/dem/shear_box.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <random>
#include <stdexcept>

#include "rstdem/dem/generate.hpp"

namespace rstdem::dem {

namespace {
constexpr double kDiameter = 0.002, kSpacing = 0.0022, kBox = 0.0396, kJitter = 0.00009;

struct CaseMaterials {
  Material material;
  WallMaterial wall;
  ContactOptions options;
};

CaseMaterials case_materials(const std::string& contact) {
  CaseMaterials c;
  Material& m = c.material;
  m.density_kg_m3 = 1070.0;
  m.shear_modulus_Pa = 1.0e6;  // E = 2 G (1 + nu) = 2.56e6 Pa
  m.poisson_ratio = 0.28;
  m.restitution = 0.1;
  m.static_friction = 0.5;
  // The floor is atom type 1 in LIGGGHTS: the same material as the particles.
  c.wall.static_friction = 0.5;
  c.wall.restitution = 0.1;
  c.wall.shear_modulus_Pa = 1.0e6;
  c.wall.poisson_ratio = 0.28;
  if (contact == "hertz") {
    c.options.normal_model = NormalModel::hertz;
  } else if (contact == "eepa_type_c") {  // liggghts-shear-eepa.in
    c.options.normal_model = NormalModel::eepa;
    c.options.rolling_model = RollingModel::type_c;
    m.restitution = 0.9;
    c.wall.restitution = 0.9;
    m.plasticity_ratio = 0.75;  // k2/k1 = 4
    m.slope_exponent = 1.5;
    m.tensile_exponent = 7.7;
    m.surface_energy_J_m2 = 5.0;
    m.pull_off_force_N = -0.005;
    m.rolling_friction = 0.3;
    m.rolling_damping_ratio = 0.3;
    c.wall.rolling_friction = 0.3;
  } else {
    throw std::invalid_argument("shear box: --contact must be hertz or eepa_type_c, not '" + contact + "'");
  }
  return c;
}
}  // namespace

void build_shear_box(Simulation& sim, const ShearBoxOptions& o) {
  const CaseMaterials cm = case_materials(o.contact);
  System& s = sim.system;
  s.settings.dt_s = 1e-5;
  s.settings.gravity_m_s2 = Vec3(0, 0, -9.81);
  s.settings.skin_m = 0.0004;
  s.settings.domain_lo = Vec3(-1, -1, -0.5 * kDiameter);  // below the floor by more than a radius: lost
  s.settings.domain_hi = Vec3(1, 1, 0.08);                 // the LIGGGHTS box top
  s.materials = {inertia_of(cm.material)};
  s.set_box_periodicity({true, true, false}, Vec3(0, 0, 0), Vec3(kBox, kBox, 0.08));
  PortableRng rng(o.seed);
  for (int k = 1; k <= 31; ++k)
    for (int j = 0; j < 18; ++j)
      for (int i = 0; i < 18; ++i) {
        Vec3 x(i * kSpacing, j * kSpacing, k * kSpacing);
        for (int a = 0; a < 3; ++a) x[a] += kJitter * (2.0 * rng.uniform() - 1.0);
        for (int a = 0; a < 2; ++a) x[a] -= kBox * std::floor(x[a] / kBox);  // jitter may leave [0, L)
        s.add_particle(x, 0.5 * kDiameter, 0);
      }
  Wall floor;
  floor.shape = WallShape::Plane;
  floor.point_m = Vec3::Zero();
  floor.normal = Vec3::UnitZ();
  s.add_wall(floor);
  sim.use_law(cm.material, cm.wall, cm.options);
}

void start_shear(Simulation& sim, double top_speed_m_s) {
  Particles& p = sim.system.particles;
  double z_max = -std::numeric_limits<double>::infinity();
  for (const Vec3& x : p.position_m) z_max = std::max(z_max, x.z());
  const double z_cut = z_max - 2.0 * kDiameter;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.position_m[i].z() < 2.0 * kDiameter) {
      p.flags[i] = kFrozen;
      p.velocity_m_s[i].setZero();
      p.angular_velocity_rad_s[i].setZero();
    } else if (p.position_m[i].z() > z_cut) {
      p.flags[i] |= kHoldVx | kHoldVy;
      p.velocity_m_s[i].x() = top_speed_m_s;
      p.velocity_m_s[i].y() = 0.0;
    }
  }
}

namespace {
ShearBoxPhase timed(Simulation& sim, std::int64_t steps) {
  ShearBoxPhase ph;
  const std::int64_t r0 = sim.system.rebuild_count, t0 = sim.system.rebuild_wall_time_ns;
  const std::int64_t rp0 = sim.system.rebuild_parallel_ns, f0 = sim.system.force_scratch.force_ns;
  const std::vector<std::int64_t> busy0 = sim.system.force_scratch.thread_busy_ns;
  const std::clock_t cpu0 = std::clock();
  const auto start = std::chrono::steady_clock::now();
  sim.run(steps);
  ph.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ph.cpu_time_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  ph.particle_steps_per_s = static_cast<double>(sim.system.particles.size()) * static_cast<double>(steps) / ph.wall_time_s;
  ph.rebuilds = sim.system.rebuild_count - r0;
  ph.rebuild_time_s = 1e-9 * static_cast<double>(sim.system.rebuild_wall_time_ns - t0);
  ph.mean_neighbours = static_cast<double>(sim.system.pairs.size()) / static_cast<double>(sim.system.particles.size());
  ph.coordination_number = sim.system.coordination_number();
  if (sim.threads > 1) {
    const double n = static_cast<double>(sim.system.particles.size());
    ph.mixed_fraction = static_cast<double>(sim.system.force_scratch.mixed_particles.size()) / n;
    ph.late_fraction = static_cast<double>(sim.system.force_scratch.late_particles.size()) / n;
  }
  ph.kinetic_energy_J = sim.system.kinetic_energy_J();
  ph.force_time_s = 1e-9 * static_cast<double>(sim.system.force_scratch.force_ns - f0);
  ph.rebuild_parallel_time_s = 1e-9 * static_cast<double>(sim.system.rebuild_parallel_ns - rp0);
  const std::vector<std::int64_t>& busy = sim.system.force_scratch.thread_busy_ns;
  for (std::size_t k = 0; k < busy.size(); ++k)
    ph.thread_busy_s.push_back(1e-9 * static_cast<double>(busy[k] - (k < busy0.size() ? busy0[k] : 0)));
  return ph;
}
}  // namespace

ShearBoxResult run_shear_box(const ShearBoxOptions& o) {
  Simulation sim;
  sim.threads = o.threads;
  build_shear_box(sim, o);
  ShearBoxResult r;
  r.particles_start = sim.system.particles.size();
  if (!o.load_settled_path.empty()) {
    sim.load_checkpoint(o.load_settled_path);
  } else {
    r.settle = timed(sim, o.settle_steps);
    if (!o.save_settled_path.empty()) sim.save_checkpoint(o.save_settled_path);
  }
  for (const Vec3& x : sim.system.particles.position_m) r.bed_top_m = std::max(r.bed_top_m, x.z());
  start_shear(sim);
  r.shear = timed(sim, o.shear_steps);
  r.particles_end = sim.system.particles.size();
  return r;
}

}  // namespace rstdem::dem
