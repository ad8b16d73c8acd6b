// Statistics of replicate results (seeds): the one definition of mean, standard
// deviation and standard error that the summary, the plots, the validation and the fit use.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace cofsweep::observe {

struct SampleStatistics {
  std::size_t n = 0;
  double mean = 0;  // NaN for n = 0
  double sd = 0;    // sample standard deviation (n - 1 in the denominator); NaN for n < 2
  double sem = 0;   // standard error of the mean, sd / sqrt(n); NaN for n < 2
};

SampleStatistics sample_statistics(std::span<const double> values);
double mean(std::span<const double> values);  // NaN for an empty span

// The single-run standard deviation pooled over groups of replicates (each group one
// parameter set): sqrt(sum_g (n_g - 1) s_g^2 / sum_g (n_g - 1)); groups of one are
// skipped; NaN if no group has two members.
double pooled_sd(const std::vector<std::vector<double>>& groups);

}  // namespace cofsweep::observe
