// VTK XML frames (.vtp) and .pvd collections for ParaView.
#include "rstdem/common/text.hpp"
#include "rstdem/viz/vtk_series.hpp"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkStringArray.h>
#include <vtkTypeInt64Array.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <unordered_map>

namespace fs = std::filesystem;

namespace rstdem::viz {

namespace {

template <class V>
void check_len(const V& v, std::size_t n, const char* what, const char* frame) {
  if (!v.empty() && v.size() != n)
    throw std::invalid_argument(std::string(frame) + ": " + what + " has " + std::to_string(v.size()) +
                                " entries, expected 0 or " + std::to_string(n));
}

vtkSmartPointer<vtkDoubleArray> vec_array(const char* name, const std::vector<Vec3>& v) {
  auto a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(name);
  a->SetNumberOfComponents(3);
  a->SetNumberOfTuples(static_cast<vtkIdType>(v.size()));
  for (std::size_t k = 0; k < v.size(); ++k) a->SetTypedTuple(static_cast<vtkIdType>(k), v[k].data());
  return a;
}

vtkSmartPointer<vtkDoubleArray> scalar_array(const char* name, const std::vector<double>& v) {
  auto a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(name);
  a->SetNumberOfTuples(static_cast<vtkIdType>(v.size()));
  for (std::size_t k = 0; k < v.size(); ++k) a->SetValue(static_cast<vtkIdType>(k), v[k]);
  return a;
}

vtkSmartPointer<vtkTypeInt64Array> id_array(const char* name, const std::vector<std::int64_t>& v) {
  auto a = vtkSmartPointer<vtkTypeInt64Array>::New();
  a->SetName(name);
  a->SetNumberOfTuples(static_cast<vtkIdType>(v.size()));
  for (std::size_t k = 0; k < v.size(); ++k) a->SetValue(static_cast<vtkIdType>(k), v[k]);
  return a;
}

double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

void add_field_data(vtkPolyData* pd, double time_s, const std::string& stage) {
  vtkNew<vtkDoubleArray> t;
  t->SetName("time_s");
  t->InsertNextValue(time_s);
  pd->GetFieldData()->AddArray(t);
  // ParaView shows TimeValue in its time toolbar for a single file too.
  vtkNew<vtkDoubleArray> tv;
  tv->SetName("TimeValue");
  tv->InsertNextValue(time_s);
  pd->GetFieldData()->AddArray(tv);
  if (!stage.empty()) {
    vtkNew<vtkStringArray> s;
    s->SetName("stage");
    s->InsertNextValue(stage);
    pd->GetFieldData()->AddArray(s);
  }
}

std::string xml_escape(const std::string& s) { return markup_escape(s); }

}  // namespace

void ParticleFrame::validate() const {
  const std::size_t n = positions.size();
  if (radii.size() != n)
    throw std::invalid_argument("ParticleFrame: radii has " + std::to_string(radii.size()) + " entries, positions " +
                                std::to_string(n));
  check_len(ids, n, "ids", "ParticleFrame");
  check_len(velocities, n, "velocities", "ParticleFrame");
  check_len(angular_velocities, n, "angular_velocities", "ParticleFrame");
  check_len(forces, n, "forces", "ParticleFrame");
  check_len(coordination, n, "coordination", "ParticleFrame");
  check_len(stress, n, "stress", "ParticleFrame");
  check_len(plastic_overlap, n, "plastic_overlap", "ParticleFrame");
  check_len(displacement, n, "displacement", "ParticleFrame");
}

void ContactFrame::validate() const {
  const std::size_t n = i.size();
  if (j.size() != n) throw std::invalid_argument("ContactFrame: i and j differ in length");
  check_len(positions, n, "positions", "ContactFrame");
  check_len(normal_force, n, "normal_force", "ContactFrame");
  check_len(tangential_force, n, "tangential_force", "ContactFrame");
  check_len(overlap, n, "overlap", "ContactFrame");
}

vtkSmartPointer<vtkPolyData> particles_to_polydata(const ParticleFrame& f, double time_s) {
  f.validate();
  const std::size_t n = f.size();
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(static_cast<vtkIdType>(n));
  for (std::size_t k = 0; k < n; ++k) pts->SetPoint(static_cast<vtkIdType>(k), f.positions[k].data());
  pd->SetPoints(pts);
  // Vertex cells so that every ParaView filter (and "Points" representation) sees the particles.
  vtkNew<vtkCellArray> verts;
  for (std::size_t k = 0; k < n; ++k) {
    const vtkIdType id = static_cast<vtkIdType>(k);
    verts->InsertNextCell(1, &id);
  }
  pd->SetVerts(verts);
  vtkPointData* d = pd->GetPointData();
  std::vector<std::int64_t> ids = f.ids;
  if (ids.empty())
    for (std::size_t k = 0; k < n; ++k) ids.push_back(static_cast<std::int64_t>(k));
  d->AddArray(id_array("id", ids));
  d->AddArray(scalar_array("radius_m", f.radii));
  d->SetActiveScalars("radius_m");
  if (!f.velocities.empty()) d->AddArray(vec_array("velocity_m_s", f.velocities));
  if (!f.angular_velocities.empty()) d->AddArray(vec_array("angular_velocity_rad_s", f.angular_velocities));
  if (!f.forces.empty()) d->AddArray(vec_array("force_N", f.forces));
  if (!f.coordination.empty()) {
    vtkNew<vtkIntArray> c;
    c->SetName("coordination");
    c->SetNumberOfTuples(static_cast<vtkIdType>(n));
    for (std::size_t k = 0; k < n; ++k) c->SetValue(static_cast<vtkIdType>(k), f.coordination[k]);
    d->AddArray(c);
  }
  if (!f.stress.empty()) {
    vtkNew<vtkDoubleArray> s;
    s->SetName("stress_Pa");
    s->SetNumberOfComponents(6);  // VTK's symmetric-tensor layout: XX YY ZZ XY YZ XZ
    const char* comp[] = {"XX", "YY", "ZZ", "XY", "YZ", "XZ"};
    for (int c = 0; c < 6; ++c) s->SetComponentName(c, comp[c]);
    s->SetNumberOfTuples(static_cast<vtkIdType>(n));
    std::vector<double> mean(n), vm(n);
    for (std::size_t k = 0; k < n; ++k) {
      const auto& t = f.stress[k];
      s->SetTypedTuple(static_cast<vtkIdType>(k), t.data());
      mean[k] = (t[0] + t[1] + t[2]) / 3;
      vm[k] = std::sqrt(0.5 * ((t[0] - t[1]) * (t[0] - t[1]) + (t[1] - t[2]) * (t[1] - t[2]) +
                               (t[2] - t[0]) * (t[2] - t[0])) +
                        3 * (t[3] * t[3] + t[4] * t[4] + t[5] * t[5]));
    }
    d->AddArray(s);
    d->AddArray(scalar_array("mean_stress_Pa", mean));
    d->AddArray(scalar_array("von_mises_stress_Pa", vm));
  }
  if (!f.plastic_overlap.empty()) d->AddArray(scalar_array("plastic_overlap_m", f.plastic_overlap));
  if (!f.displacement.empty()) {
    d->AddArray(vec_array("displacement_m", f.displacement));
    std::vector<double> mag(n);
    for (std::size_t k = 0; k < n; ++k) mag[k] = norm(f.displacement[k]);
    d->AddArray(scalar_array("displacement_magnitude_m", mag));
  }
  add_field_data(pd, time_s, f.stage);
  return pd;
}

vtkSmartPointer<vtkPolyData> contacts_to_polydata(const ContactFrame& c, const ParticleFrame& p, double time_s) {
  c.validate();
  p.validate();
  std::unordered_map<std::int64_t, std::size_t> index;
  for (std::size_t k = 0; k < p.size(); ++k) index[p.ids.empty() ? static_cast<std::int64_t>(k) : p.ids[k]] = k;
  auto lookup = [&](std::int64_t id) {
    auto it = index.find(id);
    if (it == index.end())
      throw std::invalid_argument("ContactFrame: particle id " + std::to_string(id) + " not in the ParticleFrame");
    return it->second;
  };
  const std::size_t n = c.size();
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  vtkNew<vtkCellArray> lines;
  std::vector<double> fn_mag(n), ft_mag(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t a = lookup(c.i[k]), b = lookup(c.j[k]);
    Vec3 pa = p.positions[a], pb = p.positions[b];
    const Vec3 d{pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    // Particles in contact are at most r_i + r_j apart; farther means j is the periodic image, so draw the
    // branch through the contact point instead of a line across the whole cell.
    if (!c.positions.empty() && norm(d) > 1.5 * (p.radii[a] + p.radii[b]))
      for (int q = 0; q < 3; ++q) pb[q] = 2 * c.positions[k][q] - pa[q];
    const vtkIdType ids[2] = {pts->InsertNextPoint(pa.data()), pts->InsertNextPoint(pb.data())};
    lines->InsertNextCell(2, ids);
    fn_mag[k] = c.normal_force.empty() ? 0 : norm(c.normal_force[k]);
    ft_mag[k] = c.tangential_force.empty() ? 0 : norm(c.tangential_force[k]);
  }
  pd->SetPoints(pts);
  pd->SetLines(lines);
  vtkCellData* cd = pd->GetCellData();
  cd->AddArray(id_array("id_i", c.i));
  cd->AddArray(id_array("id_j", c.j));
  if (!c.positions.empty()) cd->AddArray(vec_array("contact_point_m", c.positions));
  if (!c.normal_force.empty()) {
    cd->AddArray(vec_array("normal_force_N", c.normal_force));
    cd->AddArray(scalar_array("normal_force_magnitude_N", fn_mag));
    cd->SetActiveScalars("normal_force_magnitude_N");
  }
  if (!c.tangential_force.empty()) {
    cd->AddArray(vec_array("tangential_force_N", c.tangential_force));
    cd->AddArray(scalar_array("tangential_force_magnitude_N", ft_mag));
  }
  if (!c.overlap.empty()) cd->AddArray(scalar_array("overlap_m", c.overlap));
  add_field_data(pd, time_s, p.stage);
  return pd;
}

vtkSmartPointer<vtkPolyData> walls_to_polydata(const WallFrame& w, double time_s) {
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  vtkNew<vtkCellArray> polys;
  vtkNew<vtkIntArray> wall_index;
  wall_index->SetName("wall_index");
  std::vector<Vec3> force, torque;
  std::vector<double> fmag;
  vtkNew<vtkStringArray> names;
  names->SetName("wall_names");
  for (std::size_t k = 0; k < w.walls.size(); ++k) {
    const auto& s = w.walls[k];
    names->InsertNextValue(s.name);
    const vtkIdType base = pts->GetNumberOfPoints();
    for (const auto& v : s.vertices) pts->InsertNextPoint(v.data());
    for (const auto& poly : s.polygons) {
      if (poly.size() < 3) throw std::invalid_argument("WallFrame: wall '" + s.name + "' has a polygon with < 3 vertices");
      std::vector<vtkIdType> ids;
      for (auto v : poly) {
        if (v < 0 || static_cast<std::size_t>(v) >= s.vertices.size())
          throw std::invalid_argument("WallFrame: wall '" + s.name + "' polygon index " + std::to_string(v) +
                                      " out of range");
        ids.push_back(base + v);
      }
      polys->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
      wall_index->InsertNextValue(static_cast<int>(k));
      force.push_back(s.force);
      torque.push_back(s.torque);
      fmag.push_back(norm(s.force));
    }
  }
  pd->SetPoints(pts);
  pd->SetPolys(polys);
  vtkCellData* cd = pd->GetCellData();
  cd->AddArray(wall_index);
  cd->AddArray(vec_array("force_N", force));
  cd->AddArray(scalar_array("force_magnitude_N", fmag));
  cd->AddArray(vec_array("torque_N_m", torque));
  pd->GetFieldData()->AddArray(names);
  add_field_data(pd, time_s, "");
  return pd;
}

void write_vtp(vtkPolyData* data, const fs::path& file) {
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  // Write next to the target and rename: a reader (or a killed run) never sees a half-written frame.
  const fs::path tmp = file.string() + ".tmp";
  vtkNew<vtkXMLPolyDataWriter> w;
  w->SetFileName(tmp.string().c_str());
  w->SetInputData(data);
  w->SetDataModeToBinary();
  w->SetCompressorTypeToZLib();
  w->SetHeaderTypeToUInt64();
  if (!w->Write()) throw std::runtime_error("cannot write " + file.string());
  fs::rename(tmp, file);
}

ParticleFrame read_particle_frame(const fs::path& vtp, double* time_s) {
  if (!fs::exists(vtp)) throw std::runtime_error("no such file: " + vtp.string());
  vtkNew<vtkXMLPolyDataReader> r;
  r->SetFileName(vtp.string().c_str());
  r->Update();
  vtkPolyData* pd = r->GetOutput();
  vtkPointData* d = pd ? pd->GetPointData() : nullptr;
  if (!d || !d->GetArray("radius_m"))
    throw std::runtime_error(vtp.string() + ": not a particle frame (no point array radius_m)");
  ParticleFrame f;
  const vtkIdType n = pd->GetNumberOfPoints();
  auto vec = [&](const char* name, std::vector<Vec3>& out) {
    vtkDataArray* a = d->GetArray(name);
    if (!a || a->GetNumberOfComponents() != 3) return;
    out.resize(static_cast<std::size_t>(n));
    for (vtkIdType k = 0; k < n; ++k) a->GetTuple(k, out[static_cast<std::size_t>(k)].data());
  };
  auto sca = [&](const char* name, std::vector<double>& out) {
    vtkDataArray* a = d->GetArray(name);
    if (!a) return;
    out.resize(static_cast<std::size_t>(n));
    for (vtkIdType k = 0; k < n; ++k) out[static_cast<std::size_t>(k)] = a->GetComponent(k, 0);
  };
  f.positions.resize(static_cast<std::size_t>(n));
  for (vtkIdType k = 0; k < n; ++k) pd->GetPoint(k, f.positions[static_cast<std::size_t>(k)].data());
  sca("radius_m", f.radii);
  if (vtkDataArray* a = d->GetArray("id"))
    for (vtkIdType k = 0; k < n; ++k) f.ids.push_back(static_cast<std::int64_t>(a->GetComponent(k, 0)));
  vec("velocity_m_s", f.velocities);
  vec("angular_velocity_rad_s", f.angular_velocities);
  vec("force_N", f.forces);
  if (vtkDataArray* a = d->GetArray("coordination"))
    for (vtkIdType k = 0; k < n; ++k) f.coordination.push_back(static_cast<std::int32_t>(a->GetComponent(k, 0)));
  if (vtkDataArray* a = d->GetArray("stress_Pa"); a && a->GetNumberOfComponents() == 6) {
    f.stress.resize(static_cast<std::size_t>(n));
    for (vtkIdType k = 0; k < n; ++k) a->GetTuple(k, f.stress[static_cast<std::size_t>(k)].data());
  }
  sca("plastic_overlap_m", f.plastic_overlap);
  vec("displacement_m", f.displacement);
  vtkFieldData* fd = pd->GetFieldData();
  if (auto* s = vtkStringArray::SafeDownCast(fd->GetAbstractArray("stage")); s && s->GetNumberOfValues() > 0)
    f.stage = s->GetValue(0);
  if (time_s) {
    vtkDataArray* t = fd->GetArray("time_s");
    *time_s = t && t->GetNumberOfTuples() > 0 ? t->GetComponent(0, 0) : std::nan("");
  }
  return f;
}

VtkSeriesWriter::VtkSeriesWriter(fs::path out_dir, std::string prefix) : dir_(std::move(out_dir)), prefix_(std::move(prefix)) {
  if (prefix_.empty() || prefix_.find('/') != std::string::npos)
    throw std::invalid_argument("VtkSeriesWriter: prefix must be a non-empty file-name part, got '" + prefix_ + "'");
  fs::create_directories(dir_);
  for (const char* kind : {"particles", "contacts", "walls"}) fs::remove(pvd(kind));
}

fs::path VtkSeriesWriter::pvd(const std::string& kind) const { return dir_ / (prefix_ + "_" + kind + ".pvd"); }

std::size_t VtkSeriesWriter::write(double time_s, const ParticleFrame& particles, const ContactFrame* contacts,
                                   const WallFrame* walls) {
  if (!std::isfinite(time_s)) throw std::invalid_argument("VtkSeriesWriter::write: time is not finite");
  if (!times_.empty() && time_s < times_.back())
    throw std::invalid_argument("VtkSeriesWriter::write: time " + std::to_string(time_s) + " s before the previous frame");
  const std::size_t frame = times_.size();
  char num[32];
  std::snprintf(num, sizeof num, "_%06zu.vtp", frame);
  auto name = [&](const char* kind) { return prefix_ + "_" + kind + num; };
  // Convert everything first so a bad frame throws before any file of it is written.
  auto pp = particles_to_polydata(particles, time_s);
  auto cp = contacts ? contacts_to_polydata(*contacts, particles, time_s) : nullptr;
  auto wp = walls ? walls_to_polydata(*walls, time_s) : nullptr;
  write_vtp(pp, dir_ / name("particles"));
  particles_.push_back({time_s, name("particles")});
  if (cp) {
    write_vtp(cp, dir_ / name("contacts"));
    contacts_.push_back({time_s, name("contacts")});
  }
  if (wp) {
    write_vtp(wp, dir_ / name("walls"));
    walls_.push_back({time_s, name("walls")});
  }
  times_.push_back(time_s);
  write_pvd("particles", particles_);
  if (!contacts_.empty()) write_pvd("contacts", contacts_);
  if (!walls_.empty()) write_pvd("walls", walls_);
  return frame;
}

void VtkSeriesWriter::write_pvd(const std::string& kind, const std::vector<Entry>& entries) const {
  const fs::path target = pvd(kind);
  const fs::path tmp = target.string() + ".tmp";
  {
    std::ofstream o(tmp, std::ios::trunc);
    if (!o) throw std::runtime_error("cannot write " + tmp.string());
    o.precision(17);  // times must survive the round trip exactly
    o << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n";
    for (const auto& e : entries)
      o << "    <DataSet timestep=\"" << e.time_s << "\" group=\"\" part=\"0\" file=\"" << xml_escape(e.file)
        << "\"/>\n";
    o << "  </Collection>\n</VTKFile>\n";
    o.flush();
    if (!o) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, target);  // atomic on POSIX: the .pvd is always either the old or the new complete list
}

}  // namespace rstdem::viz
