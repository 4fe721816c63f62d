#pragma once
// Small result folders written per the contracts (docs/results-format.md, docs/viz.md) for the render/report
// CLI tests; the real stages may not have produced any yet.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/wait.h>

#include "rstdem/rst_analysis/synth.hpp"
#include "rstdem/viz/vtk_series.hpp"
#include "scratch.hpp"

namespace rstdem::test {

namespace fs = std::filesystem;
using nlohmann::json;

inline fs::path fresh_dir(const std::string& name) { return rstdem::test::fresh_scratch_dir(name); }

inline json stat(double mean, double half) {
  return {{"mean", mean}, {"std", half / 1.1}, {"n", 3}, {"ci80", {mean - half, mean + half}},
          {"ci95", {mean - 2 * half, mean + 2 * half}}};
}

/// summary.json + points.csv + qc.csv like `rstdem analyse` writes them (thesis Table 3.2 values).
inline void write_analysis(const fs::path& dir, const std::vector<std::string>& inputs = {}) {
  const double times[] = {0, 0.5, 1.0}, tau_c[] = {49, 2209, 2504}, phi[] = {38.9, 41.4, 45.6};
  const double sigma_c[] = {205, 9785, 12132};
  json s = {{"tool", "rstdem analyse"}, {"version", "0.1.0"}, {"inputs", inputs}, {"settings", json::object()}};
  s["loci"] = json::array();
  s["groups"] = json::array();
  s["shear_points"] = json::array();
  std::ofstream pts(dir / "points.csv");
  pts << "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa,replicate,trial_id\n";
  std::ofstream qc(dir / "qc.csv");
  qc << "trial_id,file,locus_id,consolidation_time_h,replicate,sigma_pre_Pa,sigma_sh_Pa,tau_pre_Pa,tau_sh_Pa,status,"
        "reason\n";
  for (int k = 0; k < 3; ++k) {
    const double slope = std::tan(phi[k] * M_PI / 180);
    json q = {{"tau_c_Pa", stat(tau_c[k], 30)},    {"phi_lin_deg", stat(phi[k], 0.5)},
              {"sigma_c_Pa", stat(sigma_c[k], 150)}, {"sigma_1_Pa", stat(8611, 60)},
              {"sigma_2_Pa", stat(2000, 40)},        {"phi_e_deg", stat(45, 1)},
              {"phi_sf_deg", stat(37, 1)},           {"ff_c", stat(8611 / sigma_c[k], 0.05)},
              {"tau_pre_Pa", stat(3100, 20)}};
    s["groups"].push_back({{"consolidation_time_h", times[k]}, {"sigma_pre_Pa", 4000}, {"n_replicates", 3},
                           {"locus_ids", json::array()}, {"quantities", q}, {"flow_class", "cohesive"},
                           {"warnings", json::array()}});
    for (int r = 1; r <= 3; ++r) {
      const std::string id = "t" + std::to_string(times[k]).substr(0, 3) + "h_r" + std::to_string(r);
      s["loci"].push_back({{"locus_id", id}, {"consolidation_time_h", times[k]}, {"replicate", r},
                           {"sigma_pre_Pa", 4000}, {"tau_pre_Pa", 3100}, {"n_points", 3}, {"slope", slope},
                           {"tau_c_Pa", tau_c[k]}, {"r_squared", 0.99}, {"phi_lin_deg", phi[k]},
                           {"sigma_c_Pa", sigma_c[k]}, {"sigma_1_Pa", 8611}, {"ff_c", nullptr},
                           {"flow_class", nullptr}, {"sigma_1_source", "own preshear"},
                           {"warnings", {"ff_c undefined in test"}}});
      for (double sig : {800.0, 1600.0, 3200.0}) {
        const double tau = tau_c[k] + slope * sig + 40 * (r - 2);
        const std::string tid = id + "_s" + std::to_string(int(sig));
        pts << id << "," << times[k] << ",4000,3100," << sig << "," << tau << "," << r << "," << tid << "\n";
        qc << tid << "," << tid << ".csv," << id << "," << times[k] << "," << r << ",4000," << sig << ",3100," << tau
           << ",kept,\n";
      }
    }
    qc << "t" << times[k] << "h_bad,bad.csv,x," << times[k] << ",1,4000,400,3100,1500,excluded,"
       << "\"time-consolidated tau_sh 1500 Pa < 2000 Pa\"\n";
    for (double sig : {800.0, 1600.0, 3200.0}) {
      const double tau = tau_c[k] + slope * sig;
      s["shear_points"].push_back({{"consolidation_time_h", times[k]}, {"sigma_pre_Pa", 4000}, {"sigma_sh_Pa", sig},
                                   {"n", 3}, {"tau_sh_Pa", stat(tau, 120)}});
    }
  }
  s["qc"] = {{"n_trials", 30}, {"n_kept", 27}, {"n_excluded", 3}};
  std::ofstream(dir / "summary.json") << s.dump(2);
}

/// comparison.csv like `rstdem compare` writes it (one condition outside its CI).
inline void write_comparison(const fs::path& dir) {
  std::ofstream f(dir / "comparison.csv");
  f << "condition,consolidation_time_h,sigma_sh_Pa,measured_Pa,ci80_low_Pa,ci80_high_Pa,model_Pa,sigma_pre_Pa,"
       "measured_std_Pa,residual_Pa,normalised_residual,outside_ci80\n";
  f << "t0h_pre4000Pa_sh1600Pa,0,1600,1300,1200,1400,1350,4000,80,50,0.6,0\n";
  f << "t0h_pre4000Pa_sh3200Pa,0,3200,2600,2450,2750,2700,4000,80,100,1.2,0\n";
  f << "t0.5h_pre4000Pa_sh1600Pa,0.5,1600,3600,3400,3800,4500,4000,80,900,11,1\n";
  f << "t0.5h_pre4000Pa_sh3200Pa,0.5,3200,5000,4800,5200,,4000,80,,,\n";
}

/// contour.json like `rstdem calibrate` writes it: kpi[key][iy][ix].
inline json contour_json() {
  json j = {{"x_name", "static friction mu (-)"}, {"y_name", "surface energy (J/m²)"}};
  const std::vector<double> x = {0.1, 0.2, 0.4, 0.6, 0.8, 1.0}, y = {2, 4, 6, 8, 10};
  j["x"] = x;
  j["y"] = y;
  json a = json::array(), b = json::array();
  for (double e : y) {
    json ra = json::array(), rb = json::array();
    for (double m : x) {
      ra.push_back(1000 + 4000 * m + 100 * e);
      rb.push_back(2000 + 5000 * m + 60 * e);
    }
    a.push_back(ra);
    b.push_back(rb);
  }
  j["kpi"] = {{"1600", a}, {"3200", b}};
  j["targets"] = {{"1600", 3600}, {"3200", 5000}};
  j["by_time"] = {{{"consolidation_time_h", 1.0}, {"targets", {{"1600", 4200}, {"3200", 5800}}}}};
  return j;
}

/// A few raw exports from the synthetic generator; returns their paths.
inline std::vector<fs::path> write_exports(const fs::path& dir, std::size_t n) {
  rst::SynthSettings s;
  s.replicates = 1;
  s.sigma_sh_Pa = {1600, 3200};
  s.defects = false;
  auto trials = rst::generate_rst_set(s);
  if (trials.size() > n) trials.resize(n);
  return rst::write_rst_set(dir, trials);
}

/// A particle series (two frames, shear band at mid-height in the last).
inline void write_frames(const fs::path& dir) {
  viz::VtkSeriesWriter w(dir, "replay");
  viz::ParticleFrame f;
  f.stage = "shear";
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 10; ++j)
      for (int k = 0; k < 10; ++k) {
        f.positions.push_back({i * 0.001, j * 0.001, k * 0.001});
        f.radii.push_back(0.0005);
        f.displacement.push_back({k >= 5 ? 0.002 : 0.0, 0, 0});
      }
  w.write(0.0, f);
  w.write(0.01, f);
}

/// Run the rstdem binary with DISPLAY unset; returns the exit code, output in `log`.
inline int run_rstdem(const std::string& args, const fs::path& log) {
  ::unsetenv("DISPLAY");
  const std::string cmd = std::string("\"") + RSTDEM_BINARY + "\" " + args + " > \"" + log.string() + "\" 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace rstdem::test
