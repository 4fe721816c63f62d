#include "rstdem/dem/contact/overlap_path.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "rstdem/common/error.hpp"
#include "rstdem/common/text.hpp"
#include "rstdem/dem/contact/law.hpp"

namespace rstdem::dem::contact {
namespace {


template <class Law>
std::vector<OverlapPathRow> drive(const typename Law::Params& params, double radius_m, double mass_kg,
                                  const std::vector<OverlapSample>& path) {
  std::vector<OverlapPathRow> rows;
  rows.reserve(path.size());
  ContactHistory history;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1, b = i == 0 ? std::min<std::size_t>(1, path.size() - 1) : i;
    const double dt = path[b].time_s - path[a].time_s;
    const double rate = dt > 0 ? (path[b].overlap_m - path[a].overlap_m) / dt : 0.0;
    PairKinematics k;
    k.normal = Vec3::UnitZ();
    k.overlap_m = path[i].overlap_m;
    k.overlap_rate_m_s = rate;
    k.rel_velocity_m_s = Vec3(0, 0, -rate);
    k.radius_i_m = k.radius_j_m = radius_m;
    k.eff_radius_m = radius_m / 2;
    k.eff_mass_kg = mass_kg / 2;
    k.dt_s = dt;
    OverlapPathRow row{path[i].time_s, path[i].overlap_m, 0.0, 0.0};
    if (k.overlap_m > -Law::interaction_range_m(params, radius_m, radius_m)) {
      row.normal_force_N = Law::compute(params, k, history).normal_force_N;
      row.plastic_overlap_m = history.plastic_overlap_m;
    } else {
      history = {};
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

std::vector<OverlapSample> read_overlap_path_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open overlap path");
  std::string line;
  long number = 0;
  int time_col = -1, overlap_col = -1;
  std::vector<OverlapSample> samples;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const auto cells = split_trimmed(line, ',');
    if (time_col < 0) {
      for (std::size_t c = 0; c < cells.size(); ++c) {
        if (cells[c] == "time_s") time_col = static_cast<int>(c);
        if (cells[c] == "overlap_m") overlap_col = static_cast<int>(c);
      }
      if (time_col < 0 || overlap_col < 0)
        throw InputError(path, number, "", "header must name the columns time_s and overlap_m");
      continue;
    }
    const std::size_t need = static_cast<std::size_t>(std::max(time_col, overlap_col)) + 1;
    if (cells.size() < need) throw InputError(path, number, "", "expected at least " + std::to_string(need) + " columns");
    OverlapSample s{parse_double(cells[time_col], path, number, "time_s"),
                    parse_double(cells[overlap_col], path, number, "overlap_m")};
    if (!samples.empty() && !(s.time_s > samples.back().time_s))
      throw InputError(path, number, "time_s", "times must increase strictly");
    samples.push_back(s);
  }
  if (samples.empty()) throw InputError(path, number, "", "no samples");
  return samples;
}

std::vector<OverlapPathRow> drive_overlap_path(const Material& material, const ContactOptions& options, double radius_m,
                                               const std::vector<OverlapSample>& path, bool damping) {
  Material m = material;
  if (!damping) m.restitution = 1.0;
  const double mass = m.density_kg_m3 * 4.0 / 3.0 * M_PI * radius_m * radius_m * radius_m;
  // Normal force only: the rolling model does not act on a purely normal path, so the rolling-free law is used.
  if (options.normal_model == NormalModel::eepa)
    return drive<EepaMindlin>(make_particle_params<EepaMindlin>(m, options), radius_m, mass, path);
  return drive<HertzMindlin>(make_particle_params<HertzMindlin>(m, options), radius_m, mass, path);
}

void write_overlap_path_csv(const std::string& path, const std::vector<OverlapPathRow>& rows) {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "w"), &std::fclose);
  if (!f) throw InputError(path, 0, "", "cannot write output");
  std::fprintf(f.get(), "time_s,overlap_m,normal_force_N,plastic_overlap_m\n");
  for (const auto& r : rows)
    std::fprintf(f.get(), "%.17g,%.17g,%.17g,%.17g\n", r.time_s, r.overlap_m, r.normal_force_N, r.plastic_overlap_m);
  if (std::ferror(f.get())) throw InputError(path, 0, "", "write failed");
}

}  // namespace rstdem::dem::contact
