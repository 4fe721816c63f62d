// Test vectors A-D and edge cases of rst-analysis.md §7; Jenike class edges.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "rstdem/rst_analysis/yield_locus.hpp"

using namespace rstdem::rst;

namespace {
// The vectors are printed with a fixed number of decimals; compare to 1e-6 relative, or to half a unit of the last
// printed digit when the printed value carries fewer digits than that.
void expect_digits(double actual, double printed, int decimals) {
  const double tol = std::max(1e-6 * std::abs(printed), 0.5 * std::pow(10.0, -decimals));
  EXPECT_NEAR(actual, printed, tol);
}
double tan_deg(double d) { return std::tan(d * std::numbers::pi / 180.0); }
}  // namespace

TEST(YieldLocus, VectorA_Analytic) {
  const double a = tan_deg(30.0);
  EXPECT_NEAR(unconfined_yield_strength(100.0, a), 346.410162, 346.410162 * 1e-6);
  const auto c = steady_state_circle(100.0, a, 1000.0, 586.602540);
  ASSERT_TRUE(c);
  expect_digits(c->centre_Pa, 1000.0, 6);
  expect_digits(c->radius_Pa, 586.602540, 6);
  expect_digits(c->sigma_1_Pa, 1586.602540, 6);
  expect_digits(c->sigma_2_Pa, 413.397460, 6);
  expect_digits(c->sigma_tangent_Pa, 706.698730, 6);
  expect_digits(c->sigma_1_Pa / unconfined_yield_strength(100.0, a), 4.580127, 6);
  expect_digits(c->phi_e_deg, 35.916283, 6);
  expect_digits(steady_state_friction_angle_deg(1000.0, 586.602540), 30.395994, 6);
  expect_digits(*steady_state_sigma_1_larger_root(100.0, a, 1000.0, 586.602540), 2759.807621, 6);
}

TEST(YieldLocus, VectorB_ThreePoints) {
  const auto q = derive_locus({1000, 2500, 4000}, {1150, 1980, 2790}, 5000.0, 3250.0, std::nullopt);
  ASSERT_TRUE(q.fit);
  expect_digits(q.fit->slope, 0.546667, 6);
  expect_digits(*q.phi_lin_deg, 28.6640, 4);
  expect_digits(q.fit->tau_c_Pa, 606.6667, 4);
  expect_digits(*q.fit->slope_se, 0.003849, 6);
  expect_digits(*q.fit->tau_c_se_Pa, 10.7152, 4);
  expect_digits(*q.fit->r_squared, 0.999950, 6);
  expect_digits(*q.sigma_c_Pa, 2046.0868, 4);
  expect_digits(*q.sigma_1_Pa, 9333.6626, 4);
  expect_digits(*q.sigma_2_Pa, 2562.6852, 4);
  expect_digits(*q.ff_c, 4.5617, 4);
  expect_digits(*q.phi_e_deg, 34.6920, 4);
  expect_digits(*q.phi_sf_deg, 33.0239, 4);
  EXPECT_EQ(*q.flow_class, "easy-flowing");
  const auto c = steady_state_circle(q.fit->tau_c_Pa, q.fit->slope, 5000.0, 3250.0);
  expect_digits(c->sigma_tangent_Pa, 4324.2510, 4);
  EXPECT_LT(c->sigma_tangent_Pa, 5000.0);  // the physical root touches the locus left of the preshear point
  expect_digits(*steady_state_sigma_1_larger_root(q.fit->tau_c_Pa, q.fit->slope, 5000.0, 3250.0), 11931.0568, 4);
  EXPECT_TRUE(q.warnings.empty());
}

TEST(YieldLocus, VectorC_FourPoints) {
  const auto q = derive_locus({400, 800, 1200, 1600}, {520, 790, 1050, 1310}, 2000.0, 1480.0, std::nullopt);
  ASSERT_TRUE(q.fit);
  expect_digits(q.fit->slope, 0.657500, 6);
  expect_digits(*q.phi_lin_deg, 33.3249, 4);
  expect_digits(q.fit->tau_c_Pa, 260.0, 4);
  expect_digits(*q.fit->slope_se, 0.004330, 6);
  expect_digits(*q.fit->tau_c_se_Pa, 4.7434, 4);
  expect_digits(*q.sigma_c_Pa, 964.2308, 4);
  expect_digits(*q.sigma_1_Pa, 3921.5537, 4);
  expect_digits(*q.sigma_2_Pa, 860.0891, 4);
  expect_digits(*q.ff_c, 4.0670, 4);
  EXPECT_EQ(*q.flow_class, "easy-flowing");  // just above the 4 boundary
  expect_digits(*q.phi_e_deg, 39.8107, 4);
  expect_digits(*q.phi_sf_deg, 36.5014, 4);
  expect_digits(*steady_state_sigma_1_larger_root(260.0, 0.6575, 2000.0, 1480.0), 5919.4597, 4);
}

TEST(YieldLocus, VectorD_TimeConsolidation) {
  const auto b = derive_locus({1000, 2500, 4000}, {1150, 1980, 2790}, 5000.0, 3250.0, std::nullopt);
  const auto circle = steady_state_circle(b.fit->tau_c_Pa, b.fit->slope, 5000.0, 3250.0);
  const auto d = derive_locus({1000, 2500, 4000}, {1450, 2290, 3110}, 5000.0, 3250.0, std::nullopt, circle);
  expect_digits(d.fit->slope, 0.553333, 6);
  expect_digits(*d.phi_lin_deg, 28.9572, 4);
  expect_digits(d.fit->tau_c_Pa, 900.0, 4);
  expect_digits(*d.sigma_c_Pa, 3053.1864, 4);
  expect_digits(*d.sigma_1_Pa, 9333.6626, 4);  // from the instantaneous locus, not the time locus
  expect_digits(*d.ff_c, 3.0570, 4);
  EXPECT_EQ(*d.flow_class, "cohesive");
}

TEST(YieldLocus, NegativeCohesionGivesNoSigmaCAndAWarning) {
  const auto q = derive_locus({1000, 2000, 3000}, {500, 1100, 1700}, 4000.0, 2200.0, std::nullopt);
  ASSERT_TRUE(q.fit);
  EXPECT_LT(q.fit->tau_c_Pa, 0.0);
  EXPECT_FALSE(q.sigma_c_Pa);
  EXPECT_FALSE(q.ff_c);
  EXPECT_EQ(q.flow_class.value_or(""), "free-flowing");
  ASSERT_FALSE(q.warnings.empty());
  EXPECT_NE(q.warnings.front().find("tau_c"), std::string::npos);
}

TEST(YieldLocus, NonPositiveSlopeWarns) {
  const auto flat = derive_locus({1000, 2000, 3000}, {800, 800, 800}, 4000.0, 700.0, std::nullopt);
  EXPECT_DOUBLE_EQ(flat.fit->slope, 0.0);
  EXPECT_FALSE(flat.warnings.empty());
  EXPECT_NEAR(*flat.sigma_c_Pa, 1600.0, 1e-9);  // a = 0: sigma_c = 2 tau_c
  const auto down = derive_locus({1000, 2000, 3000}, {900, 800, 700}, 4000.0, 500.0, std::nullopt);
  EXPECT_LT(down.fit->slope, 0.0);
  EXPECT_FALSE(down.sigma_c_Pa);
  EXPECT_FALSE(down.sigma_1_Pa);
  EXPECT_GE(down.warnings.size(), 2u);
}

TEST(YieldLocus, PreshearAboveLocusHasNoCircle) {
  // tau_Y(5000) = 3340 (vector B); a preshear point at 3400 Pa lies above the locus.
  EXPECT_FALSE(steady_state_circle(606.6667, 0.546667, 5000.0, 3400.0));
  const auto q = derive_locus({1000, 2500, 4000}, {1150, 1980, 2790}, 5000.0, 3400.0, std::nullopt);
  EXPECT_TRUE(q.sigma_c_Pa);
  EXPECT_FALSE(q.sigma_1_Pa);
  EXPECT_FALSE(q.ff_c);
  bool warned = false;
  for (const auto& w : q.warnings) warned = warned || w.find("above the linearized locus") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(YieldLocus, PreshearOnLocusIsTheDoubleRoot) {
  const double tc = 606.6667, a = 0.546667, p = 5000.0, k = std::sqrt(1 + a * a);
  const auto c = steady_state_circle(tc, a, p, tc + a * p);
  ASSERT_TRUE(c);
  const double tangent_at_pre = p * k * k + tc * a + k * (tc + a * p);  // MercuryDPM computeSimpleFFc
  EXPECT_NEAR(c->sigma_1_Pa, tangent_at_pre, 1e-9 * tangent_at_pre);
  EXPECT_NEAR(*steady_state_sigma_1_larger_root(tc, a, p, tc + a * p), c->sigma_1_Pa, 1e-9 * c->sigma_1_Pa);
  // Vector B's "tangent-at-sigma_pre approximation" is this double root for B's own fit.
  const auto b = fit_line({1000, 2500, 4000}, {1150, 1980, 2790});
  expect_digits(steady_state_circle(b.tau_c_Pa, b.slope, p, b.tau_c_Pa + b.slope * p)->sigma_1_Pa, 10632.3597, 4);
}

TEST(YieldLocus, TwoPointsHaveNoStandardErrors) {
  const auto q = derive_locus({1000, 3000}, {1000, 2000}, 4000.0, 2200.0, std::nullopt);
  ASSERT_TRUE(q.fit);
  EXPECT_NEAR(q.fit->slope, 0.5, 1e-12);
  EXPECT_NEAR(q.fit->tau_c_Pa, 500.0, 1e-9);
  EXPECT_FALSE(q.fit->slope_se);
  EXPECT_FALSE(q.fit->tau_c_se_Pa);
  EXPECT_TRUE(q.sigma_1_Pa);
}

TEST(YieldLocus, FewerThanTwoPointsGiveWarningsNotNumbers) {
  const auto q = derive_locus({1000}, {800}, 4000.0, 2200.0, std::nullopt);
  EXPECT_FALSE(q.fit);
  EXPECT_FALSE(q.sigma_c_Pa);
  EXPECT_FALSE(q.ff_c);
  ASSERT_EQ(q.warnings.size(), 1u);
  const auto same_sigma = derive_locus({1000, 1000}, {800, 900}, 4000.0, 2200.0, std::nullopt);
  EXPECT_FALSE(same_sigma.fit);
  EXPECT_FALSE(same_sigma.warnings.empty());
}

TEST(FlowClass, JenikeEdgesAreLowerInclusive) {
  EXPECT_EQ(flow_class(std::nextafter(1.0, 0.0)), "not flowing");
  EXPECT_EQ(flow_class(1.0), "very cohesive");
  EXPECT_EQ(flow_class(std::nextafter(2.0, 0.0)), "very cohesive");
  EXPECT_EQ(flow_class(2.0), "cohesive");
  EXPECT_EQ(flow_class(std::nextafter(4.0, 0.0)), "cohesive");
  EXPECT_EQ(flow_class(4.0), "easy-flowing");
  EXPECT_EQ(flow_class(std::nextafter(10.0, 0.0)), "easy-flowing");
  EXPECT_EQ(flow_class(10.0), "free-flowing");
  EXPECT_EQ(flow_class(0.88), "not flowing");
  EXPECT_EQ(flow_class(21.4), "free-flowing");
}

TEST(YieldLocus, FfRhoScalesWithBulkDensity) {
  const auto q = derive_locus({1000, 2500, 4000}, {1150, 1980, 2790}, 5000.0, 3250.0, 800.0);
  ASSERT_TRUE(q.ff_rho);
  EXPECT_NEAR(*q.ff_rho, *q.ff_c * 0.8, 1e-12);
}
