#include "fit/posterior.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "fit/distributions.h"
#include "fit/random.h"

namespace cofsweep::fit {

UnitGrid::UnitGrid(std::vector<std::size_t> points_per_dimension) : points_(std::move(points_per_dimension)) {
  if (points_.empty()) throw std::invalid_argument("grid: at least one dimension");
  for (const std::size_t n : points_) {
    if (n == 0) throw std::invalid_argument("grid: at least one point per dimension");
    stride_.push_back(size_);
    size_ *= n;
  }
}

Eigen::MatrixXd UnitGrid::centres() const {
  Eigen::MatrixXd c(static_cast<Eigen::Index>(dimension()), static_cast<Eigen::Index>(size_));
  for (std::size_t i = 0; i < size_; ++i)
    for (std::size_t j = 0; j < dimension(); ++j)
      c(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(i)) =
          (static_cast<double>(index(i, j)) + 0.5) / static_cast<double>(points_[j]);
  return c;
}

FeatureLikelihood::FeatureLikelihood(Eigen::Index features, double dof) : dof_(dof), llt_(features), z_(features) {
  const double k = static_cast<double>(features);
  if (dof_ >= 1e7)
    constant_ = -0.5 * k * std::log(2 * std::numbers::pi);
  else
    constant_ = std::lgamma(0.5 * (dof_ + k)) - std::lgamma(0.5 * dof_) - 0.5 * k * std::log(dof_ * std::numbers::pi);
}

double FeatureLikelihood::operator()(const Eigen::VectorXd& residual, const Eigen::MatrixXd& covariance) {
  llt_.compute(covariance);
  if (llt_.info() != Eigen::Success) throw std::runtime_error("likelihood: the feature covariance is not positive");
  z_ = llt_.matrixL().solve(residual);
  const double q = z_.squaredNorm();
  const double half_log_det = llt_.matrixLLT().diagonal().array().log().sum();
  const double k = static_cast<double>(residual.size());
  if (dof_ >= 1e7) return constant_ - half_log_det - 0.5 * q;
  return constant_ - half_log_det - 0.5 * (dof_ + k) * std::log1p(q / dof_);
}

GridPosterior::GridPosterior(UnitGrid grid, const Eigen::VectorXd& log_density) : grid_(std::move(grid)) {
  if (static_cast<std::size_t>(log_density.size()) != grid_.size())
    throw std::invalid_argument("posterior: one log density per grid cell");
  const double top = log_density.maxCoeff();
  if (!std::isfinite(top)) throw std::runtime_error("posterior: the log density has no finite maximum");
  p_ = (log_density.array() - top).exp().matrix();
  p_ /= p_.sum();
}

Eigen::VectorXd GridPosterior::marginal(std::size_t j) const {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(grid_.points(j)));
  for (std::size_t i = 0; i < grid_.size(); ++i)
    m(static_cast<Eigen::Index>(grid_.index(i, j))) += p_(static_cast<Eigen::Index>(i));
  return m;
}

double GridPosterior::quantile(std::size_t j, double p) const {
  const Eigen::VectorXd m = marginal(j);
  const double n = static_cast<double>(m.size());
  double below = 0;
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    if (below + m(i) >= p && m(i) > 0) return (static_cast<double>(i) + (p - below) / m(i)) / n;
    below += m(i);
  }
  return 1.0;
}

std::pair<double, double> GridPosterior::profile_interval(std::size_t j, double confidence) const {
  const auto n = static_cast<Eigen::Index>(grid_.points(j));
  Eigen::VectorXd profile = Eigen::VectorXd::Zero(n);
  for (std::size_t i = 0; i < grid_.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(grid_.index(i, j));
    profile(k) = std::max(profile(k), p_(static_cast<Eigen::Index>(i)));
  }
  const double z = normal_quantile(0.5 * (1 + confidence));
  const Eigen::ArrayXd log_profile = profile.array().log();
  const double threshold = log_profile.maxCoeff() - 0.5 * z * z;
  Eigen::Index first = 0, last = n - 1;
  while (log_profile(first) < threshold) ++first;
  while (log_profile(last) < threshold) --last;
  const double width = 1.0 / static_cast<double>(n);
  // Where the density crosses the threshold between two centres (1: at the inner one,
  // when the outer density is zero in double precision).
  auto crossing = [&](Eigen::Index outer, Eigen::Index inner) {
    const double a = log_profile(outer), b = log_profile(inner);
    return std::isfinite(a) && b > a ? (threshold - a) / (b - a) : 1.0;
  };
  const double low = first == 0 ? 0.0 : (static_cast<double>(first) - 0.5 + crossing(first - 1, first)) * width;
  const double high = last == n - 1 ? 1.0 : (static_cast<double>(last) + 1.5 - crossing(last + 1, last)) * width;
  return {low, high};
}

GridPosterior::Interval GridPosterior::interval(std::size_t j, double confidence) const {
  const double tail = 0.5 * (1 - confidence);
  const std::pair<double, double> credible{quantile(j, tail), quantile(j, 1 - tail)};
  const std::pair<double, double> ratio = profile_interval(j, confidence);
  return {std::min(credible.first, ratio.first), std::max(credible.second, ratio.second), credible, ratio};
}

Eigen::MatrixXd GridPosterior::sample(std::size_t n, std::uint64_t seed) const {
  Random random(seed);
  const std::size_t d = grid_.dimension();
  Eigen::MatrixXd x(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(n));
  const double step = 1.0 / static_cast<double>(n);
  double cumulative = 0;
  std::size_t cell = 0;
  for (std::size_t s = 0; s < n; ++s) {
    // Stratified: one uniform per stratum. (One offset for all, systematic resampling,
    // would give every row of a grid the same quantiles of the first dimension.)
    const double target = (static_cast<double>(s) + random.uniform()) * step;
    while (cell + 1 < grid_.size() && cumulative + p_(static_cast<Eigen::Index>(cell)) < target)
      cumulative += p_(static_cast<Eigen::Index>(cell++));
    for (std::size_t j = 0; j < d; ++j)
      x(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(s)) =
          (static_cast<double>(grid_.index(cell, j)) + random.uniform()) / static_cast<double>(grid_.points(j));
  }
  return x;
}

}  // namespace cofsweep::fit
