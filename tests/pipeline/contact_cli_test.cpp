// `rstdem contact` end to end on the shipped example (binary run as a subprocess).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include "scratch.hpp"

namespace {

const std::string kExamples = std::string(RSTDEM_DATA_DIR) + "/configs/examples/";

int run(const std::string& args) { return std::system((std::string(RSTDEM_BINARY) + " contact " + args + " > /dev/null 2>&1").c_str()); }

std::vector<std::vector<double>> read_csv(const std::string& path, std::string* header) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  std::getline(in, *header);
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

TEST(ContactCli, ExamplePathWritesTheHysteresisLoop) {
  const auto out = rstdem::test::scratch_path("contact_cli_test.csv").string();
  ASSERT_EQ(run("--config " + kExamples + "contact-eepa.ini --overlap-path " + kExamples +
                "contact-eepa-path.csv --out " + out + " --no-damping"), 0);
  std::string header;
  const auto rows = read_csv(out, &header);
  EXPECT_EQ(header, "time_s,overlap_m,normal_force_N,plastic_overlap_m");
  ASSERT_EQ(rows.size(), 297u);
  // Peak at 30 um: f0 + 4/3 E* sqrt(R*) delta^1.5 (virgin loading), E* = 2.56e6 / (2 (1 - 0.28^2)).
  const double k1 = 4.0 / 3.0 * 2.56e6 / (2 * (1 - 0.28 * 0.28)) * std::sqrt(0.5e-3);
  EXPECT_NEAR(rows[168][1], 30e-6, 1e-18);
  EXPECT_NEAR(rows[168][2], -0.005 + k1 * std::pow(30e-6, 1.5), 1e-14);
  EXPECT_NEAR(rows[168][3], std::pow(0.75, 1 / 1.5) * 30e-6, 1e-18);
  // Pull-off below f0 on the way out (surface-energy adhesion), nothing after separation.
  double minimum = 0;
  for (const auto& r : rows) minimum = std::min(minimum, r[2]);
  EXPECT_LT(minimum, -0.008);
  EXPECT_EQ(rows.back()[2], 0.0);
  std::filesystem::remove(out);
}

TEST(ContactCli, OverrideAndBadInputErrors) {
  const auto out = rstdem::test::scratch_path("contact_cli_test2.csv").string();
  const std::string base = "--config " + kExamples + "contact-eepa.ini --overlap-path " + kExamples +
                           "contact-eepa-path.csv --out " + out;
  ASSERT_EQ(run(base + " --contact.normal_model hertz"), 0);
  std::string header;
  const auto rows = read_csv(out, &header);
  const double k1 = 4.0 / 3.0 * 2.56e6 / (2 * (1 - 0.28 * 0.28)) * std::sqrt(0.5e-3);
  EXPECT_NEAR(rows[168][2], k1 * std::pow(30e-6, 1.5) + 0.0, 1e-14);  // e = 1: Hertz, no f0
  EXPECT_EQ(rows[168][3], 0.0);
  EXPECT_NE(run(base + " --material.plasticity_ratio 1.5"), 0);
  EXPECT_NE(run(base + " --material.no_such_key 1"), 0);
  std::filesystem::remove(out);
}

}  // namespace
