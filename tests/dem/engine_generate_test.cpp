// Portable random numbers, truncated normal sizes (number and volume basis), insertion without overlap.
#include <gtest/gtest.h>

#include "engine_test_util.hpp"

namespace rstdem::dem {
namespace {

TEST(EngineGenerate, PortableRngAndNormalQuantile) {
  PortableRng rng(5489);
  std::uint64_t v = 0;
  for (int k = 0; k < 10000; ++k) v = rng.engine()();
  EXPECT_EQ(v, 9981545732273789042ull);  // fixed by the C++ standard for mt19937_64
  EXPECT_NEAR(normal_quantile(0.9), 1.2815515655446004, 1e-13);
  EXPECT_NEAR(normal_quantile(0.025), -1.959963984540054, 1e-13);
  for (double p : {1e-6, 0.01, 0.3, 0.5, 0.77, 0.999}) EXPECT_NEAR(normal_cdf(normal_quantile(p)), p, 1e-14 + 1e-12 * p);
}

TEST(EngineGenerate, TruncatedNormalByNumberAndByVolume) {
  const auto d = SizeDistribution::at_quantiles(100e-6, 20e-6, 0.1, 0.9, false);
  EXPECT_NEAR(d.min_diameter_m, 100e-6 - 1.2815515655446004 * 20e-6, 1e-15);
  PortableRng rng(1);
  const auto a = sample_diameters(d, rng, 20000);
  double mean = 0;
  for (double x : a) {
    ASSERT_GE(x, d.min_diameter_m);
    ASSERT_LE(x, d.max_diameter_m);
    mean += x / a.size();
  }
  EXPECT_NEAR(mean, 100e-6, 0.5e-6);  // symmetric truncation keeps the mean
  // Volume basis: the volume-weighted mean sum d^4 / sum d^3 is the distribution's mean.
  auto dv = d;
  dv.volume_weighted = true;
  PortableRng rng2(2);
  const auto b = sample_diameters(dv, rng2, 40000);
  double s3 = 0, s4 = 0, nmean = 0;
  for (double x : b) { s3 += x * x * x; s4 += x * x * x * x; nmean += x / b.size(); }
  EXPECT_NEAR(s4 / s3, 100e-6, 0.7e-6);
  EXPECT_LT(nmean, 99e-6) << "by number, volume-weighted sizes are smaller on average";
  PortableRng rng3(3);
  const auto c = sample_diameters_for_volume(d, rng3, 1e-9);
  double vol = 0;
  for (double x : c) vol += std::numbers::pi / 6 * x * x * x;
  EXPECT_GE(vol, 1e-9);
  EXPECT_LT(vol - std::numbers::pi / 6 * std::pow(c.back(), 3), 1e-9);
  // Same seed, same diameters.
  PortableRng r1(77), r2(77);
  EXPECT_EQ(sample_diameters(d, r1, 100), sample_diameters(d, r2, 100));
}

TEST(EngineGenerate, InsertionWithoutOverlapInBoxAndSector) {
  System s;
  s.materials = {{1000.0, false}};
  PortableRng rng(4);
  const InsertionRegion ann = test::quarter_annulus(0.02, 0.03, 0.01);
  const SizeDistribution d{1e-3, 0.2e-3, 0.7e-3, 1.3e-3, false};
  insert_without_overlap(s, ann, sample_diameters(d, rng, 500), 0, rng);
  InsertionRegion box;
  box.lo = Vec3(-0.01, -0.01, 0.02);
  box.hi = Vec3(0.0, 0.0, 0.03);
  insert_without_overlap(s, box, sample_diameters(d, rng, 300), 0, rng);
  const Particles& p = s.particles;
  ASSERT_EQ(p.size(), 800u);
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = i + 1; j < p.size(); ++j)
      ASSERT_GE((p.position_m[i] - p.position_m[j]).norm(), p.radius_m[i] + p.radius_m[j]) << i << " " << j;
    const Vec3& x = p.position_m[i];
    if (i < 500) {
      const double rho = std::hypot(x.x(), x.y());
      EXPECT_GE(rho - p.radius_m[i], 0.02);
      EXPECT_LE(rho + p.radius_m[i], 0.03);
      EXPECT_GE(x.x(), 0.0);
      EXPECT_GE(x.y(), 0.0);
    }
  }
  // Overfull: an error naming how many fitted, never a silent drop.
  System t;
  t.materials = {{1000.0, false}};
  InsertionRegion tiny;
  tiny.lo = Vec3(0, 0, 0);
  tiny.hi = Vec3(0.003, 0.003, 0.003);
  EXPECT_THROW(insert_without_overlap(t, tiny, std::vector<double>(50, 1e-3), 0, rng, 2000), std::runtime_error);
}

}  // namespace
}  // namespace rstdem::dem
