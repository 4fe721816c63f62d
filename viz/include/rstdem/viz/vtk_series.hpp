#pragma once
// VTK XML output for ParaView: one .vtp per frame and kind (particles, contacts, walls) and one .pvd
// collection per kind that lists every frame with its time. Files are written by VTK's XML writers
// (binary, zlib-compressed, 64-bit headers).
#include <vtkSmartPointer.h>

#include <filesystem>
#include <string>
#include <vector>

#include "rstdem/viz/frames.hpp"

class vtkPolyData;

namespace rstdem::viz {

/// Writes a time series. Typical use (replay, every N steps):
///   VtkSeriesWriter vtk(out_dir, "run");
///   vtk.write(t, particles, &contacts, &walls);   // contacts / walls may be nullptr
/// After each write the .pvd files are complete and valid (rewritten via a temporary file and rename), so a
/// run killed at any point leaves a series ParaView can open. Not thread-safe; one writer per series.
class VtkSeriesWriter {
public:
  /// Creates out_dir. prefix names the files: PREFIX_particles.pvd, PREFIX_particles_000012.vtp, ...
  /// Existing .pvd files of the same prefix are replaced (a new series starts).
  VtkSeriesWriter(std::filesystem::path out_dir, std::string prefix);

  /// Append one frame at simulation time time_s (s). Returns the frame index (0, 1, ...).
  /// Throws std::invalid_argument for inconsistent array lengths, std::runtime_error for I/O failures.
  std::size_t write(double time_s, const ParticleFrame& particles, const ContactFrame* contacts = nullptr,
                    const WallFrame* walls = nullptr);

  std::size_t frames() const { return times_.size(); }
  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path pvd(const std::string& kind) const;  ///< kind: "particles", "contacts", "walls"

private:
  struct Entry {
    double time_s;
    std::string file;  // relative to dir_
  };
  void write_pvd(const std::string& kind, const std::vector<Entry>& entries) const;
  std::filesystem::path dir_;
  std::string prefix_;
  std::vector<double> times_;
  std::vector<Entry> particles_, contacts_, walls_;
};

// Conversions (also usable without the series writer, e.g. for a one-off checkpoint export).
/// Point data: radius_m, velocity_m_s, angular_velocity_rad_s, force_N, coordination, stress_Pa (6 comps: xx yy zz
/// xy yz xz), mean_stress_Pa, von_mises_stress_Pa, plastic_overlap_m, displacement_m, displacement_magnitude_m, id.
/// Field data: time_s, stage. One vertex cell per particle.
vtkSmartPointer<vtkPolyData> particles_to_polydata(const ParticleFrame& f, double time_s);
/// Lines from particle i's centre to particle j's centre (when the pair straddles a periodic boundary, to the
/// mirror of centre i through the contact point instead). Cell data: normal_force_N, tangential_force_N,
/// normal_force_magnitude_N, tangential_force_magnitude_N, overlap_m, id_i, id_j, contact_point_m.
vtkSmartPointer<vtkPolyData> contacts_to_polydata(const ContactFrame& c, const ParticleFrame& p, double time_s);
/// All walls in one surface; cell data wall_index, force_N, torque_N_m (the wall's resultant on every cell of it).
/// Field data wall_names (index order).
vtkSmartPointer<vtkPolyData> walls_to_polydata(const WallFrame& w, double time_s);

/// Write any polydata as binary, zlib-compressed VTK XML (.vtp). Throws std::runtime_error on failure.
void write_vtp(vtkPolyData* data, const std::filesystem::path& file);
/// Read a particle .vtp written by particles_to_polydata back into a frame (arrays absent in the file stay
/// empty). Throws std::runtime_error when the file cannot be read or has no radius_m array.
ParticleFrame read_particle_frame(const std::filesystem::path& vtp, double* time_s = nullptr);
}  // namespace rstdem::viz
