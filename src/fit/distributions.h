// The normal and Student-t quantiles the fit needs (how much a few replicate degrees of
// freedom widen an interval). No dependency beyond <cmath>.
#pragma once

namespace cofsweep::fit {

double normal_cdf(double x);
double normal_quantile(double p);  // 0 < p < 1

// Student t with nu > 0 degrees of freedom (nu need not be an integer); above 1e7 the
// normal distribution.
double student_t_cdf(double x, double nu);
double student_t_quantile(double p, double nu);  // 0 < p < 1

// Chi-square with k > 0 degrees of freedom: P(X <= x), and the upper tail P(X > x)
// computed directly (no cancellation for small tails).
double chi_square_cdf(double x, double k);
double chi_square_upper_tail(double x, double k);

}  // namespace cofsweep::fit
