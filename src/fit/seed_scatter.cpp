#include "fit/seed_scatter.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cofsweep::fit {

Eigen::MatrixXd SeedScatter::at(const Eigen::VectorXd& f) const {
  if (model == ScatterModel::constant) return covariance;
  const Eigen::VectorXd a = f.cwiseAbs();
  return a.asDiagonal() * covariance * a.asDiagonal();
}

SeedScatter pool_seed_scatter(const std::vector<std::vector<Eigen::VectorXd>>& groups, ScatterModel model) {
  if (groups.empty() || groups.front().empty()) throw std::invalid_argument("seed scatter: no runs");
  const Eigen::Index k = groups.front().front().size();
  SeedScatter s{.model = model, .covariance = Eigen::MatrixXd::Zero(k, k)};
  for (const auto& g : groups) {
    if (g.size() < 2) continue;
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(k);
    for (const auto& y : g) mean += y;
    mean /= static_cast<double>(g.size());
    Eigen::VectorXd scale = Eigen::VectorXd::Ones(k);
    if (model == ScatterModel::proportional) {
      if ((mean.array() == 0).any())
        throw std::invalid_argument("seed scatter: a scatter proportional to the features needs features != 0");
      scale = mean.cwiseAbs();
    }
    for (const auto& y : g) {
      const Eigen::VectorXd r = (y - mean).cwiseQuotient(scale);
      s.covariance += r * r.transpose();
    }
    s.dof += static_cast<double>(g.size() - 1);
  }
  if (s.dof == 0) return s;
  s.covariance /= s.dof;
  if (k == 1) return s;
  const Eigen::VectorXd sd = s.covariance.diagonal().cwiseSqrt();
  double var_sum = 0, r2_sum = 0;
  for (Eigen::Index a = 0; a < k; ++a)
    for (Eigen::Index b = 0; b < k; ++b) {
      if (a == b || sd(a) == 0 || sd(b) == 0) continue;
      const double r = s.covariance(a, b) / (sd(a) * sd(b));
      var_sum += (1 - r * r) * (1 - r * r) / s.dof;
      r2_sum += r * r;
    }
  s.shrinkage = r2_sum > 0 ? std::clamp(var_sum / r2_sum, 0.0, 1.0) : 1.0;
  const Eigen::MatrixXd diagonal = s.covariance.diagonal().asDiagonal();
  s.covariance = (1 - s.shrinkage) * s.covariance + s.shrinkage * diagonal;
  return s;
}

double likelihood_dof(double dof, double seed_share) {
  if (!(seed_share > 0)) return 1e300;
  return dof / (seed_share * seed_share);
}

}  // namespace cofsweep::fit
