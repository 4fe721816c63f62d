#include "rstdem/rst_analysis/statistics.hpp"

#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <stdexcept>

namespace rstdem::rst {

double student_t_two_sided(double level, int df) {
  if (!(level > 0.0 && level < 1.0)) throw std::invalid_argument("confidence level must lie in (0, 1)");
  if (df < 1) throw std::invalid_argument("Student t needs df >= 1");
  const boost::math::students_t dist(static_cast<double>(df));
  return boost::math::quantile(dist, 0.5 * (1.0 + level));
}

ReplicateStats replicate_stats(const std::vector<double>& values, const std::vector<double>& levels) {
  if (values.empty()) throw std::invalid_argument("replicate_stats: no values");
  ReplicateStats s;
  s.n = static_cast<int>(values.size());
  for (double v : values) s.mean += v;
  s.mean /= s.n;
  if (s.n < 2) return s;
  double ss = 0.0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(ss / (s.n - 1));
  for (double level : levels) {
    const double half = student_t_two_sided(level, s.n - 1) * *s.std / std::sqrt(static_cast<double>(s.n));
    s.cis.push_back({level, s.mean - half, s.mean + half});
  }
  return s;
}

}  // namespace rstdem::rst
