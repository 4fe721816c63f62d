#pragma once
// Plain per-frame state for VTK output: particles (SoA), contacts, walls. Filled by the DEM / replay code;
// this header depends on nothing DEM-related. SI units throughout.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rstdem::viz {

using Vec3 = std::array<double, 3>;

/// Particles of one frame, structure of arrays. positions and radii are required; every other array is either
/// empty (not written) or has one entry per particle.
struct ParticleFrame {
  std::vector<std::int64_t> ids;             ///< empty: ids = 0..n-1
  std::vector<Vec3> positions;               ///< m
  std::vector<double> radii;                 ///< m
  std::vector<Vec3> velocities;              ///< m/s
  std::vector<Vec3> angular_velocities;      ///< rad/s
  std::vector<Vec3> forces;                  ///< N, total contact + body force
  std::vector<std::int32_t> coordination;    ///< number of contacts
  std::vector<std::array<double, 6>> stress; ///< Pa, per-particle stress tensor xx, yy, zz, xy, yz, xz
  std::vector<double> plastic_overlap;       ///< m, largest plastic overlap among the particle's contacts
  std::vector<Vec3> displacement;            ///< m, since the start of the current stage (shear bands)
  std::string stage;                         ///< e.g. "preshear", "shear"; stored as field data
  std::size_t size() const { return positions.size(); }
  /// Throws std::invalid_argument naming the first array whose length is neither 0 nor size().
  void validate() const;
};

/// Contacts of one frame; one entry per contact.
struct ContactFrame {
  std::vector<std::int64_t> i, j;            ///< particle ids (ParticleFrame::ids, or indices if those are empty)
  std::vector<Vec3> positions;               ///< m, contact point
  std::vector<Vec3> normal_force;            ///< N
  std::vector<Vec3> tangential_force;        ///< N
  std::vector<double> overlap;               ///< m
  std::size_t size() const { return i.size(); }
  void validate() const;
};

/// One wall, lid or bar as a surface mesh with the resultant force the particles exert on it.
struct WallSurface {
  std::string name;                          ///< e.g. "lid", "bottom", "bar_3"
  std::vector<Vec3> vertices;                ///< m
  std::vector<std::vector<std::int64_t>> polygons;  ///< triangles or quads (vertex indices)
  Vec3 force{0, 0, 0};                       ///< N
  Vec3 torque{0, 0, 0};                      ///< N m, about the cell axis
};
struct WallFrame {
  std::vector<WallSurface> walls;
};

}  // namespace rstdem::viz
