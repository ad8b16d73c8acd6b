// A small unconstrained minimiser for the few hyperparameters of a Gaussian process.
#pragma once

#include <Eigen/Dense>
#include <functional>

namespace cofsweep::fit {

// value(x, gradient) returns f(x) and writes its gradient; +inf where f is undefined
// (the line search then steps back).
using Objective = std::function<double(const Eigen::VectorXd& x, Eigen::VectorXd& gradient)>;

struct Minimum {
  Eigen::VectorXd x;
  double value = 0;
};

// BFGS with the inverse-Hessian update and a backtracking (Armijo) line search
// (Nocedal & Wright, Numerical Optimization, 2nd ed. 2006, algorithm 6.1). Stops at a
// gradient below `gradient_tolerance` (max norm), a step that no longer changes x or f,
// or after `max_iterations`.
Minimum minimize_bfgs(const Objective& objective, Eigen::VectorXd x0, int max_iterations = 100,
                      double gradient_tolerance = 1e-6);

}  // namespace cofsweep::fit
