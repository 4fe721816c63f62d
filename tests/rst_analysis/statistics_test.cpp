// Student-t quantiles and the replicate example of rst-analysis.md §5.
#include <gtest/gtest.h>

#include <cmath>

#include "rstdem/rst_analysis/statistics.hpp"

using namespace rstdem::rst;

TEST(Statistics, StudentTQuantilesMatchTable) {
  EXPECT_NEAR(student_t_two_sided(0.80, 2), 1.885618, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.95, 2), 4.302653, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.90, 2), 2.919986, 1e-6);  // = one-sided 95 %
  EXPECT_NEAR(student_t_two_sided(0.80, 1), 3.077684, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.80, 3), 1.637744, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.80, 4), 1.533206, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.95, 1), 12.706205, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.95, 3), 3.182446, 1e-6);
  EXPECT_NEAR(student_t_two_sided(0.95, 4), 2.776445, 1e-6);
}

TEST(Statistics, DfTwoClosedForm) {
  for (double level : {0.5, 0.8, 0.9, 0.95, 0.99}) {
    const double u = level;  // u = 2q - 1 with q = (1 + level)/2
    EXPECT_NEAR(student_t_two_sided(level, 2), u * std::sqrt(2.0 / (1.0 - u * u)), 1e-9) << level;
  }
}

TEST(Statistics, FfcExampleIntervals) {
  const auto s = replicate_stats({4.52, 4.31, 4.70}, {0.8, 0.95});
  EXPECT_EQ(s.n, 3);
  EXPECT_NEAR(s.mean, 4.51, 1e-12);
  EXPECT_NEAR(*s.std, 0.195192, 1e-6);
  ASSERT_EQ(s.cis.size(), 2u);
  EXPECT_NEAR(s.cis[0].low, 4.297502, 1e-6);
  EXPECT_NEAR(s.cis[0].high, 4.722498, 1e-6);
  EXPECT_NEAR(s.cis[1].low, 4.025116, 1e-6);
  EXPECT_NEAR(s.cis[1].high, 4.994884, 1e-6);
}

TEST(Statistics, SingleValueHasNoInterval) {
  const auto s = replicate_stats({3.0}, {0.8});
  EXPECT_EQ(s.n, 1);
  EXPECT_FALSE(s.std);
  EXPECT_TRUE(s.cis.empty());
  EXPECT_THROW(replicate_stats({}, {0.8}), std::invalid_argument);
  EXPECT_THROW(replicate_stats({1.0, 2.0}, {1.0}), std::invalid_argument);
}
