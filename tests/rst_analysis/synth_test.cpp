// Generator round trip, the shipped thesis set (reproduces Table 3.2 where the thesis is consistent) and its
// identity with a fresh generation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

#include "rstdem/rst_analysis/analysis.hpp"
#include "rstdem/rst_analysis/synth.hpp"

using namespace rstdem::rst;
namespace fs = std::filesystem;

namespace {
const fs::path kThesis = fs::path(RSTDEM_DATA_DIR) / "thesis";

// The committed generation of data/thesis (data/README.md): defaults + the reference table path.
SynthSettings thesis_settings() {
  SynthSettings s;
  s.reference_table = "../tables/table_3_2.csv";
  return s;
}

const GroupResult& group_at(const AnalysisResult& r, double t) {
  for (const auto& g : r.groups)
    if (std::abs(g.consolidation_time_h - t) < 1e-9) return g;
  throw std::runtime_error("no group");
}
}  // namespace

TEST(Synth, TauPreGivesTheRequestedSigma1) {
  const double tp = tau_pre_for_sigma_1(49.0, 38.9, 4000.0, 8611.0);
  EXPECT_NEAR(tp, 3100.0, 100.0);  // the digest: about 3.1 kPa
  const double a = std::tan(38.9 * std::numbers::pi / 180.0);
  EXPECT_NEAR(steady_state_circle(49.0, a, 4000.0, tp)->sigma_1_Pa, 8611.0, 1e-6);
  EXPECT_THROW(tau_pre_for_sigma_1(49.0, 38.9, 4000.0, 100.0), std::invalid_argument);
}

TEST(Synth, DetectorRecoversEveryGeneratedPeakAndPreshear) {
  SynthSettings s;
  s.seed = 7;
  const auto trials = generate_rst_set(s);
  const auto truth = generate_truth(s);
  ASSERT_EQ(trials.size(), 36u);
  ASSERT_EQ(truth.size(), trials.size());
  // Curve noise sd_n averaged over the w-sample window gives sd_n/sqrt(w); the parabolic peak loses at most
  // 2/45^2 (0.1 %) to the smoothing; allow 4 sd + 0.3 %.
  const double w = 5.0;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const auto red = reduce_trial(trials[i], {}, {});
    ASSERT_TRUE(red.failures.empty()) << trials[i].meta.test_id << ": " << red.failures.front();
    EXPECT_NEAR(*red.tau_sh_Pa, truth[i].tau_sh_Pa, 4 * s.curve_noise_tau_Pa / std::sqrt(w) + 0.003 * truth[i].tau_sh_Pa)
        << trials[i].meta.test_id;
    EXPECT_NEAR(*red.tau_pre_Pa, truth[i].tau_pre_Pa, 4 * s.curve_noise_tau_Pa / std::sqrt(30.0) + 0.003 * truth[i].tau_pre_Pa);
  }
}

TEST(Synth, RoundTripRecoversGeneratingLoci) {
  SynthSettings s;
  s.seed = 99;
  s.defects = false;
  AnalysisInput in;
  in.trials = generate_rst_set(s);
  const auto r = analyse(in, {});
  // Replicate and point offsets are centred, so the replicate means sit on the generating locus up to the
  // peak reading error e per point (4 sd of sd_n/sqrt(5) plus the 0.3 % smoothing bound, as above). OLS maps
  // point errors to tau_c and slope with weights w_i; bound = sum |w_i| * e_i.
  const std::vector<double> sig = s.sigma_sh_Pa;
  double mean_s = 0;
  for (double x : sig) mean_s += x / sig.size();
  double sxx = 0;
  for (double x : sig) sxx += (x - mean_s) * (x - mean_s);
  for (const auto& L : s.loci) {
    const double a = std::tan(L.phi_lin_deg * std::numbers::pi / 180.0);
    double tol_c = 0, tol_a = 0;
    for (double x : sig) {
      const double e = 4 * s.curve_noise_tau_Pa / std::sqrt(5.0) + 0.003 * (L.tau_c_Pa + a * x);
      tol_c += std::abs(1.0 / sig.size() - mean_s * (x - mean_s) / sxx) * e;
      tol_a += std::abs((x - mean_s) / sxx) * e;
    }
    const auto& g = group_at(r, L.consolidation_time_h);
    EXPECT_NEAR(g.quantities.at("tau_c_Pa")->mean, L.tau_c_Pa, tol_c) << L.consolidation_time_h;
    EXPECT_NEAR(g.quantities.at("slope")->mean, a, tol_a) << L.consolidation_time_h;
    EXPECT_EQ(g.quantities.at("tau_c_Pa")->n, s.replicates);
  }
  // sigma_1 of the instantaneous locus comes back (the generator picked tau_pre for 8611 Pa); the tolerance
  // covers the replicate spread of the 1 % locus shifts propagated through the near-tangent circle.
  EXPECT_NEAR(group_at(r, 0.0).quantities.at("sigma_1_Pa")->mean, 8611.0, 0.02 * 8611.0);
}

TEST(Synth, GeneratedFilesAreLabelledSynthetic) {
  for (const auto& e : fs::directory_iterator(kThesis)) {
    std::ifstream in(e.path());
    std::string first, second;
    std::getline(in, first);
    std::getline(in, second);
    EXPECT_EQ(first, "# format = rstdem-rst-export 1");
    EXPECT_EQ(second.rfind("# synthetic = true", 0), 0u) << e.path();
  }
}

TEST(ThesisSet, ShippedFilesEqualAFreshGeneration) {
  const auto trials = generate_rst_set(thesis_settings());
  std::set<std::string> expected;
  for (const auto& t : trials) {
    const auto path = kThesis / (t.meta.test_id + ".csv");
    expected.insert(path.filename().string());
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in) << "missing " << path << " (regenerate: see data/README.md)";
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_TRUE(ss.str() == format_export(t)) << path << " differs from a fresh generation (see data/README.md)";
  }
  std::set<std::string> shipped;
  for (const auto& e : fs::directory_iterator(kThesis)) shipped.insert(e.path().filename().string());
  EXPECT_EQ(shipped, expected);
}

TEST(ThesisSet, ReproducesTable32AndFlagsTheInconsistentRow) {
  AnalysisSettings st;
  st.qc.exclude_sigma_sh_Pa = {400};  // the thesis' final loci leave out 400 Pa (§3.3)
  const auto in = load_inputs({kThesis});
  const auto r = analyse(in, st);
  ASSERT_FALSE(r.reference_check.is_null()) << "the exports name ../tables/table_3_2.csv";
  // Direct comparison with Table 3.2 / 3.3 (thesis rows 0.5 h and 1.0 h), 2 %.
  struct Row {
    double t, cohesion, sigma_c, ff_c, phi;
  };
  for (const Row& row : {Row{0.5, 2209, 9785, 0.88, 41.4}, Row{1.0, 2504, 12132, 0.71, 45.6}}) {
    const auto& g = group_at(r, row.t);
    EXPECT_NEAR(g.quantities.at("tau_c_Pa")->mean, row.cohesion, 0.02 * row.cohesion) << row.t;
    EXPECT_NEAR(g.quantities.at("sigma_c_Pa")->mean, row.sigma_c, 0.02 * row.sigma_c) << row.t;
    EXPECT_NEAR(g.quantities.at("ff_c")->mean, row.ff_c, 0.02 * row.ff_c) << row.t;
    EXPECT_NEAR(g.quantities.at("phi_lin_deg")->mean, row.phi, 0.02 * row.phi) << row.t;
    EXPECT_EQ(g.flow_class.value_or(""), "not flowing");
  }
  int seen = 0;
  for (const auto& row : r.reference_check["rows"]) {
    const double t = row["consolidation_time_h"].get<double>();
    if (t == 0.0) {
      ++seen;
      EXPECT_FALSE(row["internally_consistent"].get<bool>());
      EXPECT_EQ(row["status"], "inconsistent reference row");
      EXPECT_NEAR(row["sigma_c_recomputed_Pa"].get<double>(), 205.0, 2.0);
      EXPECT_FALSE(row["notes"].empty());
    } else {
      ++seen;
      EXPECT_TRUE(row["internally_consistent"].get<bool>()) << t;
      EXPECT_EQ(row["status"], "reproduced") << t;
    }
  }
  EXPECT_EQ(seen, 3);
  // QC: every generated defect is excluded by the 2000 Pa rule; nothing else is lost besides the 400 Pa level.
  const auto truth = generate_truth(thesis_settings());
  ASSERT_EQ(r.points.size(), 36u);
  for (const auto& p : r.points) {
    bool defect = false;
    for (const auto& tr : truth) defect = defect || (tr.test_id == p.trial_id && tr.defect);
    bool by_rule = false;
    for (const auto& e : p.exclusions) by_rule = by_rule || e.find("bench-transfer defect rule") != std::string::npos;
    EXPECT_EQ(defect, by_rule) << p.trial_id;
    if (p.sigma_sh_nominal_Pa != 400.0 && !defect) {
      EXPECT_TRUE(p.kept()) << p.trial_id;
    }
  }
}
