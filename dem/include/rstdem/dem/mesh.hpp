#pragma once
// Triangle-mesh walls (WallShape::Mesh): sphere-triangle closest points and builders for boxes and the ring
// shear cell's radial bars.
//
//   Wall bars = make_radial_bars(Vec3::Zero(), 4, 0.05, 0.1, 0.0, 2e-3, 3e-3, 0.0, std::numbers::pi / 2);
//   bars.angular_velocity_rad_s = {0, 0, omega};     // rotates with the bottom ring (about point_m)
//   s.add_wall(bars);                                // or: bars.servo = true; servo_* as for planes
//
// Contact model: one contact per (particle, mesh wall), at the point of the mesh closest to the sphere centre
// (the minimum over the triangles of Ericson's closest point, face / edge / vertex). A sphere over the shared
// edge or vertex of several triangles therefore gets one force, continuous across the edge (on a flat mesh it
// equals the plane's), and the WallList keeps one history per (particle, wall). Consequence: a sphere touching
// two separate parts of one mesh at once (wedged between two bars closer than a diameter) feels only the
// nearer one; such parts belong in separate mesh walls.
#include <vector>

#include "rstdem/dem/system.hpp"

namespace rstdem::dem {

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5: Voronoi regions of
/// the vertices, then of the edges, else the face via barycentric coordinates).
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// Body -> world rotation of a mesh wall.
inline Mat3 mesh_rotation(const Wall& w) { return w.mesh_orientation.toRotationMatrix(); }

/// Distance from x (world) to the mesh surface and the unit normal from the closest point towards x.
/// Returns false when x lies on the surface (no defined normal) or the mesh is empty.
bool mesh_closest(const Wall& w, const Vec3& x, double& distance_m, Vec3& normal);

/// World-frame axis-aligned bounding box of the mesh's current vertices.
void mesh_bounds(const Wall& w, Vec3& lo, Vec3& hi);

/// The 12 triangles (outward winding) of a box with the given centre, half extents along its own axes and
/// orientation (columns of `rotation` = the box axes), in whatever frame centre and rotation are given.
std::vector<Triangle> make_box_mesh(const Vec3& centre, const Vec3& half_extents, const Mat3& rotation = Mat3::Identity());

/// Two triangles of the rectangle centre +- half_u +- half_v (half_u, half_v: half edge vectors); shared
/// diagonal from centre - half_u - half_v to centre + half_u + half_v.
std::vector<Triangle> make_rect_mesh(const Vec3& centre, const Vec3& half_u, const Vec3& half_v);

/// A mesh wall with point_m = `point_m` and the given triangles (body frame relative to point_m).
Wall make_mesh_wall(const Vec3& point_m, std::vector<Triangle> triangles, std::int32_t material = 0);

/// Radial bars about the z axis through `axis_point`: n_bars boxes spanning radii [r_inner, r_outer], of
/// height bar_height from z_base (world z) upwards and tangential width bar_width, centred at the angles
/// sector_start + (k + 1/2) sector_angle / n_bars. One mesh wall with point_m = axis_point (so its spin is
/// about the cell axis) and normal +z (the servo direction of a lid; flip it for bars hanging from a lid).
Wall make_radial_bars(const Vec3& axis_point, int n_bars, double r_inner, double r_outer, double z_base,
                      double bar_height, double bar_width, double sector_start_rad, double sector_angle_rad,
                      std::int32_t material = 0);

}  // namespace rstdem::dem
