// Parsers: malformed input must name file, line and field; the writer round-trips.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "rstdem/common/error.hpp"
#include "rstdem/rst_analysis/io.hpp"
#include "scratch.hpp"

using namespace rstdem::rst;
namespace fs = std::filesystem;

namespace {
const char* kHeader =
    "# format = rstdem-rst-export 1\n"
    "# test_id = T1\n"
    "# procedure = yield_locus\n"
    "# replicate = 1\n"
    "# sigma_pre_Pa = 4000\n"
    "# sigma_sh_Pa = 800\n";  // 6 lines; the column header is line 7

fs::path write_tmp(const std::string& name, const std::string& text) {
  const auto dir = rstdem::test::scratch_path("io");
  fs::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

struct Where {
  long line;
  std::string field;
};
Where error_of(const fs::path& p, bool points = false) {
  try {
    if (points) read_points_table(p);
    else read_export(p);
  } catch (const rstdem::InputError& e) {
    EXPECT_EQ(e.file(), p.string());
    return {e.line(), e.field()};
  }
  ADD_FAILURE() << "no InputError for " << p;
  return {-1, ""};
}
}  // namespace

TEST(ExportParser, ReadsAWellFormedFile) {
  const auto p = write_tmp("ok.csv", std::string(kHeader) + "# cell = test cell\n# operator = x\n"
                                     "time_s,step,sigma_Pa,tau_Pa,displacement_m\n"
                                     "0.0,preshear,4000,10,0\n1.0,preshear,4001,20.5,0.001\n2.0,shear,800,30,0.002\n");
  const Trial t = read_export(p);
  EXPECT_EQ(t.meta.test_id, "T1");
  EXPECT_EQ(t.meta.cell, "test cell");
  ASSERT_EQ(t.meta.extra.size(), 1u);
  EXPECT_EQ(t.meta.extra[0].first, "operator");
  ASSERT_EQ(t.curve.size(), 3u);
  EXPECT_EQ(t.curve.step[2], Step::shear);
  EXPECT_DOUBLE_EQ(t.curve.tau_Pa[1], 20.5);
  EXPECT_DOUBLE_EQ(t.curve.displacement_m[2], 0.002);
  EXPECT_TRUE(t.curve.lid_height_m.empty());
}

TEST(ExportParser, MissingColumn) {
  const auto w = error_of(write_tmp("missing.csv", std::string(kHeader) + "time_s,step,sigma_Pa\n0,shear,800\n"));
  EXPECT_EQ(w.line, 7);
  EXPECT_EQ(w.field, "tau_Pa");
}

TEST(ExportParser, TextInNumericField) {
  const auto w = error_of(write_tmp("text.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0,shear,800,10\n1,shear,abc,11\n"));
  EXPECT_EQ(w.line, 9);
  EXPECT_EQ(w.field, "sigma_Pa");
}

TEST(ExportParser, UnsortedTime) {
  const auto w = error_of(write_tmp("unsorted.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0,shear,800,10\n2,shear,800,11\n1,shear,800,12\n"));
  EXPECT_EQ(w.line, 10);
  EXPECT_EQ(w.field, "time_s");
}

TEST(ExportParser, EmptyFile) {
  const auto w = error_of(write_tmp("empty.csv", ""));
  EXPECT_EQ(w.line, 1);
  EXPECT_EQ(w.field, "format");
  const auto header_only = error_of(write_tmp("header_only.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n"));
  EXPECT_EQ(header_only.line, 8);
  EXPECT_EQ(header_only.field, "time_s");
}

TEST(ExportParser, WrongUnitInColumnHeader) {
  const auto w = error_of(write_tmp("kpa.csv", std::string(kHeader) + "time_s,step,sigma_kPa,tau_Pa\n0,shear,0.8,10\n"));
  EXPECT_EQ(w.line, 7);
  EXPECT_EQ(w.field, "sigma_kPa");
}

TEST(ExportParser, WrongUnitInMetadataKey) {
  const auto w = error_of(write_tmp("kpa_key.csv", "# format = rstdem-rst-export 1\n# sigma_pre_kPa = 4\n"));
  EXPECT_EQ(w.line, 2);
  EXPECT_EQ(w.field, "sigma_pre_kPa");
}

TEST(ExportParser, MixedDecimalSeparators) {
  // A decimal comma in a comma-separated file splits the number: too many fields in that row.
  const auto w = error_of(write_tmp("comma.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0.5,shear,800,10.5\n1.5,shear,800,10,7\n"));
  EXPECT_EQ(w.line, 9);
  EXPECT_EQ(w.field, "tau_Pa");
  // Quoted, the comma reaches the number parser, which rejects it.
  const auto q = error_of(write_tmp("comma_quoted.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0.5,shear,\"800,5\",10.5\n"));
  EXPECT_EQ(q.line, 8);
  EXPECT_EQ(q.field, "sigma_Pa");
  // In a metadata value.
  const auto m = error_of(write_tmp("comma_meta.csv", "# format = rstdem-rst-export 1\n# test_id = T\n# procedure = yield_locus\n"
                                                      "# replicate = 1\n# sigma_pre_Pa = 4000,5\n# sigma_sh_Pa = 800\n"
                                                      "time_s,step,sigma_Pa,tau_Pa\n0,shear,800,1\n"));
  EXPECT_EQ(m.line, 5);
  EXPECT_EQ(m.field, "sigma_pre_Pa");
  // Semicolon-separated (European spreadsheet) export.
  const auto s = error_of(write_tmp("semicolon.csv", std::string(kHeader) + "time_s;step;sigma_Pa;tau_Pa\n0,5;shear;800;10\n"));
  EXPECT_EQ(s.line, 7);
  EXPECT_EQ(s.field, "separator");
}

TEST(ExportParser, MissingMetadataAndBadValues) {
  const auto w = error_of(write_tmp("nometa.csv", "# format = rstdem-rst-export 1\n# test_id = T\n# procedure = yield_locus\n"
                                                  "# replicate = 1\n# sigma_sh_Pa = 800\ntime_s,step,sigma_Pa,tau_Pa\n0,shear,800,1\n"));
  EXPECT_EQ(w.line, 6);
  EXPECT_EQ(w.field, "sigma_pre_Pa");
  const auto st = error_of(write_tmp("badstep.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0,shearing,800,1\n"));
  EXPECT_EQ(st.line, 8);
  EXPECT_EQ(st.field, "step");
  const auto tc = error_of(write_tmp("tc.csv", "# format = rstdem-rst-export 1\n# test_id = T\n# procedure = time_consolidation\n"
                                               "# replicate = 1\n# sigma_pre_Pa = 4000\n# sigma_sh_Pa = 800\n"
                                               "# consolidation_time_h = 0.5\ntime_s,step,sigma_Pa,tau_Pa\n0,shear,800,1\n"));
  EXPECT_EQ(tc.line, 8);
  EXPECT_EQ(tc.field, "consolidation_stress_Pa");
  const auto fmt = error_of(write_tmp("fmt.csv", "# format = something else\n"));
  EXPECT_EQ(fmt.line, 1);
  EXPECT_EQ(fmt.field, "format");
}

TEST(ExportWriter, RoundTrip) {
  Trial t;
  t.meta.test_id = "rt";
  t.meta.procedure = "time_consolidation";
  t.meta.replicate = 2;
  t.meta.sigma_pre_Pa = 4000;
  t.meta.sigma_sh_Pa = 1600;
  t.meta.consolidation_time_h = 0.5;
  t.meta.consolidation_stress_Pa = 8611;
  t.meta.synthetic = true;
  t.meta.synthetic_note = "(unit test)";
  t.meta.extra = {{"replay_engine", "rstdem dem"}};
  t.curve.time_s = {0.0, 0.5, 1.25};
  t.curve.step = {Step::preshear, Step::consolidation, Step::shear};
  t.curve.sigma_Pa = {4000.004, 8611, 1600.5};
  t.curve.tau_Pa = {3100.123, 0, -0.001};
  t.curve.lid_height_m = {0.02, 0.0199995, 0.0199};
  const auto p = rstdem::test::scratch_path("io_roundtrip.csv");
  write_export(p, t);
  const Trial r = read_export(p);
  EXPECT_EQ(r.meta.test_id, "rt");
  EXPECT_EQ(r.meta.replicate, 2);
  EXPECT_TRUE(r.meta.synthetic);
  EXPECT_EQ(r.meta.synthetic_note, "(unit test)");
  EXPECT_DOUBLE_EQ(*r.meta.consolidation_stress_Pa, 8611);
  ASSERT_EQ(r.meta.extra.size(), 1u);
  EXPECT_EQ(r.meta.extra[0].second, "rstdem dem");
  ASSERT_EQ(r.curve.size(), 3u);
  EXPECT_EQ(r.curve.step, t.curve.step);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.curve.sigma_Pa[i], t.curve.sigma_Pa[i], 0.005);
    EXPECT_NEAR(r.curve.tau_Pa[i], t.curve.tau_Pa[i], 0.005);
    EXPECT_NEAR(r.curve.lid_height_m[i], t.curve.lid_height_m[i], 1e-7);
  }
  EXPECT_EQ(format_export(r), format_export(t));  // stable text
}

TEST(PointsTable, ReadsAndRejectsMalformedRows) {
  const auto ok = write_tmp("points.csv", "# comment\nlocus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa,replicate\n"
                                          "L1,0,5000,3250,1000,1150,1\nL1,0,5000,3250,2500,1980,1\n");
  const auto rows = read_points_table(ok);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].line, 4);
  EXPECT_EQ(*rows[0].replicate, 1);
  const auto miss = error_of(write_tmp("points_missing.csv", "locus_id,consolidation_time_h,sigma_pre_Pa,sigma_sh_Pa,tau_sh_Pa\nL,0,1,1,1\n"), true);
  EXPECT_EQ(miss.line, 1);
  EXPECT_EQ(miss.field, "tau_pre_Pa");
  const auto text = error_of(write_tmp("points_text.csv", "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa\n"
                                                          "L,0,5000,3250,1000,1150\nL,0,5000,3250,2500,n/a\n"), true);
  EXPECT_EQ(text.line, 3);
  EXPECT_EQ(text.field, "tau_sh_Pa");
  const auto unit = error_of(write_tmp("points_unit.csv", "locus_id,consolidation_time_h,sigma_pre_kPa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa\n"), true);
  EXPECT_EQ(unit.line, 1);
  EXPECT_EQ(unit.field, "sigma_pre_kPa");
}

TEST(Rst01, ConvertsForceToShearStress) {
  const auto p = write_tmp("quartz_ts.txt", "time F1 F2\n0 0 0\n1 10 20\n2 15 30\n");
  Rst01Parameters par;
  par.sigma_sh_Pa = {1000, 2000};
  const auto trials = read_rst01(p, par);
  ASSERT_EQ(trials.size(), 2u);
  const double factor = 0.1250 / (0.0776 * 0.022619);  // tau = F lo / (li A)
  EXPECT_NEAR(trials[1].curve.tau_Pa[2], 30 * factor, 1e-9);
  EXPECT_EQ(trials[0].meta.sigma_sh_Pa, 1000);
  EXPECT_EQ(detect_input_kind(p), InputKind::rst01);
  par.sigma_sh_Pa = {1000};
  try {
    read_rst01(p, par);
    ADD_FAILURE();
  } catch (const rstdem::InputError& e) {
    EXPECT_EQ(e.line(), 1);
    EXPECT_EQ(e.field(), "sigma_sh_Pa");
  }
}

TEST(InputDetection, ByContent) {
  EXPECT_EQ(detect_input_kind(write_tmp("k1.txt", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0,shear,1,1\n")),
            InputKind::raw_export);
  EXPECT_EQ(detect_input_kind(write_tmp("k2.dat", "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa\n")),
            InputKind::points_table);
  EXPECT_THROW(detect_input_kind(write_tmp("k3.csv", "a,b,c\n1,2,3\n")), rstdem::InputError);
}

TEST(ExportWriter, MoistureRoundTripsAndIsWrittenOnlyWhenSet) {
  Trial t;
  t.meta.test_id = "wet";
  t.meta.sigma_pre_Pa = 4000;
  t.meta.sigma_sh_Pa = 800;
  t.curve.time_s = {0.0, 1.0};
  t.curve.step = {Step::preshear, Step::shear};
  t.curve.sigma_Pa = {4000, 800};
  t.curve.tau_Pa = {3000, 900};
  EXPECT_EQ(format_export(t).find("moisture"), std::string::npos);  // not set: not written (files stay identical)
  t.meta.moisture_wt_pct = 4.25;
  const std::string text = format_export(t);
  EXPECT_NE(text.find("# moisture_wt_pct = 4.25\n"), std::string::npos) << text;
  const auto p = rstdem::test::scratch_path("io_moisture_roundtrip.csv");
  write_export(p, t);
  const Trial r = read_export(p);
  ASSERT_TRUE(r.meta.moisture_wt_pct.has_value());
  EXPECT_DOUBLE_EQ(*r.meta.moisture_wt_pct, 4.25);
  EXPECT_TRUE(r.meta.extra.empty());  // a known key, not an "extra" one
  EXPECT_EQ(format_export(r), text);
  const Trial dry = read_export(write_tmp("moisture_zero.csv", std::string(kHeader) + "# moisture_wt_pct = 0\n"
                                                                                    "time_s,step,sigma_Pa,tau_Pa\n0,shear,800,1\n"));
  ASSERT_TRUE(dry.meta.moisture_wt_pct.has_value());
  EXPECT_EQ(*dry.meta.moisture_wt_pct, 0.0);
  EXPECT_FALSE(read_export(write_tmp("moisture_absent.csv", std::string(kHeader) + "time_s,step,sigma_Pa,tau_Pa\n0,shear,800,1\n"))
                   .meta.moisture_wt_pct.has_value());
}

TEST(ExportParser, MalformedMoistureNamesFileLineAndField) {
  const std::string rows = "time_s,step,sigma_Pa,tau_Pa\n0,shear,800,1\n";
  const auto text = error_of(write_tmp("moisture_text.csv", std::string(kHeader) + "# moisture_wt_pct = humid\n" + rows));
  EXPECT_EQ(text.line, 7);
  EXPECT_EQ(text.field, "moisture_wt_pct");
  const auto neg = error_of(write_tmp("moisture_neg.csv", std::string(kHeader) + "# cell = c\n# moisture_wt_pct = -1\n" + rows));
  EXPECT_EQ(neg.line, 8);
  EXPECT_EQ(neg.field, "moisture_wt_pct");
  const auto comma = error_of(write_tmp("moisture_comma.csv", std::string(kHeader) + "# moisture_wt_pct = 4,5\n" + rows));
  EXPECT_EQ(comma.line, 7);
  EXPECT_EQ(comma.field, "moisture_wt_pct");
  const auto unit = error_of(write_tmp("moisture_unit.csv", std::string(kHeader) + "# moisture_pct = 4\n" + rows));
  EXPECT_EQ(unit.line, 7);
  EXPECT_EQ(unit.field, "moisture_pct");
}

TEST(PointsTable, OptionalMoistureColumn) {
  const auto ok = write_tmp("points_w.csv", "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa,moisture_wt_pct\n"
                                            "A,0,4000,3000,800,900,2\nB,0,4000,3000,800,950,\n");
  const auto rows = read_points_table(ok);
  ASSERT_EQ(rows.size(), 2u);
  ASSERT_TRUE(rows[0].moisture_wt_pct.has_value());
  EXPECT_EQ(*rows[0].moisture_wt_pct, 2.0);
  EXPECT_FALSE(rows[1].moisture_wt_pct.has_value());
  const auto bad = error_of(write_tmp("points_w_bad.csv", "locus_id,consolidation_time_h,sigma_pre_Pa,tau_pre_Pa,sigma_sh_Pa,tau_sh_Pa,moisture_wt_pct\n"
                                                          "A,0,4000,3000,800,900,2\nA,0,4000,3000,1600,1500,-3\n"),
                            true);
  EXPECT_EQ(bad.line, 3);
  EXPECT_EQ(bad.field, "moisture_wt_pct");
}
