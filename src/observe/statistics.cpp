#include "observe/statistics.h"

#include <cmath>
#include <limits>
#include <numeric>

namespace cofsweep::observe {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double sum_of_squares(std::span<const double> v, double m) {
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return s;
}
}  // namespace

double mean(std::span<const double> values) {
  if (values.empty()) return kNaN;
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

SampleStatistics sample_statistics(std::span<const double> values) {
  SampleStatistics s;
  s.n = values.size();
  s.mean = mean(values);
  if (s.n < 2) {
    s.sd = s.sem = kNaN;
    return s;
  }
  s.sd = std::sqrt(sum_of_squares(values, s.mean) / static_cast<double>(s.n - 1));
  s.sem = s.sd / std::sqrt(static_cast<double>(s.n));
  return s;
}

double pooled_sd(const std::vector<std::vector<double>>& groups) {
  double ss = 0;
  std::size_t dof = 0;
  for (const auto& g : groups) {
    if (g.size() < 2) continue;
    ss += sum_of_squares(g, mean(g));
    dof += g.size() - 1;
  }
  return dof > 0 ? std::sqrt(ss / static_cast<double>(dof)) : kNaN;
}

}  // namespace cofsweep::observe
