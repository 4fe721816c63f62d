#pragma once
// One pair of equal spheres driven through a prescribed normal overlap history, with the engine's own law code
// (ContactLaw::compute). Backs `rstdem contact` and the comparison with LIGGGHTS (docs/contact-models.md §9).
#include <string>
#include <vector>

#include "rstdem/dem/material.hpp"

namespace rstdem::dem::contact {

struct OverlapSample {
  double time_s = 0.0;
  double overlap_m = 0.0;
};

struct OverlapPathRow {
  double time_s = 0.0;
  double overlap_m = 0.0;
  double normal_force_N = 0.0;     ///< > 0 repulsive
  double plastic_overlap_m = 0.0;  ///< EEPA delta_p (0 for Hertz and after separation)
};

/// Read a CSV with a header naming at least the columns time_s and overlap_m (any order, ',' separated,
/// '#' comment lines). Times must increase strictly. Throws InputError with file/line/column.
std::vector<OverlapSample> read_overlap_path_csv(const std::string& path);

/// Drive the pair. `material` is model scale (after coarse_grain), `radius_m` the sphere radius. The overlap rate
/// of sample i is the backward difference (delta_i - delta_{i-1})/(t_i - t_{i-1}) (forward difference for the
/// first sample), i.e. what an engine's relative velocity would be along a piecewise-linear path; with
/// `damping = false` the restitution is set to 1, which removes the dashpot and gives the static curve.
/// The contact exists while overlap > 0 (core laws have no range); at overlap <= 0 the force is 0 and the
/// history is reset, as the engine does.
std::vector<OverlapPathRow> drive_overlap_path(const Material& material, const ContactOptions& options, double radius_m,
                                               const std::vector<OverlapSample>& path, bool damping);

void write_overlap_path_csv(const std::string& path, const std::vector<OverlapPathRow>& rows);

}  // namespace rstdem::dem::contact
