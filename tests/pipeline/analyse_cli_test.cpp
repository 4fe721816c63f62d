// `rstdem analyse` end to end on the shipped thesis set, and its error path (binary run as a subprocess).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include "scratch.hpp"

namespace fs = std::filesystem;

namespace {

int run(const std::string& args, const fs::path& log) {
  return std::system((std::string(RSTDEM_BINARY) + " analyse " + args + " > " + log.string() + " 2>&1").c_str());
}

using rstdem::test::slurp;

std::size_t count_lines(const fs::path& p) {
  std::ifstream in(p);
  std::size_t n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

const nlohmann::json* group_at(const nlohmann::json& summary, double t_h) {
  for (const auto& g : summary["groups"])
    if (std::abs(g["consolidation_time_h"].get<double>() - t_h) < 1e-9) return &g;
  return nullptr;
}

}  // namespace

TEST(AnalyseCli, ThesisSetWritesTheResultContractAndReproducesTable32) {
  const fs::path out = rstdem::test::scratch_path("analyse_cli");
  fs::remove_all(out);
  ASSERT_EQ(run(std::string(RSTDEM_DATA_DIR) + "/thesis --exclude-sigma-sh-Pa 400 --out " + out.string(),
                out.string() + ".log"), 0)
      << slurp(out.string() + ".log");
  for (const char* f : {"summary.json", "points.csv", "qc.csv", "analysis.h5"}) EXPECT_TRUE(fs::exists(out / f)) << f;

  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  // Every one of the 36 trials appears in qc.csv (header + 36 rows): nothing is dropped silently.
  EXPECT_EQ(count_lines(out / "qc.csv"), 37u);
  EXPECT_EQ(summary["qc"]["n_trials"].get<int>(), 36);
  EXPECT_EQ(summary["qc"]["n_kept"].get<int>() + summary["qc"]["n_excluded"].get<int>(), 36);
  EXPECT_EQ(count_lines(out / "points.csv") - 1, static_cast<std::size_t>(summary["qc"]["n_kept"].get<int>()));

  // Thesis Table 3.2, rows 0.5 h and 1.0 h, within 2 % (cohesion, sigma_c, ff_c, phi_lin).
  struct Row { double t_h, tau_c, sigma_c, ff_c, phi; };
  for (const Row r : {Row{0.5, 2209, 9785, 0.88, 41.4}, Row{1.0, 2504, 12132, 0.71, 45.6}}) {
    const auto* g = group_at(summary, r.t_h);
    ASSERT_NE(g, nullptr) << "no group at t = " << r.t_h;
    const auto& q = (*g)["quantities"];
    EXPECT_NEAR(q["tau_c_Pa"]["mean"].get<double>() / r.tau_c, 1.0, 0.02);
    EXPECT_NEAR(q["sigma_c_Pa"]["mean"].get<double>() / r.sigma_c, 1.0, 0.02);
    EXPECT_NEAR(q["ff_c"]["mean"].get<double>() / r.ff_c, 1.0, 0.02);
    EXPECT_NEAR(q["phi_lin_deg"]["mean"].get<double>() / r.phi, 1.0, 0.02);
  }
  // The 0 h row of the thesis is internally inconsistent (sigma_c 403 Pa vs 2c(1+sin)/cos = 205 Pa): reported.
  bool flagged = false;
  for (const auto& row : summary["reference_check"]["rows"])
    if (row["consolidation_time_h"].get<double>() == 0.0) flagged = !row["internally_consistent"].get<bool>();
  EXPECT_TRUE(flagged);

  // points.csv is itself a valid points-table input.
  const fs::path again = out.string() + "_points";
  fs::remove_all(again);
  ASSERT_EQ(run((out / "points.csv").string() + " --out " + again.string(), again.string() + ".log"), 0)
      << slurp(again.string() + ".log");
  const auto summary2 = nlohmann::json::parse(slurp(again / "summary.json"));
  EXPECT_NEAR(group_at(summary2, 0.5)->at("quantities")["tau_c_Pa"]["mean"].get<double>(),
              group_at(summary, 0.5)->at("quantities")["tau_c_Pa"]["mean"].get<double>(), 1e-6);
}

TEST(AnalyseCli, BadInputFailsNamingFileLineAndField) {
  const fs::path dir = rstdem::test::fresh_scratch_dir("analyse_bad");
  {
    std::ofstream f(dir / "points.csv");
    f << "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa\n"
      << "a,0,4000,3100,1600,1300\n"
      << "a,0,4000,3100,3200,abc\n";
  }
  const fs::path log = dir / "log.txt";
  EXPECT_NE(run((dir / "points.csv").string() + " --out " + (dir / "out").string(), log), 0);
  const std::string msg = slurp(log);
  EXPECT_NE(msg.find("points.csv:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("tau_sh_Pa"), std::string::npos) << msg;
}
