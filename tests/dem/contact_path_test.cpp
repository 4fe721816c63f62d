// One contact driven through the 0 -> 20 -> 14 -> 30 -> 0 um path of contact-models.md §9, compared with the
// LIGGGHTS 3.8 output of the same path (data/configs/examples/contact-eepa-liggghts.csv) and with the CSV reader.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "rstdem/common/error.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/dem/config.hpp"
#include "rstdem/dem/contact/overlap_path.hpp"
#include "scratch.hpp"

namespace rstdem::dem::contact {
namespace {

const std::string kExamples = std::string(RSTDEM_DATA_DIR) + "/configs/examples/";

struct Reference {
  double overlap_m, normal_force_N;
};

std::vector<Reference> read_liggghts() {
  std::ifstream in(kExamples + "contact-eepa-liggghts.csv");
  std::vector<Reference> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    const auto a = line.find(','), b = line.find(',', a + 1);
    out.push_back({std::stod(line.substr(a + 1, b - a - 1)), std::stod(line.substr(b + 1))});
  }
  return out;
}

TEST(ContactPath, ExampleEepaPathMatchesLiggghts) {
  const auto cfg = ini::Config::load(kExamples + "contact-eepa.ini", dem_options());
  const DemConfig c = read_dem_config(cfg);
  const auto path = read_overlap_path_csv(kExamples + "contact-eepa-path.csv");
  const auto rows = drive_overlap_path(c.model.material, c.contact, c.contact.radius_m, path, false);
  const auto ref = read_liggghts();
  ASSERT_EQ(ref.size() + 1, rows.size());  // LIGGGHTS prints from step 10, the path starts at 0
  double worst = 0, peak = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_NEAR(rows[i + 1].overlap_m, ref[i].overlap_m, 1e-15) << i;
    worst = std::max(worst, std::abs(rows[i + 1].normal_force_N - ref[i].normal_force_N));
    peak = std::max(peak, std::abs(ref[i].normal_force_N));
  }
  EXPECT_LT(worst, 1e-12 * peak);  // machine precision on every branch (measured 3e-16 N)
  // Separated at the end: no force, history reset.
  EXPECT_EQ(rows.back().normal_force_N, 0.0);
  EXPECT_EQ(rows.back().plastic_overlap_m, 0.0);
  // Plastic overlap after the 30 um maximum: lambda_p^(1/n) * 30 um.
  EXPECT_NEAR(rows[280].plastic_overlap_m, std::pow(0.75, 1 / 1.5) * 30e-6, 1e-18);
}

TEST(ContactPath, DampingUsesTheFiniteDifferenceRate) {
  auto cfg = ini::Config::load(kExamples + "contact-eepa.ini", dem_options(), {"--material.restitution", "0.5"});
  const DemConfig c = read_dem_config(cfg);
  const auto path = read_overlap_path_csv(kExamples + "contact-eepa-path.csv");
  const auto damped = drive_overlap_path(c.model.material, c.contact, c.contact.radius_m, path, true);
  const auto still = drive_overlap_path(c.model.material, c.contact, c.contact.radius_m, path, false);
  // Loading (rate +0.25 m/s): dashpot adds repulsion; unloading: it pulls.
  EXPECT_GT(damped[40].normal_force_N, still[40].normal_force_N);
  EXPECT_LT(damped[90].normal_force_N, still[90].normal_force_N);
}

TEST(ContactPath, CsvErrorsNameTheLine) {
  const auto file = rstdem::test::scratch_path("contact_path_test_bad.csv").string();
  std::ofstream(file) << "time_s,overlap_m\n0,0\n1e-6,abc\n";
  try {
    read_overlap_path_csv(file);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.field(), "overlap_m");
  }
  std::ofstream(file) << "time_s,overlap_m\n1e-6,0\n1e-6,1e-7\n";
  EXPECT_THROW(read_overlap_path_csv(file), InputError);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace rstdem::dem::contact
