#pragma once
// Replicate statistics: mean, sample standard deviation and two-sided Student-t confidence intervals (§5).
#include <optional>
#include <utility>
#include <vector>

namespace rstdem::rst {

/// Two-sided quantile t_{(1+level)/2, df} from Boost.Math (level 0.95 -> t(0.975, df)).
double student_t_two_sided(double level, int df);

struct ConfidenceInterval {
  double level = 0.0;
  double low = 0.0, high = 0.0;
};

struct ReplicateStats {
  int n = 0;
  double mean = 0.0;
  std::optional<double> std;               ///< sample std (N-1), needs n >= 2
  std::vector<ConfidenceInterval> cis;     ///< one per requested level, empty when n < 2
};

/// Derived quantities are computed per replicate first, then summarised here (never propagate a CI through
/// the Mohr construction, §5). Throws std::invalid_argument for an empty sample or a level outside (0, 1).
ReplicateStats replicate_stats(const std::vector<double>& values, const std::vector<double>& levels);

}  // namespace rstdem::rst
