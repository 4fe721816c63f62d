#pragma once
// Simulation = System + a step loop instantiated for one contact law, chosen once per run (no virtual call
// per contact; one indirect call per step). Also the time series of wall loads and bulk quantities.
//
//   rstdem::dem::Simulation sim;
//   sim.system.materials = {{1070.0, false}};
//   sim.system.add_particle({0, 0, 0.01}, 1e-3, 0);
//   sim.system.add_wall({.shape = WallShape::Plane, .point_m = {0, 0, 0}, .normal = {0, 0, 1}});
//   sim.use_law(material, wall_material, contact_options);   // dispatch on [contact] normal/rolling model
//   sim.run(10000);
//   double torque_z = sim.system.walls[0].torque_Nm.z();
//   sim.system.save_checkpoint("state.h5");
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rstdem/dem/contact/law.hpp"
#include "rstdem/dem/force_loop.hpp"
#include "rstdem/dem/material.hpp"
#include "rstdem/dem/system.hpp"

namespace rstdem::dem {

/// Columns sampled every `every_n_steps` steps: time, kinetic energy, coordination number, and per wall the
/// force on it and the torque about its point (walls x 3 components, row-major per sample).
struct TimeSeries {
  std::int64_t every_n_steps = 0;  ///< 0 = off
  std::vector<std::int64_t> step;
  std::vector<double> time_s, kinetic_energy_J, coordination_number;
  std::vector<double> wall_force_N, wall_torque_Nm, wall_position_m;  ///< [sample][wall][3]
  std::size_t n_walls = 0;
  void sample(const System& s);
  void write(hid_t group) const;   ///< datasets under an open HDF5 group (file or group id)
  void read(hid_t group);
};

class Simulation {
public:
  System system;
  TimeSeries series;
  /// Steps on which per-contact forces are recorded (System::record, contacts(), stress); 0 = never.
  std::int64_t record_every_n_steps = 0;
  /// OpenMP threads for the force loop and the integration (>= 1; every count gives the same bits as 1, see
  /// docs/dem-engine.md, "Determinism and threads").
  int threads = 1;

  /// Any law with the ContactLaw interface (law.hpp), parameters per material pair.
  template <class Law>
  void set_law(LawTables<Law> tables, std::string name = "custom");

  /// The law from [contact] normal_model / rolling_model, one particle material and one wall material.
  void use_law(const Material& material, const WallMaterial& wall, const ContactOptions& options);

  /// System state plus the time series and recording settings; resume with load_checkpoint + run.
  void save_checkpoint(const std::filesystem::path& path) const;
  void load_checkpoint(const std::filesystem::path& path);

  void run(std::int64_t steps);
  /// `steps` steps with `between()` after each but the last, on one thread (with threads, the others wait at the
  /// step's end): a controller of driven particles and walls (the shear cell's bars and lid servo) without leaving
  /// the threads' region every step. When it is called, the particles without kDriven have already had the next
  /// step's half kick and drift (fused into the force loop, as within run(n)), so `between` may read and set only
  /// the walls (forces, torques, positions, velocities), the particles with kDriven (which wait for the next
  /// kick_drift) and system.max_speed2_m2_s2 (System::track_speed). Touching only those, it gives the same bits as
  /// run(1) and `between()` in turn.
  void run(std::int64_t steps, const std::function<void()>& between);
  /// Runs until `done(system)` (checked every `check_every` steps) or `max_steps`; returns the steps taken.
  std::int64_t run_until(const std::function<bool(const System&)>& done, std::int64_t max_steps, std::int64_t check_every = 1);

  /// Per-particle Love-Weber stress sigma_i = (1/V_i) sum_c l_ic (x) f_ic (l: centre to contact point,
  /// f: force on i), from the last recording step; 9 doubles per particle (row-major), compressive < 0 as in
  /// continuum mechanics' sign convention (tension positive).
  std::vector<double> particle_stress_Pa() const;
  /// Region average: sum over particles inside [lo, hi] of V_i sigma_i / region volume.
  Mat3 region_stress_Pa(const Vec3& lo, const Vec3& hi) const;

  std::string law_name() const { return stepper_ ? stepper_->name() : std::string(); }

private:
  struct Stepper {
    virtual ~Stepper() = default;
    virtual void forces(System& s, bool record, AfterForces after) const = 0;
    /// force_loop.hpp threaded_steps
    virtual void threaded_steps(System& s, std::int64_t steps, const std::function<void()>* between) const = 0;
    virtual double max_range(const System& s) const = 0;
    virtual std::string name() const = 0;
  };
  template <class Law>
  struct LawStepper final : Stepper {
    LawTables<Law> tables;
    std::string law;
    void forces(System& s, bool record, AfterForces after) const override {
      if (record) compute_forces<Law, true>(s, tables, after);
      else compute_forces<Law, false>(s, tables, after);
    }
    void threaded_steps(System& s, std::int64_t steps, const std::function<void()>* between) const override {
      dem::threaded_steps<Law>(s, tables, steps, between);
    }
    double max_range(const System& s) const override {
      double r_max = 0.0, range = 0.0;
      for (double r : s.particles.radius_m) r_max = std::max(r_max, r);
      for (const auto& p : tables.particle_pair) range = std::max(range, Law::interaction_range_m(p, r_max, r_max));
      return range;
    }
    std::string name() const override { return law; }
  };
  void prepare_();
  void one_step_(bool another_follows);  ///< another_follows: the caller steps again at once, looking at nothing
  /// `steps` steps; the last one is followed by another at once only if last_followed (see one_step_); `between`
  /// after each but the last (run(steps, between))
  void steps_(std::int64_t steps, bool last_followed, const std::function<void()>* between = nullptr);
  std::unique_ptr<Stepper> stepper_;
};

template <class Law>
void Simulation::set_law(LawTables<Law> tables, std::string name) {
  if (tables.particle_pair.size() != static_cast<std::size_t>(tables.n_materials * tables.n_materials) ||
      tables.particle_wall.size() != static_cast<std::size_t>(tables.n_materials * tables.n_wall_materials))
    throw std::invalid_argument("LawTables: table sizes do not match the material counts");
  auto s = std::make_unique<LawStepper<Law>>();
  s->tables = std::move(tables);
  s->law = std::move(name);
  stepper_ = std::move(s);
  system.forces_valid = false;
}

/// Law tables for two materials, as in the shear cell: material 0 the powder, material 1 the equipment (bars).
/// Powder-bar and bar-bar contacts use the particle-wall parameters (wall friction, no adhesion; thesis §4.2),
/// evaluated sphere-sphere.
template <class Law>
LawTables<Law> powder_and_equipment_tables(const Material& m, const WallMaterial& w, const ContactOptions& o) {
  LawTables<Law> t;
  t.n_materials = 2;
  t.n_wall_materials = 1;
  const auto pp = contact::make_particle_params<Law>(m, o);
  const auto pw = contact::make_wall_params<Law>(m, w, o);
  t.particle_pair = {pp, pw, pw, pw};
  t.particle_wall = {pw, pw};
  return t;
}

/// Engine-side properties of a contact-law material.
inline MaterialInertia inertia_of(const Material& m) { return {m.density_kg_m3, m.rotation_restricted}; }

}  // namespace rstdem::dem
