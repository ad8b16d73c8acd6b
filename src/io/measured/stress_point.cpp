#include "measured/stress_point.h"

#include <algorithm>

namespace cofsweep::measured {

StressPoint steady_preshear_point(const std::vector<StressPoint>& samples, std::size_t steady_samples) {
  const std::size_t n = std::min(samples.size(), std::max<std::size_t>(steady_samples, 1));
  StressPoint mean;
  for (std::size_t i = samples.size() - n; i < samples.size(); ++i) {
    mean.sigma_pa += samples[i].sigma_pa;
    mean.tau_pa += samples[i].tau_pa;
  }
  mean.sigma_pa /= static_cast<double>(n);
  mean.tau_pa /= static_cast<double>(n);
  return mean;
}

StressPoint failure_point(const std::vector<StressPoint>& samples) {
  return *std::max_element(samples.begin(), samples.end(),
                           [](const StressPoint& a, const StressPoint& b) { return a.tau_pa < b.tau_pa; });
}

}  // namespace cofsweep::measured
