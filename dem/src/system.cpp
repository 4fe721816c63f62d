// Non-template parts of the DEM step: integration, wrapping, neighbour rebuilds with history carry-over.
#include "rstdem/dem/system.hpp"
#include "rstdem/dem/prefetch.hpp"
#include "cell_grid.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "rstdem/dem/mesh.hpp"

namespace rstdem::dem {

namespace {
constexpr std::size_t kParallelIntegrationMin = 4096;  // particles

Mat3 rotation_about_z(double angle_rad) {
  Mat3 r = Mat3::Identity();
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  r(0, 0) = c; r(0, 1) = -s; r(1, 0) = s; r(1, 1) = c;
  return r;
}
}  // namespace

void rotate_history(ContactHistory& h, const Mat3& rotation) {
  for (double* v : {h.tangential_spring_m, h.rolling_torque_Nm}) {
    const Vec3 r = rotation * Vec3(v[0], v[1], v[2]);
    v[0] = r.x(); v[1] = r.y(); v[2] = r.z();
  }
}

std::int64_t System::add_particle(const Vec3& x, double radius_m, int material, const Vec3& v, std::uint8_t flags) {
  if (material < 0 || material >= static_cast<int>(materials.size()))
    throw std::invalid_argument("add_particle: material index " + std::to_string(material) + " has no MaterialInertia");
  if (!(radius_m > 0.0) || !x.allFinite()) throw std::invalid_argument("add_particle: radius must be > 0, position finite");
  const MaterialInertia& m = materials[static_cast<std::size_t>(material)];
  if (!(m.density_kg_m3 > 0.0)) throw std::invalid_argument("add_particle: material density must be > 0");
  if (m.rotation_locked) flags |= kHoldOmega;
  const double mass = m.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
  Particles& p = particles;
  const auto id = static_cast<std::int64_t>(p.size());
  p.id.push_back(id);
  p.position_m.push_back(x);
  p.velocity_m_s.push_back(v);
  p.angular_velocity_rad_s.push_back(Vec3::Zero());
  p.force_N.push_back(Vec3::Zero());
  p.torque_Nm.push_back(Vec3::Zero());
  p.radius_m.push_back(radius_m);
  p.mass_kg.push_back(mass);
  p.inv_mass_1_kg.push_back(1.0 / mass);
  p.inv_inertia_1_kgm2.push_back(1.0 / (0.4 * mass * radius_m * radius_m));
  p.material.push_back(material);
  p.flags.push_back(flags);
  id_to_index_.push_back(static_cast<std::int32_t>(p.size() - 1));
  position_at_build_m_.push_back(x);
  max_displacement2_m2_ = std::numeric_limits<double>::infinity();  // lists are stale
  forces_valid = false;
  return id;
}

int System::add_wall(const Wall& wall) {
  Wall w = wall;
  if (w.normal.norm() == 0.0) throw std::invalid_argument("add_wall: zero normal/axis");
  w.normal.normalize();
  if (w.shape == WallShape::Mesh) {
    // A mesh really rotates (orientation accumulated in kick_drift), so any spin axis is allowed.
    if (w.mesh_triangles_m.empty()) throw std::invalid_argument("add_wall: mesh wall without triangles");
    for (const Triangle& t : w.mesh_triangles_m)
      if (!(t.b - t.a).cross(t.c - t.a).allFinite() || (t.b - t.a).cross(t.c - t.a).norm() == 0.0)
        throw std::invalid_argument("add_wall: degenerate or non-finite mesh triangle");
    w.mesh_orientation.normalize();
  } else {
    if (w.shape != WallShape::Plane && !(w.radius_m > 0.0)) throw std::invalid_argument("add_wall: cylinder radius must be > 0");
    if (w.angular_velocity_rad_s.cross(w.normal).norm() > 1e-12 * (1.0 + w.angular_velocity_rad_s.norm()))
      throw std::invalid_argument("add_wall: spin must be along the plane normal / cylinder axis (surface-invariant)");
  }
  walls.push_back(w);
  wall_point_at_build_m_.push_back(w.point_m);
  wall_orientation_at_build_.push_back(w.mesh_orientation);
  max_displacement2_m2_ = std::numeric_limits<double>::infinity();
  forces_valid = false;
  return static_cast<int>(walls.size()) - 1;
}

void System::set_box_periodicity(std::array<bool, 3> periodic, const Vec3& lo, const Vec3& hi) {
  for (int d = 0; d < 3; ++d)
    if (periodic[d] && !(hi[d] > lo[d])) throw std::invalid_argument("set_box_periodicity: hi must exceed lo");
  if (periodicity.sector && (periodic[0] || periodic[1]))
    throw std::invalid_argument("box periodicity in x/y cannot be combined with sector periodicity");
  periodicity.periodic = periodic;
  periodicity.lo = lo;
  periodicity.hi = hi;
  update_images_();
  max_displacement2_m2_ = std::numeric_limits<double>::infinity();
}

void System::set_sector_periodicity(const Vec3& axis_point_m, double start_rad, double angle_rad) {
  if (!(angle_rad > 0.0 && angle_rad <= std::numbers::pi + 1e-12))
    throw std::invalid_argument("set_sector_periodicity: sector angle must be in (0, pi]");
  if (periodicity.periodic[0] || periodicity.periodic[1])
    throw std::invalid_argument("sector periodicity cannot be combined with x/y box periodicity");
  periodicity.sector = true;
  periodicity.axis_point_m = axis_point_m;
  periodicity.sector_start_rad = start_rad;
  periodicity.sector_angle_rad = angle_rad;
  update_images_();
  max_displacement2_m2_ = std::numeric_limits<double>::infinity();
}

namespace {
int image_code_search(const Periodicity& P, int t, int sx, int sy, int sz);
}

// Image table: index 0 is the identity; the others combine a sector turn (-1, 0, +1) with box shifts.
void System::update_images_() {
  images_.assign(1, ImageTransform{});
  const Periodicity& P = periodicity;
  const int turns_lo = P.sector ? -1 : 0, turns_hi = P.sector ? 1 : 0;
  for (int t = turns_lo; t <= turns_hi; ++t)
    for (int sx = -1; sx <= 1; ++sx)
      for (int sy = -1; sy <= 1; ++sy)
        for (int sz = -1; sz <= 1; ++sz) {
          if ((sx && !P.periodic[0]) || (sy && !P.periodic[1]) || (sz && !P.periodic[2])) continue;
          if (!t && !sx && !sy && !sz) continue;
          ImageTransform im;
          const Vec3 L = P.hi - P.lo;
          im.shift = Vec3(sx * L.x(), sy * L.y(), sz * L.z());
          if (t) {
            im.rotated = true;
            im.rotation = rotation_about_z(t * P.sector_angle_rad);
            im.centre = P.axis_point_m;
          }
          images_.push_back(im);
        }
  if (images_.size() > 255) throw std::logic_error("too many periodic images");
  image_code_.fill(0);
  for (int t = turns_lo; t <= turns_hi; ++t)
    for (int sx = -1; sx <= 1; ++sx)
      for (int sy = -1; sy <= 1; ++sy)
        for (int sz = -1; sz <= 1; ++sz) {
          if ((sx && !P.periodic[0]) || (sy && !P.periodic[1]) || (sz && !P.periodic[2])) continue;
          image_code_[static_cast<std::size_t>(((t + 1) * 3 + sx + 1) * 9 + (sy + 1) * 3 + sz + 1)] =
              static_cast<std::uint8_t>(image_code_search(P, t, sx, sy, sz));
        }
}

namespace {
// Code of the image with sector turn t and shifts s (must match update_images_'s enumeration).
int image_code_search(const Periodicity& P, int t, int sx, int sy, int sz) {
  if (!t && !sx && !sy && !sz) return 0;
  int code = 1;
  const int turns_lo = P.sector ? -1 : 0, turns_hi = P.sector ? 1 : 0;
  for (int tt = turns_lo; tt <= turns_hi; ++tt)
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c) {
          if ((a && !P.periodic[0]) || (b && !P.periodic[1]) || (c && !P.periodic[2])) continue;
          if (!tt && !a && !b && !c) continue;
          if (tt == t && a == sx && b == sy && c == sz) return code;
          ++code;
        }
  throw std::logic_error("image_code: no such image");
}
}  // namespace

namespace {
// The middle step of a counting sort split by threads (each counts the items of one contiguous range, the ranges
// in thread order): fill[t * bins + b], thread t's count of bin b, becomes the place of its first item in bin b,
// and start[b] the bin's first place (start[bins]: the total). Bins ascending and, within a bin, the threads
// ascending: the places of the serial stable sort.
void counts_to_places(std::int32_t* fill, std::size_t bins, std::size_t threads, std::int32_t* start) {
  std::int32_t next = 0;
  for (std::size_t b = 0; b < bins; ++b) {
    start[b] = next;
    for (std::size_t t = 0; t < threads; ++t) {
      std::int32_t& f = fill[t * bins + b];
      const std::int32_t count = f;
      f = next;
      next += count;
    }
  }
  start[bins] = next;
}
}  // namespace

// Counting sort of the pair indices by j: ascending k within each j, so ascending owner index i; and each entry's
// owner. Threads: owner range t (about equal entries) counts its entries per j into transpose_fill[t], the
// prefix over p and t turns the counts into each range's first slot within p (ranges in order), and each range then
// places its entries from there: the slots, in_split and owner of the serial sort (ThreadChunks,
// ThreadedTransposeGivesTheSerialSlots). It was a serial 0.2 ms of every rebuild of the 10 044-particle bench.
void PairList::build_incoming(int threads) {
  const std::size_t n = first.empty() ? 0 : first.size() - 1;
  in_first.assign(n + 1, 0);
  in_split.assign(n, 0);
  in_slot.resize(j.size());
  owner.resize(j.size());
  static std::atomic<std::uint64_t> builds{0};  // unique over all lists (the rebuild swaps two of them)
  generation = ++builds;
  if (n == 0) return;
  const int T = std::max(1, threads);
  transpose_fill.assign(static_cast<std::size_t>(T) * n, 0);
#pragma omp parallel num_threads(T) if (T > 1)
  {
    // Owner range t of the threads the runtime started: from the first owner whose entries start at or after t/nt
    // of the list.
    const auto t = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
    auto range_begin = [&](std::size_t r) -> std::size_t {
      if (r == 0) return 0;
      if (r >= nt) return n;
      const auto target = static_cast<std::int32_t>(j.size() * r / nt);
      return static_cast<std::size_t>(std::lower_bound(first.begin(), first.end() - 1, target) - first.begin());
    };
    const std::size_t i0 = range_begin(t), i1 = range_begin(t + 1);
    std::int32_t* __restrict fill = transpose_fill.data() + t * n;
    for (std::int32_t k = first[i0]; k < first[i1]; ++k) ++fill[static_cast<std::size_t>(j[static_cast<std::size_t>(k)])];
#pragma omp barrier
#pragma omp single
    counts_to_places(transpose_fill.data(), n, nt, in_first.data());  // and its implicit barrier
    for (std::size_t i = i0; i < i1; ++i) {
      in_split[i] = fill[i];  // all pairs of owners < i are placed
      for (std::int32_t k = first[i]; k < first[i + 1]; ++k) {
        in_slot[static_cast<std::size_t>(k)] = fill[static_cast<std::size_t>(j[static_cast<std::size_t>(k)])]++;
        owner[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(i);
      }
    }
  }  // omp parallel
}

std::size_t thread_range_begin(std::size_t n, const std::vector<double>& share, std::size_t t, std::size_t nt) {
  if (t >= nt) return n;
  if (share.size() != nt) return n * t / nt;
  double before = 0.0;
  for (std::size_t k = 0; k < t; ++k) before += share[k];
  return std::min(n, static_cast<std::size_t>(std::llround(before * static_cast<double>(n))));
}

namespace {
// The calling OpenMP thread's part [first, second) of n items (thread_range_begin).
std::pair<std::size_t, std::size_t> this_thread_range(std::size_t n, const std::vector<double>& share) {
  const auto tid = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
  return {thread_range_begin(n, share, tid, nt), thread_range_begin(n, share, tid + 1, nt)};
}
// The calling thread's particles in the integration and the rebuild: those of its pair chunk (their forces and
// contacts were last written on its core, except after a re-sort; a split by particle count moved 4 % of the
// particles' cache lines between the cores every step), else by shares.
std::pair<std::size_t, std::size_t> this_thread_particles(const ForceScratch& fs, std::size_t n) {
  const auto tid = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
  if (fs.pair_chunk.size() == nt + 1 && fs.pair_chunk.back() == n) return {fs.pair_chunk[tid], fs.pair_chunk[tid + 1]};
  return this_thread_range(n, fs.thread_share);
}

// The particle parts of a step (velocity Verlet): the half kick after the forces (kick) and the half kick plus
// drift before them (kick_drift, with the force reset fused in: one pass over the arrays). One definition for
// the separate loop (System::kick_drift) and the one fused into the force loop (System::kick(true)), so both
// round alike.
struct KickDrift {
  double dt, h;
  double* __restrict x;
  double* __restrict v;
  double* __restrict w;
  double* __restrict f;
  double* __restrict t;
  const double* __restrict x_build;
  const double* __restrict inv_m;
  const double* __restrict inv_i;
  const double* __restrict mass;
  const std::uint8_t* __restrict flags;
  double g[3];
  KickDrift(const EngineSettings& set, Particles& p, std::vector<Vec3>& position_at_build_m)
      : dt(set.dt_s), h(0.5 * set.dt_s), x(p.position_m.data()->data()), v(p.velocity_m_s.data()->data()),
        w(p.angular_velocity_rad_s.data()->data()), f(p.force_N.data()->data()), t(p.torque_Nm.data()->data()),
        x_build(position_at_build_m.data()->data()), inv_m(p.inv_mass_1_kg.data()), inv_i(p.inv_inertia_1_kgm2.data()),
        mass(p.mass_kg.data()), flags(p.flags.data()),
        g{set.gravity_m_s2.x(), set.gravity_m_s2.y(), set.gravity_m_s2.z()} {}
  void kick(std::size_t i) const {
    const std::uint8_t fl = flags[i];
    const double hm = h * inv_m[i], hi = h * inv_i[i];
    for (int a = 0; a < 3; ++a) {
      const std::size_t c = 3 * i + static_cast<std::size_t>(a);
      if (!(fl & (1u << a))) v[c] += hm * f[c];
      if (!(fl & kHoldOmega)) w[c] += hi * t[c];
    }
  }
  // The half kick, then x += dt v; returns |x - x_build|^2 for the skin criterion.
  double kick_drift(std::size_t i) const {
    kick(i);
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      const std::size_t c = 3 * i + static_cast<std::size_t>(a);
      x[c] += dt * v[c];
      const double d = x[c] - x_build[c];
      d2 += d * d;
      // The forces of this step are used up: start the next evaluation from gravity (fused clear_forces).
      f[c] = mass[i] * g[a];
      t[c] = 0.0;
    }
    return d2;
  }
  // The second half kick, and with drift_ahead the next step's kick_drift, except for a driven particle, whose
  // velocity the caller sets first (kDriven).
  double operator()(std::size_t i, bool drift_ahead) const {
    kick(i);
    return drift_ahead && !(flags[i] & kDriven) ? kick_drift(i) : 0.0;
  }
  // The same, and the speed at the step's end into max_speed2 (System::track_speed), driven particles excepted.
  double tracked(std::size_t i, bool drift_ahead, double& max_speed2) const {
    kick(i);
    if (flags[i] & kDriven) return 0.0;
    max_speed2 = std::max(max_speed2, v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]);
    return drift_ahead ? kick_drift(i) : 0.0;
  }
};
}  // namespace

void estimate_thread_shares(const std::vector<std::int64_t>& work, const std::vector<std::int64_t>& busy_ns,
                            std::vector<double>& share) {
  const std::size_t nt = work.size();
  if (nt == 0 || busy_ns.size() != nt) return;
  std::vector<double> speed(nt);
  for (std::size_t k = 0; k < nt; ++k) {
    if (work[k] <= 0 || busy_ns[k] <= 0) return;
    speed[k] = static_cast<double>(work[k]) / static_cast<double>(busy_ns[k]);
  }
  const double floor = 1.0 / (4.0 * static_cast<double>(nt));
  double total = 0.0;
  for (double v : speed) total += v;
  for (double& v : speed) v = std::max(v / total, floor);
  total = 0.0;
  for (double v : speed) total += v;
  share.resize(nt);
  for (std::size_t k = 0; k < nt; ++k) share[k] = speed[k] / total;
}

void System::kick_drift() {
  const std::size_t n = particles.size();
  double max_d2 = 0.0;
  if (particles_drifted_) {  // done in the last force loop (kick(true)), but for the driven particles
    particles_drifted_ = false;
    max_d2 = drifted_max_displacement2_m2_;
    const KickDrift kick_drift_one(settings, particles, position_at_build_m_);
    for (std::int32_t i : driven_)
      if (particles.flags[static_cast<std::size_t>(i)] & kDriven)  // a flag cleared by hand since the last search
        max_d2 = std::max(max_d2, kick_drift_one.kick_drift(static_cast<std::size_t>(i)));
  } else {
    const KickDrift kick_drift_one(settings, particles, position_at_build_m_);
    // Per-particle updates: the same bits with any thread count (max is exact). Small systems stay serial (a
    // fork/join costs more than the loop). The threads' parts are their pair chunks (this_thread_particles).
    const int T = n >= kParallelIntegrationMin ? threads : 1;
#pragma omp parallel num_threads(T) if (T > 1) reduction(max : max_d2)
    {
    const auto [i0, i1] = this_thread_particles(force_scratch, n);
    for (std::size_t i = i0; i < i1; ++i) max_d2 = std::max(max_d2, kick_drift_one.kick_drift(i));
    }  // omp parallel
  }
  if (max_displacement2_m2_ != std::numeric_limits<double>::infinity()) max_displacement2_m2_ = max_d2;
  const double dt = settings.dt_s;
  for (std::size_t k = 0; k < walls.size(); ++k) {
    Wall& wl = walls[k];
    if (wl.servo) {
      double speed = wl.servo_gain_m_Ns * (wl.servo_target_N - wl.load_N());
      speed = std::clamp(speed, -wl.servo_max_speed_m_s, wl.servo_max_speed_m_s);
      wl.velocity_m_s = speed * wl.normal;
    }
    wl.point_m += dt * wl.velocity_m_s;
    wl.force_N.setZero();
    wl.torque_Nm.setZero();
    if (wl.shape == WallShape::Mesh) {
      mesh_drift_(k);
      continue;
    }
    if (max_displacement2_m2_ != std::numeric_limits<double>::infinity())
      max_displacement2_m2_ = std::max(max_displacement2_m2_, (wl.point_m - wall_point_at_build_m_[k]).squaredNorm());
  }
}

// Mesh rotation by |w| dt about w (exact for a constant spin), then the largest vertex displacement since the
// last build enters the skin/2 criterion: translation and rotation together.
void System::mesh_drift_(std::size_t k) {
  Wall& wl = walls[k];
  const double dt = settings.dt_s;
  const double wn = wl.angular_velocity_rad_s.norm();
  if (wn > 0.0) {
    wl.mesh_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(wn * dt, wl.angular_velocity_rad_s / wn)) * wl.mesh_orientation;
    wl.mesh_orientation.normalize();
  }
  if (max_displacement2_m2_ == std::numeric_limits<double>::infinity()) return;
  if (k >= wall_orientation_at_build_.size()) {  // wall appended to `walls` directly: lists are stale
    max_displacement2_m2_ = std::numeric_limits<double>::infinity();
    return;
  }
  const Mat3 dR = wl.mesh_orientation.toRotationMatrix() - wall_orientation_at_build_[k].toRotationMatrix();
  const Vec3 dp = wl.point_m - wall_point_at_build_m_[k];
  double d2 = 0.0;
  for (const Triangle& t : wl.mesh_triangles_m)
    for (const Vec3* v : {&t.a, &t.b, &t.c}) d2 = std::max(d2, (dp + dR * *v).squaredNorm());
  max_displacement2_m2_ = std::max(max_displacement2_m2_, d2);
}

bool System::needs_rebuild() const {
  const double half_skin = 0.5 * settings.skin_m;
  return !(max_displacement2_m2_ <= half_skin * half_skin) || pairs.first.size() != particles.size() + 1;
}

void System::clear_forces() {
  Particles& p = particles;
  const Vec3 g = settings.gravity_m_s2;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.force_N[i] = p.mass_kg[i] * g;
    p.torque_Nm[i].setZero();
  }
  for (Wall& w : walls) {
    w.force_N.setZero();
    w.torque_Nm.setZero();
  }
}

void System::kick(bool drift_ahead) {
  const std::size_t n = particles.size();
  const int T = n >= kParallelIntegrationMin ? threads : 1;
  double max_d2 = 0.0, max_v2 = 0.0;
#pragma omp parallel num_threads(T) if (T > 1) reduction(max : max_d2, max_v2)
  {
  const auto [i0, i1] = this_thread_particles(force_scratch, n);
  const KickMaxima m = kick_range(i0, i1, false, drift_ahead);
  max_d2 = m.displacement2_m2;
  max_v2 = m.speed2_m2_s2;
  }  // omp parallel
  max_speed2_m2_s2 = max_v2;
  if (drift_ahead) drifted_ahead(max_d2);
}

KickMaxima System::kick_range(std::size_t i0, std::size_t i1, bool skip_late, bool drift_ahead) {
  const KickDrift step_one(settings, particles, position_at_build_m_);
  const std::uint8_t* __restrict is_late = force_scratch.late.data();
  double max_d2 = 0.0, max_v2 = 0.0;  // locals: the loops keep them in registers
  if (track_speed) {
    for (std::size_t i = i0; i < i1; ++i)
      if (!skip_late || !is_late[i]) max_d2 = std::max(max_d2, step_one.tracked(i, drift_ahead, max_v2));
  } else if (!skip_late) {
    for (std::size_t i = i0; i < i1; ++i) max_d2 = std::max(max_d2, step_one(i, drift_ahead));
  } else {
    for (std::size_t i = i0; i < i1; ++i)
      if (!is_late[i]) max_d2 = std::max(max_d2, step_one(i, drift_ahead));
  }
  return {max_d2, max_v2};
}

KickMaxima System::kick_particles(const std::int32_t* first, const std::int32_t* last, bool drift_ahead) {
  const KickDrift step_one(settings, particles, position_at_build_m_);
  double max_d2 = 0.0, max_v2 = 0.0;
  // The listed particles are the late ones of the threaded loop, whose lines the other threads' pair passes read
  // this step: fetched for writing a few particles ahead (prefetch.hpp).
  constexpr std::ptrdiff_t kAhead = 8;
  const bool prefetch = cpu_has_prefetchw();
  for (const std::int32_t* at = first; at != last; ++at) {
    if (prefetch && last - at > kAhead) {
      const auto a = 3 * static_cast<std::size_t>(at[kAhead]);
      prefetch_for_write(step_one.x + a);
      prefetch_for_write(step_one.v + a);
      prefetch_for_write(step_one.w + a);
    }
    const auto i = static_cast<std::size_t>(*at);
    max_d2 = std::max(max_d2, track_speed ? step_one.tracked(i, drift_ahead, max_v2) : step_one(i, drift_ahead));
  }
  return {max_d2, max_v2};
}

void System::find_driven_particles() {
  driven_.clear();
  for (std::size_t i = 0; i < particles.size(); ++i)
    if (particles.flags[i] & kDriven) driven_.push_back(static_cast<std::int32_t>(i));
}

void System::drifted_ahead(double max_displacement2_m2) {
  particles_drifted_ = true;
  ++drifted_ahead_steps;
  drifted_max_displacement2_m2_ = max_displacement2_m2;
}

void System::finish_step() {
  ++step;
  time_s += settings.dt_s;
}

// Periodic wrapping (only at rebuilds, so image codes stay valid between rebuilds). Sector wraps rotate
// position, velocity and spin; `sector_turns[i]` records the rotation applied so the history of contacts
// referenced to particle i can be rotated with it.
void System::wrap_(std::vector<std::int8_t>& sector_turns) {
  Particles& p = particles;
  const std::size_t n = p.size();
  sector_turns.assign(n, 0);
  // Per particle, so by threads (each its particles, whose lines it wrote last), keeping the serial loops'
  // errors: the first particle that cannot be wrapped, else the first outside the domain (wrap, then check).
  const int T = n >= kParallelIntegrationMin ? std::max(1, threads) : 1;
  struct Failure {
    std::size_t wrap_at = std::numeric_limits<std::size_t>::max(), domain_at = std::numeric_limits<std::size_t>::max();
    std::string wrap_error, domain_error;
  };
  std::vector<Failure> failure(static_cast<std::size_t>(T));
#pragma omp parallel num_threads(T) if (T > 1)
  {
    Failure& mine = failure[static_cast<std::size_t>(omp_get_thread_num())];
    const auto [i0, i1] = this_thread_particles(force_scratch, n);
    for (std::size_t i = i0; i < i1 && mine.wrap_at == std::numeric_limits<std::size_t>::max(); ++i)
      if (!wrap_one_(i, sector_turns, mine.wrap_error)) mine.wrap_at = i;
    for (std::size_t i = i0; i < i1 && mine.domain_at == std::numeric_limits<std::size_t>::max(); ++i)
      if (!in_domain_(i, mine.domain_error)) mine.domain_at = i;
  }  // omp parallel
  const Failure* first_wrap = nullptr;
  const Failure* first_domain = nullptr;
  for (const Failure& f : failure) {
    if (f.wrap_at != std::numeric_limits<std::size_t>::max() && (!first_wrap || f.wrap_at < first_wrap->wrap_at)) first_wrap = &f;
    if (f.domain_at != std::numeric_limits<std::size_t>::max() && (!first_domain || f.domain_at < first_domain->domain_at))
      first_domain = &f;
  }
  if (first_wrap) throw std::runtime_error(first_wrap->wrap_error);
  if (first_domain) throw std::runtime_error(first_domain->domain_error);
}

bool System::wrap_one_(std::size_t i, std::vector<std::int8_t>& sector_turns, std::string& error) {
  Particles& p = particles;
  const Periodicity& P = periodicity;
  Vec3& x = p.position_m[i];
  for (int d = 0; d < 3; ++d) {
    if (!P.periodic[d]) continue;
    const double L = P.hi[d] - P.lo[d];
    if (x[d] < P.lo[d]) x[d] += L;
    else if (x[d] >= P.hi[d]) x[d] -= L;
    if (!(x[d] >= P.lo[d] && x[d] < P.hi[d])) {
      std::ostringstream os;
      os << "particle id " << p.id[i] << " moved more than one periodic length (" << x[d] << " m in dim " << d << ")";
      error = os.str();
      return false;
    }
  }
  if (P.sector) {
    for (int guard = 0; guard < 4; ++guard) {
      const Vec3 r = x - P.axis_point_m;
      double rel = std::atan2(r.y(), r.x()) - P.sector_start_rad;
      rel -= 2.0 * std::numbers::pi * std::floor(rel / (2.0 * std::numbers::pi));  // [0, 2 pi)
      if (rel < P.sector_angle_rad) break;
      const int turn = (rel - P.sector_angle_rad < 2.0 * std::numbers::pi - rel) ? -1 : 1;
      const Mat3 R = rotation_about_z(turn * P.sector_angle_rad);
      x = R * r + P.axis_point_m;
      p.velocity_m_s[i] = R * p.velocity_m_s[i];
      p.angular_velocity_rad_s[i] = R * p.angular_velocity_rad_s[i];
      sector_turns[i] = static_cast<std::int8_t>(sector_turns[i] + turn);
    }
  }
  return true;
}

bool System::in_domain_(std::size_t i, std::string& error) const {
  const Particles& p = particles;
  const Vec3& x = p.position_m[i];
  bool ok = x.allFinite() && p.velocity_m_s[i].allFinite();
  for (int d = 0; d < 3 && ok; ++d)
    if (!periodicity.periodic[d]) ok = x[d] >= settings.domain_lo[d] && x[d] <= settings.domain_hi[d];
  if (ok) return true;
  std::ostringstream os;
  os << "particle id " << p.id[i] << " left the domain or became non-finite at step " << step << ": x = ("
     << x.x() << ", " << x.y() << ", " << x.z() << ") m";
  error = os.str();
  return false;
}

void System::apply_permutation_(const std::vector<std::int32_t>& new_to_old) {
  Particles& p = particles;
  const std::size_t n = new_to_old.size();
  // Gathers into the second set of arrays (the last re-sort's old ones: no allocation, no serial zeroing), by
  // threads over the new indices (each element alone: the same result in any split), then swaps the two sets.
  const int T = n >= kParallelIntegrationMin ? std::max(1, threads) : 1;
  Particles& q = scratch_.resorted;
  q.resize(n);
#pragma omp parallel num_threads(T) if (T > 1)
  {
    const auto [k0, k1] = this_thread_range(n, force_scratch.thread_share);
    auto gather = [&, k0 = k0, k1 = k1](auto& out, const auto& in) {
      for (std::size_t k = k0; k < k1; ++k) out[k] = in[static_cast<std::size_t>(new_to_old[k])];
    };
    Particles::zip_arrays(q, std::as_const(p), gather);
    for (std::size_t k = k0; k < k1; ++k) id_to_index_[static_cast<std::size_t>(q.id[k])] = static_cast<std::int32_t>(k);
  }  // omp parallel
  std::swap(p, q);
}

namespace {

// A grid over the box [lo, hi] (the points' bounds) with cells of at least cell_size.
detail::CellGrid make_grid(const Vec3& lo, const Vec3& hi, double cell_size, std::size_t n_particles) {
  detail::CellGrid g;
  g.lo = lo;
  // Bound the number of cells (sparse systems) so the grid never dominates memory.
  const double max_cells = 8.0 * static_cast<double>(n_particles) + 27.0;
  for (;;) {
    double total = 1.0;
    for (int d = 0; d < 3; ++d) {
      g.n[d] = std::max(1, static_cast<int>(std::floor((hi[d] - lo[d]) / cell_size)));
      total *= g.n[d];
    }
    if (total <= max_cells) break;
    cell_size *= 1.26;
  }
  // Cells are at least cell_size wide: extend the last cell rather than shrinking cells below the cutoff.
  g.inv_cell = 1.0 / cell_size;
  return g;
}

detail::CellGrid make_grid(const std::vector<Vec3>& pts, double cell_size, std::size_t n_particles) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& x : pts) { lo = lo.cwiseMin(x); hi = hi.cwiseMax(x); }
  if (pts.empty()) { lo.setZero(); hi.setZero(); }
  return make_grid(lo, hi, cell_size, n_particles);
}

double wall_distance(const Wall& w, const Vec3& x) {
  const Vec3 r = x - w.point_m;
  if (w.shape == WallShape::Plane) return r.dot(w.normal);
  const double rho = (r - r.dot(w.normal) * w.normal).norm();
  return w.shape == WallShape::CylinderInside ? w.radius_m - rho : rho - w.radius_m;
}

}  // namespace

// After a checkpoint load: the rebuild's second list, its history records and the re-sort's second particle arrays
// at the loaded sizes, so that a resumed run touches their pages once here, not in its first rebuilds, as a run
// that built its own lists has already done (the bench's shear phase from a checkpoint: 2700 page faults in its
// first 3000 steps, 790 so, at about 8 us each on the 2-vCPU VM; bench/history.md, "Near and far"). Their contents
// are overwritten before they are read.
void System::prime_rebuild_scratch_() {
  scratch_.pairs = pairs;
  scratch_.pairs.generation = 0, scratch_.pairs.work_generation = ~std::uint64_t{0};  // as a new list's
  const auto touching = static_cast<std::size_t>(std::count(pairs.touching.begin(), pairs.touching.end(), std::uint8_t{1}));
  scratch_.recs.resize(std::max(scratch_.recs.size(), touching));
  scratch_.rec_owner.resize(std::max(scratch_.rec_owner.size(), touching));
  scratch_.resorted.resize(particles.size());
}

void Particles::resize(std::size_t n) {
  zip_arrays(*this, *this, [n](auto& array, auto&) { array.resize(n); });
}

// Step 1 of rebuild_neighbours: the live pair histories keyed by the owner's and the partner's ids.
void System::collect_pair_histories_(const std::vector<std::int8_t>& turns, int T, std::size_t old_n) {
  const Particles& p = particles;
  std::vector<std::int64_t>& rec_owner = scratch_.rec_owner;  // id of i
  std::vector<HistoryRecord>& recs = scratch_.recs;
  // In the list's order, by thread ranges of owners: count, then each thread writes at its offset (the serial
  // order). Sizes only grow: the records are overwritten, not cleared.
  std::vector<std::size_t> rec_offset(static_cast<std::size_t>(T) + 1, 0);
  const auto collect_start = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(T) if (T > 1)
  {
  const auto tid = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
  const auto [i0, i1] = this_thread_particles(force_scratch, old_n);
  std::size_t touching = 0;
  if (i1 > i0)
    for (std::int32_t k = pairs.first[i0]; k < pairs.first[i1]; ++k) touching += pairs.touching[static_cast<std::size_t>(k)];
  rec_offset[tid + 1] = touching;
#pragma omp barrier
#pragma omp single
  {
    for (std::size_t t = 0; t < nt; ++t) rec_offset[t + 1] += rec_offset[t];
    rec_owner.resize(rec_offset[nt]);
    recs.resize(rec_offset[nt]);
  }  // implicit barrier
  std::size_t r = rec_offset[tid];
  for (std::size_t i = i0; i < i1; ++i)
    for (std::int32_t k = pairs.first[i]; k < pairs.first[i + 1]; ++k) {
      if (!pairs.touching[static_cast<std::size_t>(k)]) continue;
      HistoryRecord& rec = recs[r];
      rec.partner = p.id[static_cast<std::size_t>(pairs.j[static_cast<std::size_t>(k)])];
      rec.history = pairs.history[static_cast<std::size_t>(k)];
      if (turns[i]) rotate_history(rec.history, rotation_about_z(turns[i] * periodicity.sector_angle_rad));
      rec_owner[r++] = p.id[i];
    }
  }  // omp parallel
  if (T > 1)
    rebuild_parallel_ns +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - collect_start).count();
}

// The live wall-contact histories keyed by the particle's id (every rebuild: the wall list is rebuilt each time).
void System::collect_wall_histories_(const std::vector<std::int8_t>& turns) {
  const Particles& p = particles;
  std::vector<std::int64_t>& wrec_owner = scratch_.wrec_owner;
  std::vector<HistoryRecord>& wrecs = scratch_.wrecs;
  wrec_owner.clear();
  wrecs.clear();
  for (std::size_t k = 0; k < wall_contacts.size(); ++k) {
    if (!wall_contacts.touching[k]) continue;
    const auto i = static_cast<std::size_t>(wall_contacts.particle[k]);
    HistoryRecord r{wall_contacts.wall[k], wall_contacts.history[k]};
    if (turns[i]) rotate_history(r.history, rotation_about_z(turns[i] * periodicity.sector_angle_rad));
    wrec_owner.push_back(p.id[i]);
    wrecs.push_back(r);
  }
}

void System::sort_by_cells_(double reach) {
  const Particles& p = particles;
  const std::size_t n = p.size();
  // Step 2: spatial re-sort in cell order (better cache locality in the force loop), z slowest, then y, then x, unless
  // another axis makes a smaller border: the threads' chunks are index ranges, so their border is a plane across
  // the slowest axis, of the grid's cross-section there, twice over if the axis is periodic (the chunks meet across
  // the wrap too). A flat bed that is not periodic along x or y (the quarter shear cell, 100 x 100 x 24 mm, sector
  // periodic) then puts y slowest: 12 % of its particles were fed by two chunks with z slowest (the bench's box,
  // periodic in x and y, 4.5 %, keeps z); bench/history.md, "Quarter cell".
  const detail::CellGrid g = make_grid(p.position_m, reach, n);
  const std::size_t ncell = static_cast<std::size_t>(g.n[0]) * static_cast<std::size_t>(g.n[1]) * static_cast<std::size_t>(g.n[2]);
  int slow = 2;
  double smallest = 0.0;
  for (const int d : {2, 1, 0}) {  // ties: the earlier
    const double border = double(g.n[(d + 1) % 3]) * double(g.n[(d + 2) % 3]) * (periodicity.periodic[d] ? 2.0 : 1.0);
    if (d == 2 || border < smallest) slow = d, smallest = border;
  }
  const int mid = slow == 2 ? 1 : 2, fast = slow == 0 ? 1 : 0;  // the others in the order z, y, x
  std::vector<std::int32_t> cell(n), order(n), start(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    int c[3];
    g.coords(p.position_m[i], c);
    cell[i] = (c[slow] * g.n[mid] + c[mid]) * g.n[fast] + c[fast];
    ++start[static_cast<std::size_t>(cell[i]) + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) start[c + 1] += start[c];
  for (std::size_t i = 0; i < n; ++i) order[static_cast<std::size_t>(start[static_cast<std::size_t>(cell[i])]++)] = static_cast<std::int32_t>(i);
  apply_permutation_(order);  // stable counting sort: deterministic
}

detail::CellGrid System::bin_entries_(double reach, int T) {
  const Particles& p = particles;
  const std::size_t n = p.size();
  // 3. Entries: the particles in index order, then their periodic images (ghosts) by particle, binned by cell
  // (a stable counting sort, so a cell holds its entries in that order, whatever the thread count). Each thread
  // makes the images of its own particles (the candidate search's part, below) and counts and bins its particles
  // and its images as two ranges of that order (its particles among the particles, its images among the images),
  // so the lines it writes are mostly those its search reads, and there is no serial merge (with one, and one entry
  // range per thread, the last thread binned every image into every part of the cell arrays: bench/history.md, "One
  // region for many steps, and the rebuild").
  const Periodicity& P = periodicity;
  const bool any_periodic = P.sector || P.periodic[0] || P.periodic[1] || P.periodic[2];
  scratch_.ghost_parts.resize(static_cast<std::size_t>(T));
  for (Scratch::GhostPart& gp : scratch_.ghost_parts) {  // a thread the runtime did not start leaves its part empty
    gp.pos.clear(), gp.owner.clear(), gp.code.clear(), gp.cell.clear();
    gp.lo = Vec3::Constant(std::numeric_limits<double>::infinity()), gp.hi = -gp.lo;
  }
  Scratch::GhostPart* const ghost_part = scratch_.ghost_parts.data();
  std::vector<std::int32_t>& cell_start = scratch_.cell_start;
  std::vector<std::int32_t>& particle_cell = scratch_.particle_cell;
  particle_cell.resize(n);
  std::vector<Vec3>& binned_pos = scratch_.binned_pos;
  std::vector<std::int32_t>& binned_owner = scratch_.binned_owner;
  std::vector<std::int64_t>& binned_id = scratch_.binned_id;
  std::vector<double>& binned_radius = scratch_.binned_radius;
  std::vector<std::uint8_t>& binned_code = scratch_.binned_code;
  std::vector<std::int32_t>& cell_fill = scratch_.cell_fill;
  detail::CellGrid g;
  position_at_build_m_.resize(n);
  const auto binning_start = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(T) if (T > 1)
  {
    const auto tid = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
    Scratch::GhostPart& out = ghost_part[tid];
    const auto [i0, i1] = this_thread_range(n, force_scratch.thread_share);
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    const double a0 = P.sector_start_rad, a1 = P.sector_start_rad + P.sector_angle_rad;
    const Vec3 n_lo(-std::sin(a0), std::cos(a0), 0.0), n_hi(std::sin(a1), -std::cos(a1), 0.0);
    for (std::size_t i = i0; i < i1; ++i) {
      const Vec3& x = p.position_m[i];
      lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
      if (!any_periodic) continue;
      int opts[4][3], nopt[4];
      for (int d = 0; d < 3; ++d) {
        nopt[d] = 1; opts[d][0] = 0;
        if (!P.periodic[d]) continue;
        if (x[d] < P.lo[d] + reach) opts[d][nopt[d]++] = 1;
        if (x[d] >= P.hi[d] - reach) opts[d][nopt[d]++] = -1;
      }
      nopt[3] = 1; opts[3][0] = 0;
      if (P.sector) {
        const Vec3 r = x - P.axis_point_m;
        if (r.dot(n_lo) < reach) opts[3][nopt[3]++] = 1;
        if (r.dot(n_hi) < reach) opts[3][nopt[3]++] = -1;
      }
      for (int a = 0; a < nopt[3]; ++a)
        for (int bx = 0; bx < nopt[0]; ++bx)
          for (int by = 0; by < nopt[1]; ++by)
            for (int bz = 0; bz < nopt[2]; ++bz) {
              const int code = image_code_[static_cast<std::size_t>(((opts[3][a] + 1) * 3 + opts[0][bx] + 1) * 9 +
                                                                    (opts[1][by] + 1) * 3 + opts[2][bz] + 1)];
              if (!code) continue;
              const Vec3 image = images_[static_cast<std::size_t>(code)].apply(x);
              out.pos.push_back(image);
              out.owner.push_back(static_cast<std::int32_t>(i));
              out.code.push_back(static_cast<std::uint8_t>(code));
              lo = lo.cwiseMin(image), hi = hi.cwiseMax(image);
            }
    }
    out.lo = lo, out.hi = hi;
    {
      // The positions of this build (the skin criterion), by the integration's parts, which read them.
      const auto [k0, k1] = this_thread_particles(force_scratch, n);
      for (std::size_t k = k0; k < k1; ++k) position_at_build_m_[k] = p.position_m[k];
    }
#pragma omp barrier
#pragma omp single
    {
      // The grid over all entries' bounds (min / max: exact in any order), then the cells' counts per range.
      Vec3 glo = Vec3::Constant(std::numeric_limits<double>::infinity()), ghi = -glo;
      std::size_t ne = n;
      for (std::size_t t = 0; t < nt; ++t) {
        const Scratch::GhostPart& gp = ghost_part[t];
        ne += gp.pos.size();
        if (gp.lo.x() <= gp.hi.x()) glo = glo.cwiseMin(gp.lo), ghi = ghi.cwiseMax(gp.hi);  // a part without particles: none
      }
      if (ne == 0) glo.setZero(), ghi.setZero();
      g = make_grid(glo, ghi, reach, ne);
      const auto nc = static_cast<std::size_t>(g.n[0]) * static_cast<std::size_t>(g.n[1]) * static_cast<std::size_t>(g.n[2]);
      cell_start.resize(nc + 1);
      cell_fill.assign(2 * nt * nc, 0);  // ranges: the threads' particles, then the threads' images
      binned_pos.resize(ne);
      binned_owner.resize(ne);
      binned_id.resize(ne);
      binned_radius.resize(ne);
      binned_code.resize(ne);
    }  // implicit barrier
    // As PairList::build_incoming: each range counts its entries per cell, the prefix over (cell, range) gives each
    // range's first place in a cell.
    const auto nc = static_cast<std::size_t>(g.n[0]) * static_cast<std::size_t>(g.n[1]) * static_cast<std::size_t>(g.n[2]);
    std::int32_t* __restrict fill_particles = cell_fill.data() + tid * nc;
    std::int32_t* __restrict fill_images = cell_fill.data() + (nt + tid) * nc;
    for (std::size_t i = i0; i < i1; ++i) {
      particle_cell[i] = g.cell(p.position_m[i]);
      ++fill_particles[static_cast<std::size_t>(particle_cell[i])];
    }
    const std::size_t n_images = out.pos.size();
    out.cell.resize(n_images);
    for (std::size_t e = 0; e < n_images; ++e) {
      out.cell[e] = g.cell(out.pos[e]);
      ++fill_images[static_cast<std::size_t>(out.cell[e])];
    }
#pragma omp barrier
#pragma omp single
    counts_to_places(cell_fill.data(), nc, 2 * nt, cell_start.data());  // and its implicit barrier
    // Each entry goes to its place in cell order with what the candidate test reads of it, so that the test's
    // inner loop over a cell reads consecutive memory (through an index array, the owner and the particle
    // arrays it was 6 ns a candidate).
    for (std::size_t i = i0; i < i1; ++i) {
      const auto b = static_cast<std::size_t>(fill_particles[static_cast<std::size_t>(particle_cell[i])]++);
      binned_pos[b] = p.position_m[i];
      binned_owner[b] = static_cast<std::int32_t>(i);
      binned_id[b] = p.id[i];
      binned_radius[b] = p.radius_m[i];
      binned_code[b] = 0;
    }
    for (std::size_t e = 0; e < n_images; ++e) {
      const auto b = static_cast<std::size_t>(fill_images[static_cast<std::size_t>(out.cell[e])]++);
      const auto j = static_cast<std::size_t>(out.owner[e]);
      binned_pos[b] = out.pos[e];
      binned_owner[b] = static_cast<std::int32_t>(j);
      binned_id[b] = p.id[j];
      binned_radius[b] = p.radius_m[j];
      binned_code[b] = out.code[e];
    }
  }  // omp parallel
  if (T > 1)
    rebuild_parallel_ns +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - binning_start).count();

  return g;
}

void System::search_pairs_(const detail::CellGrid& g, double r_max, int T) {
  const Particles& p = particles;
  const std::size_t n = p.size();
  const std::vector<std::int32_t>& cell_start = scratch_.cell_start;
  const std::vector<std::int32_t>& particle_cell = scratch_.particle_cell;
  const std::vector<Vec3>& binned_pos = scratch_.binned_pos;
  const std::vector<std::int32_t>& binned_owner = scratch_.binned_owner;
  const std::vector<std::int64_t>& binned_id = scratch_.binned_id;
  const std::vector<double>& binned_radius = scratch_.binned_radius;
  const std::vector<std::uint8_t>& binned_code = scratch_.binned_code;
  // 4. Half list: pair (i, j) kept from the particle with the smaller id; full 27-cell stencil.
  PairList& np = scratch_.pairs;  // double buffer: no allocation once the capacity is reached
  np.first.assign(n + 1, 0);
  np.j.clear();
  np.image.clear();
  // Threads: contiguous particle ranges into per-thread lists, concatenated in range order (the serial list).
  std::vector<std::vector<std::int32_t>> part_j(static_cast<std::size_t>(T - 1));
  std::vector<std::vector<std::uint8_t>> part_image(static_cast<std::size_t>(T - 1));
  std::vector<std::size_t> part_size(static_cast<std::size_t>(T), 0), part_offset(static_cast<std::size_t>(T) + 1, 0);
  const auto candidates_start = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(T) if (T > 1)
  {
  const auto tid = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
  // Equal particle counts by the threads' speeds, not the force loop's pair chunks: the search costs about the
  // same per particle everywhere (27 cells), while the pair chunks give the upper thread 25 % more particles (the
  // floor's contacts and the denser bottom weigh in the lower chunk); by the chunks the upper thread searched
  // 0.080 s and the lower 0.061 s of the bench's 3000 steps, by counts 0.073 and 0.068 s (temporary per-thread
  // timers: bench/history.md, "The waits"). The particles are
  // only read here, and the lists are concatenated in range order whatever the split (the serial list).
  const auto [i0, i1] = this_thread_range(n, force_scratch.thread_share);
  std::vector<std::int32_t>& out_j = tid == 0 ? np.j : part_j[tid - 1];
  std::vector<std::uint8_t>& out_image = tid == 0 ? np.image : part_image[tid - 1];
  if (tid > 0) {
    out_j.reserve(pairs.j.size() / nt + 64);
    out_image.reserve(pairs.j.size() / nt + 64);
  }
  // Candidates are appended branch-free (every one written, the count advanced only for a kept one): the two
  // tests are data-dependent jumps otherwise, and this loop took most of the rebuild time, which was 7 % of the
  // shear bench (bench/history.md, "Branches, prefetch and one lane block").
  std::size_t count = out_j.size();
  // A neighbour cell is skipped when its box lies farther from i than i's largest cutoff (its radius + the
  // largest radius + range + skin): no entry of it could be kept, so the list is the same, in the same order.
  // With cells one reach wide (2 r_max + range + skin) a particle smaller than the largest reaches only part of
  // its 27 cells (about 13 of them, on average, for the quarter cell's size distribution, and 21 of 27 for a
  // particle as large as the largest: estimates from the cell geometry for a particle anywhere in its cell, not
  // counted). For equal spheres the skipped candidates do not pay for the tests, so cells are
  // skipped only when i's cutoff is under 0.9 cells; the gaps and the per-cell comparison remain, and cost the
  // equal spheres of the shear bench a few percent of its rebuilds, against 12 % of the quarter cell's whole
  // replay saved (bench/history.md, "Quarter cell"). The faces are taken
  // `face_margin` closer than they are, so that a rounding of the binning cannot skip a cell wrongly.
  const double cell_size = 1.0 / g.inv_cell, face_margin = 1e-7 * cell_size;
  for (std::size_t i = i0; i < i1; ++i) {
    const Vec3 xi = p.position_m[i];
    const double ri = p.radius_m[i];
    const std::int64_t idi = p.id[i];
    const int c = particle_cell[i];
    const int cx = c % g.n[0], cy = (c / g.n[0]) % g.n[1], cz = c / (g.n[0] * g.n[1]);
    const double reach_i = ri + r_max + max_interaction_range_m + settings.skin_m;
    const double skip_beyond2 =
        reach_i < 0.9 * cell_size ? reach_i * reach_i * (1 + 1e-9) : std::numeric_limits<double>::infinity();
    // [axis][offset + 1]: the distance from i to the box of the neighbour cell at that offset, along the axis
    double gap2[3][3];
    const int own_cell[3] = {cx, cy, cz};
    for (int d = 0; d < 3; ++d) {
      const double lower_face = g.lo[d] + own_cell[d] * cell_size;
      const double below = std::max(0.0, xi[d] - lower_face - face_margin);
      const double above = std::max(0.0, lower_face + cell_size - xi[d] - face_margin);
      gap2[d][0] = below * below, gap2[d][1] = 0.0, gap2[d][2] = above * above;
    }
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= g.n[2]) continue;
      const double gap2_z = gap2[2][dz + 1];
      if (gap2_z > skip_beyond2) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= g.n[1]) continue;
        const double gap2_zy = gap2_z + gap2[1][dy + 1];
        if (gap2_zy > skip_beyond2) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx;
          if (x < 0 || x >= g.n[0]) continue;
          if (gap2_zy + gap2[0][dx + 1] > skip_beyond2) continue;
          const int cc = (z * g.n[1] + y) * g.n[0] + x;
          const std::int32_t s0 = cell_start[static_cast<std::size_t>(cc)], s1 = cell_start[static_cast<std::size_t>(cc) + 1];
          if (out_j.size() < count + static_cast<std::size_t>(s1 - s0)) {
            out_j.resize(2 * (count + static_cast<std::size_t>(s1 - s0)) + 64);
            out_image.resize(out_j.size());
          }
          std::int32_t* oj = out_j.data();
          std::uint8_t* oi = out_image.data();
          for (std::int32_t s = s0; s < s1; ++s) {
            const auto b = static_cast<std::size_t>(s);
            const double cut = ri + binned_radius[b] + max_interaction_range_m + settings.skin_m;
            std::uint32_t keep = static_cast<std::uint32_t>(binned_id[b] > idi) &
                                 static_cast<std::uint32_t>(!((xi - binned_pos[b]).squaredNorm() >= cut * cut));
            asm("" : "+r"(keep));  // one value, not two jumps (as in the force loop's separation test)
            oj[count] = binned_owner[b];
            oi[count] = binned_code[b];
            count += keep;
          }
        }
      }
    }
    np.first[i + 1] = static_cast<std::int32_t>(count);  // relative to the range (thread 0: absolute)
  }
  out_j.resize(count);
  out_image.resize(count);
  part_size[tid] = count;
  // The parts into one list in range order, each thread its own part (serially, this copied the upper half of the
  // list through lines another core wrote: bench/history.md, "One region for many steps, and the rebuild").
#pragma omp barrier
#pragma omp single
  {
    for (std::size_t t = 0; t < nt; ++t) part_offset[t + 1] = part_offset[t] + part_size[t];
    np.j.resize(part_offset[nt]);  // thread 0's part is already in place
    np.image.resize(part_offset[nt]);
  }  // implicit barrier
  if (tid > 0) {
    const auto base = static_cast<std::int32_t>(part_offset[tid]);
    for (std::size_t i = i0; i < i1; ++i) np.first[i + 1] += base;
    std::copy(part_j[tid - 1].begin(), part_j[tid - 1].end(), np.j.begin() + base);
    std::copy(part_image[tid - 1].begin(), part_image[tid - 1].end(), np.image.begin() + base);
  }
  }  // omp parallel
  // Every entry's touching flag and history are written by the carry-over below (in parallel): no serial fill.
  np.touching.resize(np.j.size());
  np.history.resize(np.j.size());
  np.entry_work.resize(n);

  if (T > 1)
    rebuild_parallel_ns +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - candidates_start).count();
}

// Records grouped by the current index of their owner (by id): owner r's records are idx[start[i], start[i + 1]).
void System::group_records_(const std::vector<std::int64_t>& owner, std::vector<std::int32_t>& start,
                            std::vector<std::int32_t>& idx) const {
  const std::size_t n = particles.size();
  start.assign(n + 1, 0);
  for (std::int64_t id : owner) ++start[static_cast<std::size_t>(index_of(id)) + 1];
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  idx.assign(owner.size(), 0);
  std::vector<std::int32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t r = 0; r < owner.size(); ++r) idx[static_cast<std::size_t>(fill[static_cast<std::size_t>(index_of(owner[r]))]++)] = static_cast<std::int32_t>(r);
}

void System::carry_pair_histories_(bool resort, const std::vector<std::int8_t>& turns, std::size_t old_n, int T) {
  const Particles& p = particles;
  const std::size_t n = p.size();
  PairList& np = scratch_.pairs;
  const std::vector<HistoryRecord>& recs = scratch_.recs;
  // 5. Carry the histories over: records grouped by the new index of their reference particle.
  std::vector<std::int32_t>& rstart = scratch_i_;
  std::vector<std::int32_t>& ridx = scratch_j_;
  if (resort) group_records_(scratch_.rec_owner, rstart, ridx);
  const auto carry_start = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(T) if (T > 1)
  {
  const auto [i0, i1] = this_thread_particles(force_scratch, n);
  std::int32_t* __restrict entry_work = np.entry_work.data();
  // Every new entry's history and touching flag (found: the pair touched at the last step), and its owner's work
  // units for make_pair_chunks (PairList::entry_work).
  const auto carry = [&](auto&& find) {
    for (std::size_t i = i0; i < i1; ++i) {
      std::int32_t work = 0;
      for (std::int32_t k = np.first[i]; k < np.first[i + 1]; ++k) {
        ContactHistory h{};
        const std::uint8_t touching = find(i, np.j[static_cast<std::size_t>(k)], h) ? 1 : 0;
        np.history[static_cast<std::size_t>(k)] = h;
        np.touching[static_cast<std::size_t>(k)] = touching;
        work += PairList::entry_units(touching);
      }
      entry_work[i] = work;
    }
  };
  if (!resort) {
    // From the old list (step 1): i's old entries are its only ones, and a particle added since has none.
    const std::int32_t* __restrict old_first = pairs.first.data();
    const std::int32_t* __restrict old_j = pairs.j.data();
    const std::uint8_t* __restrict old_touching = pairs.touching.data();
    const ContactHistory* __restrict old_history = pairs.history.data();
    carry([&](std::size_t i, std::int32_t j, ContactHistory& h) {
      if (i >= old_n) return false;
      for (std::int32_t o = old_first[i]; o < old_first[i + 1]; ++o) {
        if (old_j[o] != j || !old_touching[o]) continue;
        h = old_history[o];
        if (turns[i]) rotate_history(h, rotation_about_z(turns[i] * periodicity.sector_angle_rad));
        return true;
      }
      return false;
    });
  } else {
    carry([&](std::size_t i, std::int32_t j, ContactHistory& h) {
      const std::int64_t idj = p.id[static_cast<std::size_t>(j)];
      for (std::int32_t r = rstart[i]; r < rstart[i + 1]; ++r) {
        const HistoryRecord& rec = recs[static_cast<std::size_t>(ridx[static_cast<std::size_t>(r)])];
        if (rec.partner != idj) continue;
        h = rec.history;
        return true;
      }
      return false;
    });
  }
  }  // omp parallel
  if (T > 1)
    rebuild_parallel_ns +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - carry_start).count();
  std::swap(pairs, np);
  const auto transpose_start = std::chrono::steady_clock::now();
  pairs.build_incoming(T);
  pairs.work_generation = pairs.generation;  // entry_work is this list's
  if (T > 1)
    rebuild_parallel_ns +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - transpose_start).count();
}

void System::find_wall_candidates_(int T) {
  const Particles& p = particles;
  const std::size_t n = p.size();
  // 6. Particle-wall candidates and their histories.
  WallList& nw = scratch_.walls;
  nw.particle.clear();
  nw.wall.clear();
  nw.touching.clear();
  nw.history.clear();
  std::vector<std::int32_t>& rstart = scratch_i_;
  std::vector<std::int32_t>& ridx = scratch_j_;
  group_records_(scratch_.wrec_owner, rstart, ridx);
  const std::vector<HistoryRecord>& wrecs = scratch_.wrecs;
  // Mesh walls: world bounding boxes once per rebuild; the exact mesh distance only for particles near them.
  std::vector<Vec3> mesh_lo(walls.size(), Vec3::Zero()), mesh_hi(walls.size(), Vec3::Zero());
  for (std::size_t w = 0; w < walls.size(); ++w)
    if (walls[w].shape == WallShape::Mesh) mesh_bounds(walls[w], mesh_lo[w], mesh_hi[w]);
  // By threads over their particles into parts, joined in range order (the serial list), as the pair list.
  std::vector<WallList>& wall_parts = scratch_.wall_parts;
  wall_parts.resize(static_cast<std::size_t>(T));
  std::vector<std::size_t> wall_offset(static_cast<std::size_t>(T) + 1, 0);
#pragma omp parallel num_threads(T) if (T > 1 && n >= kParallelIntegrationMin)
  {
  const auto tid = static_cast<std::size_t>(omp_get_thread_num()), nt = static_cast<std::size_t>(omp_get_num_threads());
  const auto [i0, i1] = this_thread_particles(force_scratch, n);
  WallList& out = tid == 0 ? nw : wall_parts[tid];
  if (tid > 0) out.particle.clear(), out.wall.clear(), out.touching.clear(), out.history.clear();
  for (std::size_t i = i0; i < i1; ++i) {
    const double cut = p.radius_m[i] + max_interaction_range_m + settings.skin_m;
    for (std::size_t w = 0; w < walls.size(); ++w) {
      if (walls[w].shape == WallShape::Mesh) {
        const Vec3& x = p.position_m[i];
        const Vec3 out_of_box = (mesh_lo[w] - x).cwiseMax(x - mesh_hi[w]).cwiseMax(0.0);  // distance vector to the box
        if (out_of_box.squaredNorm() >= cut * cut) continue;
        double dist;
        Vec3 nrm;
        if (mesh_closest(walls[w], x, dist, nrm) && dist >= cut) continue;
      } else if (wall_distance(walls[w], p.position_m[i]) >= cut) {
        continue;
      }
      ContactHistory h{};
      std::uint8_t touching = 0;
      for (std::int32_t r = rstart[i]; r < rstart[i + 1]; ++r) {
        const HistoryRecord& rec = wrecs[static_cast<std::size_t>(ridx[static_cast<std::size_t>(r)])];
        if (rec.partner != static_cast<std::int64_t>(w)) continue;
        h = rec.history;
        touching = 1;
        break;
      }
      out.particle.push_back(static_cast<std::int32_t>(i));
      out.wall.push_back(static_cast<std::int32_t>(w));
      out.touching.push_back(touching);
      out.history.push_back(h);
    }
  }
  wall_offset[tid + 1] = out.size();
#pragma omp barrier
#pragma omp single
  {
    for (std::size_t t = 0; t < nt; ++t) wall_offset[t + 1] += wall_offset[t];
    nw.particle.resize(wall_offset[nt]);  // thread 0's part is already in place
    nw.wall.resize(wall_offset[nt]);
    nw.touching.resize(wall_offset[nt]);
    nw.history.resize(wall_offset[nt]);
  }  // implicit barrier
  if (tid > 0) {
    const auto base = static_cast<std::ptrdiff_t>(wall_offset[tid]);
    std::copy(out.particle.begin(), out.particle.end(), nw.particle.begin() + base);
    std::copy(out.wall.begin(), out.wall.end(), nw.wall.begin() + base);
    std::copy(out.touching.begin(), out.touching.end(), nw.touching.begin() + base);
    std::copy(out.history.begin(), out.history.end(), nw.history.begin() + base);
  }
  }  // omp parallel
  std::swap(wall_contacts, nw);
}

void System::rebuild_neighbours() {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = particles.size();
  std::vector<std::int8_t> turns;
  wrap_(turns);  // and the domain check
  // 1. Collect the live histories keyed by ids, when the indices are about to change (a re-sort, step 2). Else the
  // carry-over (step 5) reads them from the old list itself: the particles keep their indices and ids, so a pair
  // keeps its owner (the smaller id) and is found among its owner's old entries by j. That saves this collection
  // and the grouping in 9 of 10 rebuilds (bench/history.md, "One region for many steps, and the rebuild").
  const bool resort = n > 0 && settings.resort_every_rebuilds > 0 && rebuild_count % settings.resort_every_rebuilds == 0;
  const std::size_t old_n = pairs.first.empty() ? 0 : pairs.first.size() - 1;
  const int T = std::max(1, threads);
  if (resort) collect_pair_histories_(turns, T, old_n);
  collect_wall_histories_(turns);

  double r_max = 0.0;
  for (double r : particles.radius_m) r_max = std::max(r_max, r);
  const double reach = 2.0 * r_max + max_interaction_range_m + settings.skin_m;  // list cutoff for any pair
  for (int d = 0; d < 3; ++d)
    if (periodicity.periodic[d] && periodicity.hi[d] - periodicity.lo[d] <= 2.0 * reach)
      throw std::invalid_argument("periodic length in dim " + std::to_string(d) + " must exceed twice the neighbour cutoff");

  if (resort) sort_by_cells_(reach);                         // 2.
  const detail::CellGrid g = bin_entries_(reach, T);         // 3.
  search_pairs_(g, r_max, T);                                // 4.
  carry_pair_histories_(resort, turns, old_n, T);            // 5.
  find_wall_candidates_(T);                                  // 6.

  wall_point_at_build_m_.resize(walls.size());
  wall_orientation_at_build_.resize(walls.size());
  for (std::size_t w = 0; w < walls.size(); ++w) {
    wall_point_at_build_m_[w] = walls[w].point_m;
    wall_orientation_at_build_[w] = walls[w].mesh_orientation;
  }
  if (resort) find_driven_particles();  // their indices changed
  max_displacement2_m2_ = 0.0;
  record_valid = false;
  ++rebuild_count;
  rebuild_wall_time_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
}

double System::kinetic_energy_J() const {
  const Particles& p = particles;
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    e += 0.5 * p.mass_kg[i] * p.velocity_m_s[i].squaredNorm() +
         0.5 / p.inv_inertia_1_kgm2[i] * p.angular_velocity_rad_s[i].squaredNorm();
  return e;
}

Vec3 System::linear_momentum_kg_m_s() const {
  Vec3 m = Vec3::Zero();
  for (std::size_t i = 0; i < particles.size(); ++i) m += particles.mass_kg[i] * particles.velocity_m_s[i];
  return m;
}

Vec3 System::angular_momentum_kg_m2_s(const Vec3& c) const {
  const Particles& p = particles;
  Vec3 L = Vec3::Zero();
  for (std::size_t i = 0; i < p.size(); ++i)
    L += p.mass_kg[i] * (p.position_m[i] - c).cross(p.velocity_m_s[i]) + p.angular_velocity_rad_s[i] / p.inv_inertia_1_kgm2[i];
  return L;
}

double System::coordination_number() const {
  const Particles& p = particles;
  if (p.size() == 0 || pairs.first.size() != p.size() + 1) return 0.0;
  std::size_t touching = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::int32_t k = pairs.first[i]; k < pairs.first[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(pairs.j[static_cast<std::size_t>(k)]);
      const Vec3 xj = images_[pairs.image[static_cast<std::size_t>(k)]].apply(p.position_m[j]);
      const double rs = p.radius_m[i] + p.radius_m[j];
      if ((p.position_m[i] - xj).squaredNorm() < rs * rs) ++touching;
    }
  return 2.0 * static_cast<double>(touching) / static_cast<double>(p.size());
}

std::vector<ContactView> System::contacts() const {
  std::vector<ContactView> out;
  if (!record_valid) return out;
  for (std::size_t i = 0; i + 1 < pairs.first.size(); ++i)
    for (std::int32_t kk = pairs.first[i]; kk < pairs.first[i + 1]; ++kk) {
      const auto k = static_cast<std::size_t>(kk);
      if (!pairs.touching[k]) continue;
      out.push_back({static_cast<std::int32_t>(i), pairs.j[k], pairs.image[k], record.normal_force_N[k],
                     record.tangential_force_N[k], record.overlap_m[k], record.force_on_i_N[k]});
    }
  return out;
}

}  // namespace rstdem::dem
