// VTK XML frames read back with VTK's own reader: names, counts and values match what was written; the .pvd
// lists every frame with its time after each write.
#include <gtest/gtest.h>

#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkFieldData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkStringArray.h>
#include <vtkXMLPolyDataReader.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>

#include "rstdem/viz/vtk_series.hpp"
#include "scratch.hpp"

namespace fs = std::filesystem;
using namespace rstdem::viz;

namespace {

fs::path fresh_dir(const std::string& name) { return rstdem::test::fresh_scratch_dir("viz_" + name); }

ParticleFrame make_particles(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  ParticleFrame f;
  f.stage = "shear";
  for (std::size_t k = 0; k < n; ++k) {
    f.ids.push_back(static_cast<std::int64_t>(1000 + k));
    f.positions.push_back({u(rng) * 0.01, u(rng) * 0.01, 0.01 + u(rng) * 0.005});
    f.radii.push_back(1e-3 * (1.5 + 0.5 * u(rng)));
    f.velocities.push_back({u(rng), u(rng), u(rng)});
    f.angular_velocities.push_back({10 * u(rng), 10 * u(rng), 10 * u(rng)});
    f.forces.push_back({1e-3 * u(rng), 1e-3 * u(rng), 1e-3 * u(rng)});
    f.coordination.push_back(static_cast<std::int32_t>(k % 9));
    f.stress.push_back({100 * u(rng), 200 * u(rng), 300 * u(rng), 10 * u(rng), 20 * u(rng), 30 * u(rng)});
    f.plastic_overlap.push_back(1e-6 * (1 + u(rng)));
    f.displacement.push_back({1e-3 * u(rng), 1e-4 * u(rng), 0});
  }
  return f;
}

vtkSmartPointer<vtkPolyData> read(const fs::path& p) {
  vtkNew<vtkXMLPolyDataReader> r;
  r->SetFileName(p.string().c_str());
  r->Update();
  auto out = vtkSmartPointer<vtkPolyData>::New();
  out->DeepCopy(r->GetOutput());
  return out;
}

using rstdem::test::slurp;

std::vector<std::pair<double, std::string>> pvd_entries(const fs::path& p) {
  std::vector<std::pair<double, std::string>> out;
  const std::string text = slurp(p);
  const std::regex re(R"re(<DataSet timestep="([^"]+)"[^>]*file="([^"]+)")re");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
    out.emplace_back(std::stod((*it)[1]), (*it)[2]);
  return out;
}

}  // namespace

TEST(VtkSeries, ParticleFieldsRoundTrip) {
  const fs::path dir = fresh_dir("particles");
  const ParticleFrame f = make_particles(257, 1);
  VtkSeriesWriter w(dir, "run");
  w.write(0.125, f);
  const auto pd = read(dir / "run_particles_000000.vtp");
  ASSERT_EQ(pd->GetNumberOfPoints(), 257);
  EXPECT_EQ(pd->GetNumberOfVerts(), 257);
  vtkPointData* d = pd->GetPointData();
  for (const char* name : {"id", "radius_m", "velocity_m_s", "angular_velocity_rad_s", "force_N", "coordination",
                           "stress_Pa", "mean_stress_Pa", "von_mises_stress_Pa", "plastic_overlap_m",
                           "displacement_m", "displacement_magnitude_m"})
    ASSERT_NE(d->GetArray(name), nullptr) << name;
  EXPECT_EQ(d->GetArray("stress_Pa")->GetNumberOfComponents(), 6);
  for (vtkIdType k = 0; k < 257; ++k) {
    const auto i = static_cast<std::size_t>(k);
    double p[3];
    pd->GetPoint(k, p);
    for (int c = 0; c < 3; ++c) {
      EXPECT_DOUBLE_EQ(p[c], f.positions[i][c]);
      EXPECT_DOUBLE_EQ(d->GetArray("velocity_m_s")->GetComponent(k, c), f.velocities[i][c]);
      EXPECT_DOUBLE_EQ(d->GetArray("angular_velocity_rad_s")->GetComponent(k, c), f.angular_velocities[i][c]);
      EXPECT_DOUBLE_EQ(d->GetArray("force_N")->GetComponent(k, c), f.forces[i][c]);
      EXPECT_DOUBLE_EQ(d->GetArray("displacement_m")->GetComponent(k, c), f.displacement[i][c]);
    }
    for (int c = 0; c < 6; ++c) EXPECT_DOUBLE_EQ(d->GetArray("stress_Pa")->GetComponent(k, c), f.stress[i][c]);
    const auto& s = f.stress[i];
    EXPECT_NEAR(d->GetArray("mean_stress_Pa")->GetComponent(k, 0), (s[0] + s[1] + s[2]) / 3, 1e-12);
    EXPECT_DOUBLE_EQ(d->GetArray("radius_m")->GetComponent(k, 0), f.radii[i]);
    EXPECT_EQ(d->GetArray("id")->GetComponent(k, 0), static_cast<double>(f.ids[i]));
    EXPECT_EQ(d->GetArray("coordination")->GetComponent(k, 0), f.coordination[i]);
    EXPECT_DOUBLE_EQ(d->GetArray("plastic_overlap_m")->GetComponent(k, 0), f.plastic_overlap[i]);
    const auto& u = f.displacement[i];
    EXPECT_NEAR(d->GetArray("displacement_magnitude_m")->GetComponent(k, 0),
                std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), 1e-15);
  }
  // A pure shear stress state: von Mises = sqrt(3) * tau.
  ParticleFrame one;
  one.positions = {{0, 0, 0}};
  one.radii = {1e-3};
  one.stress = {{0, 0, 0, 100, 0, 0}};
  auto pd1 = particles_to_polydata(one, 0);
  EXPECT_NEAR(pd1->GetPointData()->GetArray("von_mises_stress_Pa")->GetComponent(0, 0), std::sqrt(3.0) * 100, 1e-9);
  EXPECT_NE(pd1->GetPointData()->GetArray("id"), nullptr);
  EXPECT_EQ(pd1->GetPointData()->GetArray("velocity_m_s"), nullptr);  // absent arrays are not written

  // Field data and the reader helper.
  auto* stage = vtkStringArray::SafeDownCast(pd->GetFieldData()->GetAbstractArray("stage"));
  ASSERT_NE(stage, nullptr);
  EXPECT_EQ(stage->GetValue(0), "shear");
  double t = 0;
  const ParticleFrame back = read_particle_frame(dir / "run_particles_000000.vtp", &t);
  EXPECT_DOUBLE_EQ(t, 0.125);
  EXPECT_EQ(back.ids, f.ids);
  EXPECT_EQ(back.radii, f.radii);
  EXPECT_EQ(back.displacement, f.displacement);
  EXPECT_EQ(back.stress, f.stress);
  EXPECT_EQ(back.coordination, f.coordination);
  EXPECT_EQ(back.stage, "shear");
  // Binary and compressed, as ParaView expects for large frames.
  const std::string text = slurp(dir / "run_particles_000000.vtp");
  EXPECT_NE(text.find("vtkZLibDataCompressor"), std::string::npos);
  EXPECT_EQ(text.find("format=\"ascii\""), std::string::npos);
}

TEST(VtkSeries, ContactsAndWalls) {
  const fs::path dir = fresh_dir("contacts");
  ParticleFrame p;
  p.ids = {7, 8, 9};
  p.positions = {{0, 0, 0}, {0.002, 0, 0}, {0.0995, 0, 0}};  // 9 is the periodic neighbour of 7 (cell 0.1 m)
  p.radii = {1e-3, 1e-3, 1e-3};
  ContactFrame c;
  c.i = {7, 7};
  c.j = {8, 9};
  c.positions = {{0.001, 0, 0}, {-0.00025, 0, 0}};
  c.normal_force = {{-0.01, 0, 0}, {0.02, 0, 0}};
  c.tangential_force = {{0, 0.003, 0.004}, {0, 0, 0}};
  c.overlap = {1e-5, 5e-4};
  WallFrame walls;
  walls.walls.push_back({"lid", {{0, 0, 0.02}, {0.1, 0, 0.02}, {0.1, 0.1, 0.02}, {0, 0.1, 0.02}}, {{0, 1, 2, 3}},
                         {0, 0, -3.5}, {0, 0, 0.1}});
  walls.walls.push_back({"bottom", {{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.1, 0}}, {{0, 1, 2}}, {0, 0, 3.4}, {0, 0, 0}});
  VtkSeriesWriter w(dir, "cell");
  w.write(0.5, p, &c, &walls);

  const auto cp = read(dir / "cell_contacts_000000.vtp");
  ASSERT_EQ(cp->GetNumberOfLines(), 2);
  vtkCellData* cd = cp->GetCellData();
  for (const char* name : {"id_i", "id_j", "contact_point_m", "normal_force_N", "tangential_force_N",
                           "normal_force_magnitude_N", "tangential_force_magnitude_N", "overlap_m"})
    ASSERT_NE(cd->GetArray(name), nullptr) << name;
  EXPECT_DOUBLE_EQ(cd->GetArray("normal_force_magnitude_N")->GetComponent(0, 0), 0.01);
  EXPECT_DOUBLE_EQ(cd->GetArray("tangential_force_magnitude_N")->GetComponent(0, 0), 0.005);
  EXPECT_DOUBLE_EQ(cd->GetArray("overlap_m")->GetComponent(1, 0), 5e-4);
  EXPECT_EQ(cd->GetArray("id_j")->GetComponent(1, 0), 9);
  // Line 0 joins the centres; line 1 (periodic pair) ends at the mirror of centre 7 through the contact point,
  // not across the cell.
  double a[3], b[3];
  cp->GetPoint(0, a);
  cp->GetPoint(1, b);
  EXPECT_DOUBLE_EQ(b[0], 0.002);
  cp->GetPoint(3, b);
  EXPECT_NEAR(b[0], -0.0005, 1e-15);

  const auto wp = read(dir / "cell_walls_000000.vtp");
  ASSERT_EQ(wp->GetNumberOfPolys(), 2);
  EXPECT_EQ(wp->GetNumberOfPoints(), 7);
  EXPECT_DOUBLE_EQ(wp->GetCellData()->GetArray("force_N")->GetComponent(0, 2), -3.5);
  EXPECT_DOUBLE_EQ(wp->GetCellData()->GetArray("force_N")->GetComponent(1, 2), 3.4);
  EXPECT_EQ(wp->GetCellData()->GetArray("wall_index")->GetComponent(1, 0), 1);
  auto* names = vtkStringArray::SafeDownCast(wp->GetFieldData()->GetAbstractArray("wall_names"));
  ASSERT_NE(names, nullptr);
  EXPECT_EQ(names->GetValue(0), "lid");
  EXPECT_EQ(names->GetValue(1), "bottom");
}

TEST(VtkSeries, PvdListsAllFramesAfterEveryWrite) {
  const fs::path dir = fresh_dir("pvd");
  VtkSeriesWriter w(dir, "run");
  const std::vector<double> times = {0.0, 0.001, 0.0025, 1.0 / 3.0};
  ContactFrame c;
  c.i = {1000};
  c.j = {1001};
  for (std::size_t k = 0; k < times.size(); ++k) {
    const ParticleFrame f = make_particles(20, static_cast<unsigned>(k));
    EXPECT_EQ(w.write(times[k], f, k % 2 ? &c : nullptr), k);
    // After each frame the collection is complete (a killed run leaves a valid .pvd) and lists every frame.
    const auto e = pvd_entries(w.pvd("particles"));
    ASSERT_EQ(e.size(), k + 1);
    for (std::size_t q = 0; q <= k; ++q) {
      EXPECT_DOUBLE_EQ(e[q].first, times[q]);
      EXPECT_TRUE(fs::exists(dir / e[q].second)) << e[q].second;
    }
    EXPECT_NE(slurp(w.pvd("particles")).find("</VTKFile>"), std::string::npos);
    EXPECT_FALSE(fs::exists(w.pvd("particles").string() + ".tmp"));
  }
  const auto ce = pvd_entries(w.pvd("contacts"));
  ASSERT_EQ(ce.size(), 2u);
  EXPECT_DOUBLE_EQ(ce[1].first, times[3]);
  EXPECT_FALSE(fs::exists(w.pvd("walls")));
  // Every frame reads back with its own time.
  for (std::size_t k = 0; k < times.size(); ++k) {
    double t = -1;
    read_particle_frame(dir / pvd_entries(w.pvd("particles"))[k].second, &t);
    EXPECT_DOUBLE_EQ(t, times[k]);
  }
  EXPECT_THROW(w.write(0.1, make_particles(3, 9)), std::invalid_argument);  // time going backwards
}

TEST(VtkSeries, RejectsInconsistentFrames) {
  const fs::path dir = fresh_dir("bad");
  VtkSeriesWriter w(dir, "run");
  ParticleFrame f = make_particles(5, 3);
  f.velocities.pop_back();
  EXPECT_THROW(w.write(0, f), std::invalid_argument);
  EXPECT_EQ(w.frames(), 0u);
  EXPECT_FALSE(fs::exists(dir / "run_particles_000000.vtp"));
  ParticleFrame g = make_particles(5, 3);
  ContactFrame c;
  c.i = {1000};
  c.j = {424242};
  EXPECT_THROW(w.write(0, g, &c), std::invalid_argument);
  EXPECT_THROW(read_particle_frame(dir / "missing.vtp"), std::runtime_error);
}
