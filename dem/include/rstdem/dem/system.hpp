#pragma once
// The DEM engine's state: spheres in structure-of-arrays storage, walls, periodicity (box and sector), the
// half neighbour lists with per-contact history, and the non-template parts of a time step (integration,
// wrapping, neighbour rebuilds, checkpoints). The force loop is a template over the contact law
// (simulation.hpp), so each law combination gets its own inlined step loop.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "rstdem/dem/contact/pair.hpp"
#include "rstdem/dem/pair_batch.hpp"

namespace rstdem::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using contact::ContactHistory;

/// Per-particle degrees of freedom held at their stored value (the velocity is "prescribed"; contact forces
/// are still computed and reported, they just do not change the held components).
enum ParticleFlag : std::uint8_t {
  kHoldVx = 1, kHoldVy = 2, kHoldVz = 4, kHoldOmega = 8,
  kFrozen = kHoldVx | kHoldVy | kHoldVz | kHoldOmega,   ///< with zero velocity: does not move at all
  /// Moved by the caller between steps (a shear cell's bars, whose velocity a controller sets after reading the
  /// step's forces on them): the force loop gives it the step's second half kick but leaves the next step's half
  /// kick, drift and force reset to the next kick_drift(), which comes after Simulation::run's between-steps call
  /// (simulation.hpp). Meant with all dofs held.
  kDriven = 16,
};

/// The largest squared displacement since the last list build (the skin criterion) and, when
/// System::track_speed, the largest squared speed of the particles without kDriven after the second half kick.
struct KickMaxima {
  double displacement2_m2 = 0.0;
  double speed2_m2_s2 = 0.0;
  void merge(const KickMaxima& o) {
    displacement2_m2 = std::max(displacement2_m2, o.displacement2_m2);
    speed2_m2_s2 = std::max(speed2_m2_s2, o.speed2_m2_s2);
  }
};

/// What the engine needs of a particle material besides the contact law: density and whether rotation is
/// suppressed (angular velocity held at zero, a common proxy for non-spherical grains).
struct MaterialInertia {
  double density_kg_m3 = 0.0;
  bool rotation_locked = false;
};

/// Spheres, one array per attribute (positions, velocities, ... each contiguous). Indices change when the
/// engine re-sorts particles spatially; `id` is permanent (0, 1, 2, ... in insertion order).
struct Particles {
  std::vector<std::int64_t> id;
  std::vector<Vec3> position_m, velocity_m_s, angular_velocity_rad_s, force_N, torque_Nm;
  std::vector<double> radius_m, mass_kg, inv_mass_1_kg, inv_inertia_1_kgm2;
  std::vector<std::int32_t> material;
  std::vector<std::uint8_t> flags;
  std::size_t size() const { return id.size(); }
  void resize(std::size_t n);  ///< every array to n entries (new ones value-initialised)
  /// f(a's array, b's array) for each attribute in turn: the one list of the arrays for resizing and re-sorting.
  template <class A, class B, class F>
  static void zip_arrays(A& a, B& b, F&& f) {
    f(a.id, b.id), f(a.position_m, b.position_m), f(a.velocity_m_s, b.velocity_m_s);
    f(a.angular_velocity_rad_s, b.angular_velocity_rad_s), f(a.force_N, b.force_N), f(a.torque_Nm, b.torque_Nm);
    f(a.radius_m, b.radius_m), f(a.mass_kg, b.mass_kg), f(a.inv_mass_1_kg, b.inv_mass_1_kg);
    f(a.inv_inertia_1_kgm2, b.inv_inertia_1_kgm2), f(a.material, b.material), f(a.flags, b.flags);
  }
};

enum class WallShape : std::uint8_t {
  Plane = 0,            ///< infinite plane through `point_m` with unit `normal` pointing into the particle region
  CylinderInside = 1,   ///< particles inside a cylinder (outer wall of an annulus); axis through point_m along normal
  CylinderOutside = 2,  ///< particles outside a cylinder (inner wall of an annulus)
  Mesh = 3,             ///< rigid triangle mesh (boxes, bars; mesh.hpp), vertices in the body frame about point_m
};

/// One triangle of a mesh wall, vertices in the wall's body frame relative to `point_m` (two-sided).
struct Triangle {
  Vec3 a = Vec3::Zero(), b = Vec3::Zero(), c = Vec3::Zero();
};

/// A rigid wall. It translates with `velocity_m_s` (its geometry moves) and may spin with
/// `angular_velocity_rad_s` about the axis through `point_m`; the spin must leave the surface invariant
/// (plane: spin along the normal; cylinder: along its axis), so it only enters the surface velocity.
/// Mesh walls really rotate: world vertex = point_m + R(mesh_orientation) * body vertex, the orientation
/// accumulating angular_velocity_rad_s (any direction) every step; `normal` is then only the servo direction.
/// Servo (force control, planes and meshes): the wall moves along `normal` with speed
///   v_n = servo_gain_m_Ns * (servo_target_N - load_N),  load_N = -(force_N . normal) (compressive load >= 0),
/// clamped to +-servo_max_speed_m_s: too little load moves the wall into the particles.
struct Wall {
  WallShape shape = WallShape::Plane;
  Vec3 point_m = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  double radius_m = 0.0;
  std::int32_t material = 0;  ///< index into the particle-wall law table's wall axis
  Vec3 velocity_m_s = Vec3::Zero();
  Vec3 angular_velocity_rad_s = Vec3::Zero();
  bool servo = false;
  double servo_target_N = 0.0, servo_gain_m_Ns = 0.0, servo_max_speed_m_s = 0.0;
  // Results of the last force evaluation: force on the wall, torque on the wall about point_m.
  Vec3 force_N = Vec3::Zero();
  Vec3 torque_Nm = Vec3::Zero();
  // Mesh walls only (WallShape::Mesh): body-frame triangles and the accumulated rotation body -> world.
  std::vector<Triangle> mesh_triangles_m;
  Eigen::Quaterniond mesh_orientation = Eigen::Quaterniond::Identity();
  double load_N() const { return -force_N.dot(normal); }
};

/// Box periodicity in any of x/y/z over [lo, hi), and rotational (sector) periodicity about the z axis
/// through `axis_point_m` over the angles [sector_start_rad, sector_start_rad + sector_angle_rad).
/// A sector may be combined with z periodicity, not with x/y periodicity.
struct Periodicity {
  std::array<bool, 3> periodic{false, false, false};
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  bool sector = false;
  Vec3 axis_point_m = Vec3::Zero();
  double sector_start_rad = 0.0, sector_angle_rad = 0.0;
};

/// A periodic image: x' = rotation (x - centre) + centre + shift; velocities and spins are rotated.
struct ImageTransform {
  Mat3 rotation = Mat3::Identity();
  Vec3 centre = Vec3::Zero();
  Vec3 shift = Vec3::Zero();
  bool rotated = false;
  Vec3 apply(const Vec3& x) const { return rotated ? Vec3(rotation * (x - centre) + centre + shift) : Vec3(x + shift); }
};

struct EngineSettings {
  double dt_s = 1e-5;
  Vec3 gravity_m_s2 = Vec3(0, 0, -9.81);
  double skin_m = 0.0;                  ///< Verlet skin; lists are rebuilt when a particle moved more than skin/2
  int resort_every_rebuilds = 10;       ///< spatial (cell-order) re-sort of the particle arrays; 0 = never
  /// Non-periodic extent particles must stay in (a particle outside is an error, never dropped silently).
  Vec3 domain_lo = Vec3::Constant(-std::numeric_limits<double>::infinity());
  Vec3 domain_hi = Vec3::Constant(std::numeric_limits<double>::infinity());
};

/// Half neighbour list in CSR form: the candidates of particle i are k in [first[i], first[i+1]); each pair is
/// listed once, from the particle with the smaller id, so the contact's history always has the same orientation.
struct PairList {
  std::vector<std::int32_t> first;      ///< size N + 1
  std::vector<std::int32_t> j;
  std::vector<std::uint8_t> image;      ///< index into System::images(); 0 = no periodic image
  std::vector<std::uint8_t> touching;   ///< law was evaluated at the last step (history may be non-zero)
  std::vector<ContactHistory> history;
  // The transpose, for the threaded force loop (build_incoming after every change of the list): the pairs in
  // which particle p is j have the slots [in_first[p], in_first[p+1]) in ascending k (in_slot[k]: slot of
  // pair k); those whose i has a smaller index than p come before in_split[p]. Adding them in slot order
  // reproduces the serial loop's sums exactly. `generation` changes with every build.
  std::vector<std::int32_t> in_first, in_split, in_slot;
  /// [k]: the owner i of entry k (first[i] <= k < first[i + 1]), built with the transpose: the force loop's
  /// neighbour test runs over the entries in one flat loop (force_loop.hpp, pass 1).
  std::vector<std::int32_t> owner;
  std::uint64_t generation = 0;
  /// The threaded loop's work units of one entry (make_pair_chunks): a touching pair costs about 3.5 times a
  /// tested entry (passes 2 and 3 and the law against pass 1, callgrind).
  static constexpr std::int32_t entry_units(std::uint8_t touching) { return 2 + 7 * static_cast<std::int32_t>(touching); }
  /// [i]: the sum of entry_units over i's entries as the list was built, written by the rebuild's carry-over in
  /// parallel; valid when work_generation == generation (else make_pair_chunks counts them itself).
  std::vector<std::int32_t> entry_work;
  std::uint64_t work_generation = ~std::uint64_t{0};
  std::vector<std::int32_t> transpose_fill;  ///< scratch of build_incoming: [t * N + p], thread t's next slot for p
  std::size_t size() const { return j.size(); }
  /// The transpose and `owner`; with threads > 1 on contiguous owner ranges, each counting its entries per j and
  /// then placing them from its offset within each j (the slots of the lower ranges first): the serial result.
  void build_incoming(int threads = 1);
  bool incoming_valid() const {
    return !first.empty() && in_first.size() == first.size() && in_slot.size() == j.size() &&
           owner.size() == j.size();
  }
};

/// Start of thread t's part of n items when thread k takes the fraction share[k] (summing to 1); equal parts when
/// `share` does not have nt entries. Thread nt - 1 ends at n.
std::size_t thread_range_begin(std::size_t n, const std::vector<double>& share, std::size_t t, std::size_t nt);

/// Work shares for the next chunking from the last one: thread k did work[k] units in busy_ns[k], so its speed is
/// work[k] / busy_ns[k] and its share that speed over the sum. The cores of a VM or of a hybrid CPU differ in
/// speed (bench/history.md, "Unequal cores"): equal parts leave the fast one waiting at every barrier. Each share is
/// raised to at least 1 / (4 nt) before normalising, so one preempted interval cannot starve a thread. Leaves
/// `share` as it is when a thread has no work or no time measured.
void estimate_thread_shares(const std::vector<std::int64_t>& work, const std::vector<std::int64_t>& busy_ns,
                            std::vector<double>& share);

/// Per-pair / per-contact buffers of the threaded force loop (force_loop.hpp); not part of the state.
struct ForceScratch {
  /// [slot]: what a pair adds to its j (-force, +torque, j's frame), slots in PairList::in_slot order. Zero for
  /// pairs not in contact: zeroed when the list changes and when a contact ends.
  std::vector<Vec3> pair_force_N, pair_torque_Nm;
  std::uint64_t generation = ~std::uint64_t{0};     ///< PairList::generation the slots are valid for
  std::vector<Vec3> own_force_N, own_torque_Nm;     ///< [i]: sum over i's own half-list entries
  std::vector<Vec3> wall_force_N, wall_torque_Nm;   ///< [c]: reaction of wall contact c on its wall
  std::vector<std::uint8_t> wall_used;              ///< [c]: contact c was evaluated this step
  /// thread t: particles [pair_chunk[t], pair_chunk[t+1]) and their wall contacts [wall_chunk[t], wall_chunk[t+1]);
  /// after the barrier the mixed particles [mixed_chunk[t], mixed_chunk[t+1]) of mixed_particles (those of its pair chunk)
  std::vector<std::size_t> pair_chunk, wall_chunk, mixed_chunk;
  /// [p]: p receives force from a pair of another thread's chunk than p's own (mark_mixed). Only these
  /// particles go through the slots and the gather; every other particle is written by one thread only, in the
  /// serial loop's order, so it is written directly. Valid for (generation, mixed_threads).
  std::vector<std::uint8_t> mixed;
  std::vector<std::int32_t> mixed_particles;        ///< ascending indices of the mixed particles
  /// [p]: p is kicked after the barrier (kick_particles), not with its chunk's range (kick_range): mixed, or within
  /// kLateReach in index of a mixed particle, so that its position, velocity and spin share a cache line with one
  /// (24-byte Vec3s: a 64-byte line holds at most 3). The other threads' pair passes read those lines; kicked
  /// before the barrier, the lines went to the writing core and back while they still read them (mark_mixed).
  std::vector<std::uint8_t> late;
  std::vector<std::int32_t> late_particles;         ///< ascending indices of the late ones
  std::vector<std::size_t> late_chunk;              ///< thread t kicks late_particles [late_chunk[t], late_chunk[t+1])
  static constexpr std::size_t kLateReach = 2;
  int mixed_threads = 0;
  std::vector<PairBatch> batches;                   ///< [thread]: the pair loop's batch buffer (pair_batch.hpp)
  /// Diagnostics for benchmarks (threads > 1): [kBusyStride t + k] ns thread t spent in phase k (BusyPhase) of
  /// compute_forces: before the barrier its chunk's pair passes, the wall contacts and the half kick of the chunk's
  /// unmixed particles; its wait at the split barrier for the other threads' pair passes (kBusyBarrier: not busy);
  /// after it, its share of the mixed particles (gather, wall contacts, kick). The rest of
  /// `force_ns` is the fork and join, the wait at the join and serial work.
  /// kBusyStepEnd (threaded_steps, not busy either): its wait where the threads meet between two steps of one
  /// parallel region (thread 0: for the others' arrival; the others: for thread 0's release after its serial part).
  enum BusyPhase : std::size_t { kBusyPairs, kBusyWalls, kBusyKick, kBusyMixed, kBusyBarrier, kBusyStepEnd, kBusyPhases };
  /// Thread t's counters start at kBusyStride t: 128 bytes apart, so that no two threads write one cache line at
  /// every phase change (the vector is 16-byte aligned; that would have cost a line transfer per phase and thread).
  static constexpr std::size_t kBusyStride = 16;
  static_assert(kBusyPhases + 2 <= kBusyStride);
  std::vector<std::int64_t> thread_busy_ns;
  /// [t]: thread t's share of the pair work, of the integration and of the list build's candidate search, from
  /// the measured speeds (estimate_thread_shares). Decides who computes what, never the bits.
  std::vector<double> thread_share;
  /// When it has one entry per thread: used instead of the measured shares (tests: any split gives the same bits).
  std::vector<double> fixed_thread_share;
  std::vector<std::int64_t> chunk_work;        ///< [t]: the pair and wall work (make_pair_chunks' units) in t's chunk
  std::vector<std::int64_t> busy_at_chunking;  ///< [t]: t's pair and wall busy ns when the chunks were made
  std::int64_t force_ns = 0;  ///< wall-clock ns in compute_forces, threaded or not
};

/// Particle-wall candidates, sorted by particle index.
struct WallList {
  std::vector<std::int32_t> particle, wall;
  std::vector<std::uint8_t> touching;
  std::vector<ContactHistory> history;
  std::size_t size() const { return particle.size(); }
};

/// Per-contact output written by a recording force evaluation (same indexing as the lists).
struct ContactRecord {
  std::vector<Vec3> force_on_i_N;        ///< pairs: on the lower-id particle i (in i's frame)
  std::vector<double> normal_force_N, tangential_force_N, overlap_m;
  std::vector<Vec3> wall_force_on_particle_N;
  std::vector<double> wall_normal_force_N, wall_tangential_force_N, wall_overlap_m;
};

/// One flat contact for output (VTK, stress): i, j by index, forces on i, overlap (> 0 touching).
struct ContactView {
  std::int32_t i, j;
  std::uint8_t image;
  double normal_force_N, tangential_force_N, overlap_m;
  Vec3 force_on_i_N;
};

/// What the force evaluation does to each particle once its force is final (compute_forces, Simulation).
enum class AfterForces : std::uint8_t {
  kNothing,    ///< forces only (the initial state's)
  kKick,       ///< the step's second half kick (System::kick)
  kKickDrift,  ///< that, then the next step's half kick and drift (System::kick(true)): nothing looks in between
};

namespace detail {
struct CellGrid;  // the neighbour search's cell grid (dem/src/cell_grid.hpp)
}  // namespace detail

class System {
public:
  EngineSettings settings;
  Particles particles;
  std::vector<MaterialInertia> materials;
  std::vector<Wall> walls;
  Periodicity periodicity;
  PairList pairs;
  WallList wall_contacts;
  ContactRecord record;                 ///< filled when the last step was a recording step
  bool record_valid = false;
  double time_s = 0.0;
  std::int64_t step = 0;
  std::int64_t rebuild_count = 0;
  bool forces_valid = false;            ///< force/torque arrays hold the forces of the current state
  /// OpenMP threads of the force loop, integration and list build (set by Simulation::threads; not saved).
  /// Any count gives bit-identical results (docs/dem-engine.md, "Determinism and threads").
  int threads = 1;
  ForceScratch force_scratch;

  /// Adds a sphere; mass and inertia from the material's density. Returns its permanent id.
  std::int64_t add_particle(const Vec3& position_m, double radius_m, int material, const Vec3& velocity_m_s = Vec3::Zero(),
                            std::uint8_t flags = 0);
  int add_wall(const Wall& wall);
  void set_box_periodicity(std::array<bool, 3> periodic, const Vec3& lo, const Vec3& hi);
  void set_sector_periodicity(const Vec3& axis_point_m, double start_rad, double angle_rad);

  /// Largest interaction distance beyond contact (R_i + R_j + range), set by the law; needed before rebuilds.
  double max_interaction_range_m = 0.0;

  /// Index of a particle by id (valid after any re-sort).
  std::int32_t index_of(std::int64_t id) const { return id_to_index_[static_cast<std::size_t>(id)]; }
  const std::vector<ImageTransform>& images() const { return images_; }

  // ---- the parts of a step that do not depend on the law (Simulation calls them in order)
  /// v += dt/2 F/m, w += dt/2 T/I, x += dt v (held dofs excepted), then F = m g, T = 0 for the coming force
  /// evaluation (fused: one pass over the arrays); moves walls (servo from the last wall load).
  void kick_drift();
  bool needs_rebuild() const;
  void rebuild_neighbours();    ///< wrap, re-sort, cell binning, lists, history carried over by ids
  void clear_forces();          ///< F = m g, T = 0, wall forces 0 (kick_drift does this itself)
  /// The second half kick; with drift_ahead, each particle then also gets the next step's kick_drift (half kick,
  /// drift, F = m g, T = 0) at once, while its lines are in cache, and the next kick_drift() moves the walls only.
  void kick(bool drift_ahead = false);
  /// kick() of particles [i0, i1) only (with skip_late, of those not ForceScratch::late), or of the listed ones.
  /// Per particle, so any split gives kick()'s bits: the threaded force loop kicks each particle as soon as its
  /// force is final (compute_forces). With drift_ahead, returns the largest squared displacement since the last
  /// build among them (else 0); once every particle is done, drifted_ahead() takes the largest of all.
  /// The particles with kDriven wait for kick_drift() (see kDriven).
  KickMaxima kick_range(std::size_t i0, std::size_t i1, bool skip_late = false, bool drift_ahead = false);
  KickMaxima kick_particles(const std::int32_t* first, const std::int32_t* last, bool drift_ahead = false);
  void drifted_ahead(double max_displacement2_m2);
  void finish_step();           ///< time, step counters
  /// Finds the particles with kDriven again (after a change of flags; Simulation::run and every rebuild call it).
  void find_driven_particles();

  /// Measure the largest speed of the particles without kDriven at the end of every step (max_speed2_m2_s2): the
  /// shear cell's speed check, folded into the kick instead of another pass over the velocities.
  bool track_speed = false;
  /// With track_speed: the largest |v|^2 of the particles without kDriven after the last step's second half kick.
  double max_speed2_m2_s2 = 0.0;

  // ---- diagnostics
  double kinetic_energy_J() const;          ///< translational + rotational
  Vec3 linear_momentum_kg_m_s() const;
  Vec3 angular_momentum_kg_m2_s(const Vec3& about_point_m) const;   ///< orbital + spin
  double coordination_number() const;       ///< 2 * (pairs with overlap > 0) / N, from the last recording step
  std::vector<ContactView> contacts() const;  ///< from the last recording step, overlap > -range pairs only

  // ---- checkpoint: all particle, contact, wall and time state; restart is bit-identical (single thread)
  void save_checkpoint(const std::filesystem::path& path) const;   ///< atomic (h5::write_atomically)
  void load_checkpoint(const std::filesystem::path& path);
  void write_state(hid_t group) const;   ///< the same content into an open HDF5 file/group
  void read_state(hid_t group);

  std::int64_t rebuild_wall_time_ns = 0;  ///< diagnostics for benchmarks
  std::int64_t rebuild_parallel_ns = 0;   ///< the part of rebuild_wall_time_ns in parallel regions (threads > 1)
  std::int64_t drifted_ahead_steps = 0;   ///< steps whose force loop did the next step's kick and drift too

private:
  void update_images_();
  void mesh_drift_(std::size_t wall);
  void wrap_(std::vector<std::int8_t>& sector_turns);  ///< every particle; then the domain check (errors: throws)
  bool wrap_one_(std::size_t i, std::vector<std::int8_t>& sector_turns, std::string& error);
  bool in_domain_(std::size_t i, std::string& error) const;
  void apply_permutation_(const std::vector<std::int32_t>& new_to_old);
  // the steps of rebuild_neighbours (system.cpp), in their order
  void collect_pair_histories_(const std::vector<std::int8_t>& turns, int threads, std::size_t old_n);
  void collect_wall_histories_(const std::vector<std::int8_t>& turns);
  void sort_by_cells_(double reach);
  detail::CellGrid bin_entries_(double reach, int threads);
  void search_pairs_(const detail::CellGrid& g, double r_max, int threads);
  void carry_pair_histories_(bool resort, const std::vector<std::int8_t>& turns, std::size_t old_n, int threads);
  void find_wall_candidates_(int threads);
  void group_records_(const std::vector<std::int64_t>& owner, std::vector<std::int32_t>& start,
                      std::vector<std::int32_t>& idx) const;

  std::vector<ImageTransform> images_{ImageTransform{}};
  std::array<std::uint8_t, 81> image_code_{};  ///< [turn+1][sx+1][sy+1][sz+1] -> index into images_
  std::vector<std::int32_t> id_to_index_;
  std::vector<Vec3> position_at_build_m_;
  std::vector<Vec3> wall_point_at_build_m_;
  std::vector<Eigen::Quaterniond> wall_orientation_at_build_;  ///< mesh walls' rotation at the last build
  double max_displacement2_m2_ = std::numeric_limits<double>::infinity();
  bool particles_drifted_ = false;          ///< the last force loop did the particles' part of kick_drift
  std::vector<std::int32_t> driven_;        ///< indices of the particles with kDriven (find_driven_particles)
  double drifted_max_displacement2_m2_ = 0.0;  ///< and found this largest squared displacement
  // scratch for rebuilds (kept to avoid re-allocation)
  struct HistoryRecord {
    std::int64_t partner;  // id of j, or wall index
    ContactHistory history;
  };
  struct Scratch {
    std::vector<std::int32_t> cell_start;     ///< [c]: cell c's first binned entry (binned_*)
    std::vector<std::int32_t> particle_cell;  ///< [i]: the cell of particle i (its own entry)
    std::vector<std::int64_t> rec_owner, wrec_owner;
    std::vector<HistoryRecord> recs, wrecs;
    PairList pairs;
    WallList walls;
    struct GhostPart {  // one thread's periodic images (entries) and the bounds of its particles and images
      std::vector<Vec3> pos;
      std::vector<std::int32_t> owner, cell;
      std::vector<std::uint8_t> code;
      Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
    };
    std::vector<GhostPart> ghost_parts;
    std::vector<WallList> wall_parts;  ///< [t > 0]: thread t's part of the particle-wall candidates
    std::vector<std::int32_t> cell_fill;  ///< [t * cells + c]: thread t's next place in cell c (binning)
    /// [s]: the entries (the particles in index order, then the images of ghost_parts in thread order) in cell
    /// order (a stable counting sort: that order within a cell; cell c's are [cell_start[c], cell_start[c+1])), with
    /// their owner's id and radius, which the candidate search reads consecutively
    std::vector<Vec3> binned_pos;
    std::vector<std::int32_t> binned_owner;
    std::vector<std::int64_t> binned_id;
    std::vector<double> binned_radius;
    std::vector<std::uint8_t> binned_code;
    Particles resorted;  ///< the re-sort's second set of particle arrays (apply_permutation_ gathers into it and swaps)
  } scratch_;
  void prime_rebuild_scratch_();
  std::vector<std::int32_t> scratch_i_, scratch_j_;
};

/// Rotates the vector-valued fields of a contact history (the tangential spring, the rolling spring torque)
/// when the frame of the contact's reference particle is rotated by a sector wrap.
void rotate_history(ContactHistory& h, const Mat3& rotation);

}  // namespace rstdem::dem
