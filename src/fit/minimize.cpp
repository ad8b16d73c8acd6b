#include "fit/minimize.h"

#include <cmath>

namespace cofsweep::fit {

Minimum minimize_bfgs(const Objective& objective, Eigen::VectorXd x0, int max_iterations, double gradient_tolerance) {
  const Eigen::Index n = x0.size();
  // A step longer than this (in the caller's coordinates) is shortened: the first
  // iterations use the identity as Hessian and would otherwise jump across the domain.
  constexpr double kMaxStep = 2.0;
  Eigen::VectorXd x = std::move(x0), g(n), g_new(n);
  double f = objective(x, g);
  if (!std::isfinite(f)) return {x, f};
  Eigen::MatrixXd h = Eigen::MatrixXd::Identity(n, n);
  for (int it = 0; it < max_iterations && g.lpNorm<Eigen::Infinity>() > gradient_tolerance; ++it) {
    Eigen::VectorXd p = -h * g;
    if (g.dot(p) >= 0) {  // lost descent (rounding): restart from steepest descent
      h.setIdentity();
      p = -g;
    }
    const double longest = p.lpNorm<Eigen::Infinity>();
    if (longest > kMaxStep) p *= kMaxStep / longest;
    const double slope = g.dot(p);
    double t = 1, f_new = 0;
    Eigen::VectorXd x_new;
    for (;;) {
      x_new = x + t * p;
      f_new = objective(x_new, g_new);
      if (std::isfinite(f_new) && f_new <= f + 1e-4 * t * slope) break;
      t *= 0.5;
      if (t < 1e-10) return {x, f};
    }
    const Eigen::VectorXd s = x_new - x, y = g_new - g;
    const double f_change = f - f_new;
    x = x_new;
    g = g_new;
    f = f_new;
    if (s.lpNorm<Eigen::Infinity>() < 1e-10 || f_change <= 1e-12 * (1 + std::abs(f))) break;
    const double sy = s.dot(y);
    if (sy > 1e-12) {  // curvature condition; otherwise keep the previous h
      const double rho = 1 / sy;
      const Eigen::MatrixXd m = Eigen::MatrixXd::Identity(n, n) - rho * s * y.transpose();
      h = m * h * m.transpose() + rho * s * s.transpose();
    }
  }
  return {x, f};
}

}  // namespace cofsweep::fit
