// The DEM's seed-to-seed scatter of the features, pooled over replicate groups (runs at
// one parameter point with different seeds): the single-run covariance about f(theta).
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "fit/scatter_model.h"

namespace cofsweep::fit {

struct SeedScatter {
  ScatterModel model = ScatterModel::constant;
  // K x K: of one run's features about f (constant), or of features / f - 1 (proportional).
  Eigen::MatrixXd covariance;
  double dof = 0;        // sum over the groups of (runs - 1)
  double shrinkage = 0;  // lambda: the correlations of the pooled estimate times (1 - lambda)

  // The covariance of one run's features at a point where they are f on average.
  Eigen::MatrixXd at(const Eigen::VectorXd& f) const;
};

// Pooled within-group covariance, S = sum_g sum_i (y_gi - ybar_g)(y_gi - ybar_g)^T /
// sum_g (n_g - 1), with its correlations shrunk towards zero by the intensity of Schafer &
// Strimmer (2005, Stat. Appl. Genet. Mol. Biol. 4:32, target "D"), lambda = sum_{k != l}
// var(r_kl) / sum_{k != l} r_kl^2, with the normal-theory var(r_kl) = (1 - r_kl^2)^2 / dof.
// Independent features (sample correlations ~ 1/sqrt(dof)) come out nearly diagonal;
// strongly correlated ones keep their correlation. Groups of one run carry no scatter and
// are skipped; dof = 0 if no group has two runs.
SeedScatter pool_seed_scatter(const std::vector<std::vector<Eigen::VectorXd>>& groups, ScatterModel model);

// The degrees of freedom of the Student t that replaces the normal likelihood when the
// seed variance, a share `seed_share` of the likelihood variance, is estimated with
// `dof` degrees of freedom: Welch-Satterthwaite, nu = dof / share^2 (the other parts of
// the variance are known). Infinite (1e300) without seed scatter.
double likelihood_dof(double dof, double seed_share);

}  // namespace cofsweep::fit
