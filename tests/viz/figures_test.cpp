// Each figure renders with DISPLAY unset to a PNG of the requested size, is not blank, and shows the data.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "rstdem/viz/figures.hpp"
#include "scratch.hpp"

namespace fs = std::filesystem;
using namespace rstdem::viz;

namespace {

fs::path out_dir() {
  static const fs::path d = [] {
    fs::path p = rstdem::test::scratch_path("viz_figures");
    fs::create_directories(p);
    return p;
  }();
  return d;
}

// Pixels within `band` px of the image's border that are not the white background.
std::size_t ink_at_edge(const Image& img, int band) {
  std::size_t ink = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      if (x >= band && x < img.width - band && y >= band && y < img.height - band) continue;
      const std::uint8_t* px = &img.rgb[3 * (static_cast<std::size_t>(y) * img.width + x)];
      ink += px[0] < 250 || px[1] < 250 || px[2] < 250;
    }
  return ink;
}

class FigureTest : public ::testing::Test {
protected:
  void SetUp() override { ::unsetenv("DISPLAY"); }  // must work without an X server
  // Common checks: size, not blank, PNG round trip.
  void check(const Figure& f, int w, int h, const std::string& name) {
    ASSERT_EQ(f.image.width, w);
    ASSERT_EQ(f.image.height, h);
    const std::size_t white = count_pixels(f.image, {255, 255, 255}, 2);
    const std::size_t total = static_cast<std::size_t>(w) * h;
    EXPECT_LT(white, total * 99 / 100) << "almost blank";
    EXPECT_GT(distinct_colours(f.image), 20u);
    // Nothing drawn reaches the image's edge: a label or legend that does is cut off (the residuals' rotated
    // condition names were, with the demo's names).
    EXPECT_EQ(ink_at_edge(f.image, 3), 0u) << name << ": drawn up to the edge (cut off)";
    const fs::path png = out_dir() / (name + ".png");
    f.save(png);
    const Image back = read_png(png);
    EXPECT_EQ(back.width, w);
    EXPECT_EQ(back.height, h);
    EXPECT_EQ(back.rgb, f.image.rgb);
  }
};

}  // namespace

TEST_F(FigureTest, FlowFunctionShowsPointsAndRange) {
  std::vector<FlowFunctionPoint> pts = {{"t = 0 h", 8611, 403, 350, 460},
                                        {"t = 0.5 h", 8611, 9785, 9400, 10100},
                                        {"t = 1 h", 8611, 12132, 11800, 12500}};
  const Figure f = render_flow_function(pts);
  check(f, 1600, 1200, "flow_function");
  EXPECT_LE(f.x.min, 0.0);
  EXPECT_GE(f.x.max, 8611.0);
  EXPECT_GE(f.y.max, 12500.0);
  // Each series colour is present (markers of 18 px).
  for (std::size_t k = 0; k < pts.size(); ++k) EXPECT_GT(count_pixels(f.image, series_colour(k), 10), 100u) << k;
}

TEST_F(FigureTest, RequestedSizeIsHonoured) {
  const Figure f = render_flow_function({{"t = 0 h", 8000, 1000, kNaN, kNaN}}, {800, 500, "small"});
  check(f, 800, 500, "flow_function_small");
  EXPECT_GT(count_pixels(f.image, series_colour(0), 10), 20u);
}

namespace {
// Thesis Table 3.2-like loci: instantaneous (0 h) and time loci (0.5 h, 1 h).
YieldLociInput thesis_loci() {
  YieldLociInput in;
  const double times[] = {0, 0.5, 1.0};
  const double tau_c[] = {49, 2209, 2504};
  const double phi[] = {38.9, 41.4, 45.6};
  for (int k = 0; k < 3; ++k) {
    YieldLocusSeries s;
    s.label = "t = " + std::to_string(times[k]).substr(0, 3) + " h";
    s.tau_c_Pa = tau_c[k];
    s.slope = std::tan(phi[k] * M_PI / 180);
    for (double sig : {800.0, 1600.0, 3200.0}) {
      const double t = s.tau_c_Pa + s.slope * sig;
      s.points.push_back({sig, t, t - 150, t + 150});
    }
    s.preshear.push_back({4000, 3100});
    const double sc = 2 * tau_c[k] * (1 + std::sin(phi[k] * M_PI / 180)) / std::cos(phi[k] * M_PI / 180);
    s.circles.push_back({sc / 2, sc / 2, true});
    if (k == 0) s.circles.push_back({(8611 + 2000) / 2.0, (8611 - 2000) / 2.0, false});
    in.series.push_back(s);
  }
  return in;
}
}  // namespace

TEST_F(FigureTest, YieldLociShowsEverySeriesAndTheCircles) {
  const auto in = thesis_loci();
  const Figure f = render_yield_loci(in);
  check(f, 1600, 1200, "yield_loci");
  EXPECT_LE(f.x.min, 0.0);
  EXPECT_GE(f.x.max, 8611.0);  // the steady-state circle reaches sigma_1
  EXPECT_GE(f.y.max, 3305.0);  // its radius
  EXPECT_NEAR((f.x.max - f.x.min) / (f.y.max - f.y.min), (1600.0 - 240) / (1200.0 - 230), 0.02);  // equal scales
  for (std::size_t k = 0; k < 3; ++k) EXPECT_GT(count_pixels(f.image, series_colour(k), 10), 300u) << k;
}

TEST(Contour, IsoLinesAndIntersectionOfLinearFields) {
  const std::vector<double> mu = {0.1, 0.2, 0.4, 0.6, 0.8, 1.0}, g = {2, 4, 6, 8, 10};
  std::vector<std::vector<double>> a(mu.size(), std::vector<double>(g.size())), b = a;
  for (std::size_t i = 0; i < mu.size(); ++i)
    for (std::size_t j = 0; j < g.size(); ++j) {
      a[i][j] = 1000 + 4000 * mu[i] + 100 * g[j];
      b[i][j] = 2000 + 5000 * mu[i] + 60 * g[j];
    }
  const auto sa = iso_segments(mu, g, a, 3600), sb = iso_segments(mu, g, b, 5000);
  ASSERT_FALSE(sa.empty());
  for (const auto& s : sa) {  // every segment end lies on the exact iso-line (the field is linear)
    EXPECT_NEAR(1000 + 4000 * s.a.x + 100 * s.a.y, 3600, 1e-9);
    EXPECT_NEAR(1000 + 4000 * s.b.x + 100 * s.b.y, 3600, 1e-9);
  }
  const auto p = intersections(sa, sb);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NEAR(p[0].x, 1440.0 / 2600, 1e-9);
  EXPECT_NEAR(p[0].y, 26 - 40 * 1440.0 / 2600, 1e-9);
  EXPECT_TRUE(iso_segments(mu, g, a, 1e9).empty());
  EXPECT_THROW(iso_segments(mu, {2, 1}, a, 0), std::invalid_argument);
}

TEST_F(FigureTest, ContourMarksTheIntersection) {
  ContourInput in;
  in.x_name = "particle-particle static friction mu (-)";
  in.y_name = "surface energy (J/m²)";
  in.x = {0.1, 0.2, 0.4, 0.6, 0.8, 1.0};
  in.y = {2, 4, 6, 8, 10};
  ContourField fa{"1600", "τsh at σn = 1600 Pa", {}, 3600}, fb{"3200", "τsh at σn = 3200 Pa", {}, 5000};
  for (double m : in.x) {
    std::vector<double> ra, rb;
    for (double e : in.y) {
      ra.push_back(1000 + 4000 * m + 100 * e);
      rb.push_back(2000 + 5000 * m + 60 * e);
    }
    fa.values.push_back(ra);
    fb.values.push_back(rb);
  }
  in.fields = {fa, fb};
  const Figure f = render_contour(in);
  check(f, 1600, 1200, "contour");
  EXPECT_DOUBLE_EQ(f.x.min, 0.1);
  EXPECT_DOUBLE_EQ(f.x.max, 1.0);
  EXPECT_DOUBLE_EQ(f.y.max, 10.0);
  EXPECT_DOUBLE_EQ(f.colour.min, 1000 + 400 + 200);
  EXPECT_DOUBLE_EQ(f.colour.max, 1000 + 4000 + 1000);
  EXPECT_GT(count_pixels(f.image, okabe_ito()[6], 12), 150u);  // the intersection marker
  // Without a second target there is no intersection marker.
  in.fields.pop_back();
  const Figure g = render_contour(in, {900, 700, ""});
  check(g, 900, 700, "contour_single");
  EXPECT_LT(count_pixels(g.image, okabe_ito()[6], 12), 10u);
}

namespace {
std::vector<ParityPoint> parity_points(bool one_outside) {
  std::vector<ParityPoint> pts;
  for (double t : {0.0, 0.5, 1.0})
    for (double s : {1600.0, 3200.0}) {
      const double meas = 1300 + 2000 * t + 0.8 * s;
      // names as the analysis gives them (the longest of the bundled data's: "t0.5h_pre4000Pa_sh1600Pa")
      ParityPoint p{"t" + std::to_string(t).substr(0, 3) + "h_pre4000Pa_sh" + std::to_string(int(s)) + "Pa", t, s, meas,
                    meas - 200, meas + 200, meas + 100};
      pts.push_back(p);
    }
  if (one_outside) pts[3].model_Pa = pts[3].measured_Pa + 900;
  return pts;
}
}  // namespace

TEST_F(FigureTest, ParityAndResiduals) {
  const auto pts = parity_points(true);
  const Figure p = render_parity(pts);
  check(p, 1600, 1200, "parity");
  double vmax = 0;
  for (const auto& q : pts) vmax = std::max({vmax, q.model_Pa, q.ci_high_Pa});
  EXPECT_GE(p.x.max, vmax);
  EXPECT_GE(p.y.max, vmax);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_GT(count_pixels(p.image, series_colour(k), 10), 150u) << k;

  const Figure r = render_residuals(pts);
  check(r, 1600, 1200, "residuals");
  EXPECT_GE(r.y.max, 900.0);
  EXPECT_LE(r.y.min, -200.0);
  EXPECT_GT(count_pixels(r.image, okabe_ito()[6], 12), 60u);  // the failing condition is flagged
  check(render_residuals(pts, {800, 600, ""}), 800, 600, "residuals_small");  // the names' margins scale with the size
  // A title longer than the figure is wide: broken into lines at ", " or made smaller, never cut off.
  check(render_parity(pts, {800, 600, "Model vs measurement, thesis-time-consolidation, calibrated EEPA + type C, "
                                      "quarter cell, coarse-graining factor 7"}),
        800, 600, "parity_long_title");
  check(render_parity(pts, {800, 600, "Model_vs_measurement_of_thesis-time-consolidation_calibrated_EEPA_type_C_quarter_cell_factor_7"}),
        800, 600, "parity_long_name");
  const Figure ok = render_residuals(parity_points(false));
  EXPECT_LT(count_pixels(ok.image, okabe_ito()[6], 12), 10u);  // ... and nothing is when all are inside
}

TEST_F(FigureTest, CurvesOverlayMeasuredAndReplayed) {
  CurvesInput in;
  CurveSeries meas{"measured", {}, {}, false, 0}, model{"replayed (DEM)", {}, {}, true, 1};
  for (int k = 0; k <= 600; ++k) {
    const double t = k * 0.5;
    meas.x.push_back(t);
    meas.y.push_back(3500 * (1 - std::exp(-t / 20)) + 50 * std::sin(t));
    model.x.push_back(t);
    model.y.push_back(3300 * (1 - std::exp(-t / 25)));
  }
  in.series = {meas, model};
  const Figure f = render_curves(in);
  check(f, 1600, 1200, "curves");
  EXPECT_DOUBLE_EQ(f.x.min, 0.0);
  EXPECT_DOUBLE_EQ(f.x.max, 300.0);
  EXPECT_GE(f.y.max, 3550.0);
  EXPECT_GT(count_pixels(f.image, series_colour(0), 10), 500u);
  EXPECT_GT(count_pixels(f.image, series_colour(1), 10), 300u);
}

TEST_F(FigureTest, BedShowsTheShearBand) {
  // 20,000 particles in a 40 x 20 x 20 mm box; the upper half moved by up to 5 mm (a band at mid-height).
  ParticleFrame p;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 20000; ++k) {
    const double z = 0.02 * u(rng);
    p.positions.push_back({0.04 * u(rng), 0.02 * u(rng), z});
    p.radii.push_back(0.0004 + 0.0002 * u(rng));
    const double d = 0.005 / (1 + std::exp(-(z - 0.01) / 0.001));
    p.displacement.push_back({d, 0, 0});
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Figure f = render_bed(p);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  check(f, 1600, 1200, "bed");
  // The pipeline's heading for a frame, wider than the figure at the heading's size: broken at ", ", not cut off.
  check(render_bed(p, {}, {1600, 1200, "Particle bed, thesis-yield-locus_t0h_pre4000Pa_sh400Pa_r1:shear, t = 0.341443 s"}),
        1600, 1200, "bed_long_heading");
  EXPECT_LT(secs, 30.0);
  EXPECT_NEAR(f.colour.max, 5.0, 0.05);  // mm
  EXPECT_LT(f.colour.min, 0.01);
  // Both ends of the colour map appear on the particles (left 80 % of the image; the scalar bar is right).
  std::size_t yellow = 0, purple = 0;
  for (int y = 0; y < f.image.height; ++y)
    for (int x = 0; x < f.image.width * 8 / 10; ++x) {
      const auto* px = f.image.pixel(x, y);
      if (px[0] > 150 && px[1] > 140 && px[2] < 90) ++yellow;
      if (px[0] > 35 && px[2] > 55 && px[1] < 30 && px[2] > px[0]) ++purple;
    }
  EXPECT_GT(yellow, 10000u);
  EXPECT_GT(purple, 10000u);
  BedOptions by_coord;
  by_coord.colour_by = BedOptions::Colour::coordination;
  EXPECT_THROW(render_bed(p, by_coord), std::invalid_argument);  // the frame has no coordination numbers
}
