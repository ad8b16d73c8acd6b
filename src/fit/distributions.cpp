#include "fit/distributions.h"

#include <cmath>
#include <stdexcept>
#include <utility>
#include <algorithm>

namespace cofsweep::fit {

namespace {

constexpr double kNormalDof = 1e7;

// Continued fraction of the regularised incomplete beta function I_x(a, b), modified
// Lentz method (Press et al., Numerical Recipes, 3rd ed. 2007, section 6.4).
double beta_continued_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  const double qab = a + b, qap = a + 1, qam = a - 1;
  double c = 1, d = 1 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 300; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-15) break;
  }
  return h;
}

double regularized_incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
  // The fraction converges fast for x < (a + 1) / (a + b + 2); use the symmetry otherwise.
  if (x < (a + 1) / (a + b + 2)) return front * beta_continued_fraction(a, b, x) / a;
  return 1 - front * beta_continued_fraction(b, a, 1 - x) / b;
}

// The regularised lower incomplete gamma function P(a, x) (and Q = 1 - P): the series for
// x < a + 1, the continued fraction (modified Lentz) otherwise (Press et al., Numerical
// Recipes, 3rd ed. 2007, section 6.2). Returns {P, Q}, each without cancellation.
std::pair<double, double> regularized_gamma(double a, double x) {
  if (x <= 0) return {0.0, 1.0};
  const double front = std::exp(-x + a * std::log(x) - std::lgamma(a));
  if (x < a + 1) {
    double term = 1 / a, sum = term;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    const double p = std::min(1.0, front * sum);
    return {p, 1 - p};
  }
  constexpr double kTiny = 1e-300;
  double b = x + 1 - a, c = 1 / kTiny, d = 1 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-16) break;
  }
  const double q = std::min(1.0, front * h);
  return {1 - q, q};
}

// The x with cdf(x) = p for an increasing cdf, by bisection (called a few times per
// proposal: speed does not matter, robustness does).
template <class Cdf>
double invert(const Cdf& cdf, double p) {
  if (!(p > 0 && p < 1)) throw std::invalid_argument("quantile: p must lie in (0, 1)");
  double lo = -1, hi = 1;
  while (cdf(lo) > p) lo *= 2;
  while (cdf(hi) < p) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-14 * (1 + std::abs(lo)); ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double normal_quantile(double p) { return invert(normal_cdf, p); }

double student_t_cdf(double x, double nu) {
  if (nu > kNormalDof) return normal_cdf(x);
  const double tail = 0.5 * regularized_incomplete_beta(0.5 * nu, 0.5, nu / (nu + x * x));
  return x > 0 ? 1 - tail : tail;
}

double student_t_quantile(double p, double nu) {
  if (!(nu > 0)) throw std::invalid_argument("student_t_quantile: nu must be positive");
  return invert([nu](double x) { return student_t_cdf(x, nu); }, p);
}

double chi_square_cdf(double x, double k) {
  if (!(k > 0)) throw std::invalid_argument("chi-square: k must be positive");
  return regularized_gamma(0.5 * k, 0.5 * x).first;
}

double chi_square_upper_tail(double x, double k) {
  if (!(k > 0)) throw std::invalid_argument("chi-square: k must be positive");
  return regularized_gamma(0.5 * k, 0.5 * x).second;
}

}  // namespace cofsweep::fit
