// The posterior over the parameters on a regular grid of the unit cube: the likelihood of
// the measured features at each cell centre, flat prior, cells of constant density.
#pragma once

#include <Eigen/Dense>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace cofsweep::fit {

// Cell centres (i + 0.5) / n_j over [0, 1]^d, the first dimension fastest.
class UnitGrid {
 public:
  explicit UnitGrid(std::vector<std::size_t> points_per_dimension);
  std::size_t dimension() const { return points_.size(); }
  std::size_t size() const { return size_; }
  std::size_t points(std::size_t j) const { return points_[j]; }
  std::size_t index(std::size_t cell, std::size_t j) const { return cell / stride_[j] % points_[j]; }
  Eigen::MatrixXd centres() const;  // d x size()

 private:
  std::vector<std::size_t> points_, stride_;
  std::size_t size_ = 1;
};

// log N(r; 0, C) or, for finite dof, log of the multivariate Student t with scale C
// (Kotz & Nadarajah, Multivariate t Distributions, 2004, eq. 1.1); dof >= 1e7 counts
// as infinite. Keeps its workspace between calls: one per thread of evaluation.
class FeatureLikelihood {
 public:
  FeatureLikelihood(Eigen::Index features, double dof);
  double operator()(const Eigen::VectorXd& residual, const Eigen::MatrixXd& covariance);

 private:
  double dof_, constant_ = 0;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd z_;
};

class GridPosterior {
 public:
  // log_density: at every cell centre of the grid, up to a constant.
  GridPosterior(UnitGrid grid, const Eigen::VectorXd& log_density);
  const UnitGrid& grid() const { return grid_; }
  const Eigen::VectorXd& probability() const { return p_; }  // per cell, sums to 1
  Eigen::VectorXd marginal(std::size_t j) const;             // per cell of dimension j, sums to 1
  // The p-quantile of the marginal of dimension j, in unit coordinates (the density
  // constant within cells, so the distribution function is linear in each).
  double quantile(std::size_t j, double p) const;
  // The likelihood-ratio interval of dimension j at `confidence` (the prior is flat, so the
  // density is the likelihood): the theta_j whose profile, the largest density over the
  // other dimensions, is at least exp(-chi^2_1(confidence) / 2) of the largest, from the
  // lowest to the highest (ends interpolated in log density between cell centres; a cell
  // at the border above the threshold takes the interval to the prior's bound). Unit
  // coordinates. Its coverage holds at every truth (Wilks), also where the likelihood is
  // flat over a long range and the posterior's mass follows the prior's volume there.
  std::pair<double, double> profile_interval(std::size_t j, double confidence) const;
  // The interval reported for dimension j: the hull of the equal-tailed posterior interval
  // and the likelihood-ratio one (docs/fit.md, section 1, "The interval"), with both.
  struct Interval {
    double low, high;
    std::pair<double, double> credible, likelihood_ratio;
  };
  Interval interval(std::size_t j, double confidence) const;
  // n points spread over the posterior: stratified resampling of the cells, each point
  // uniform within its cell. Deterministic in the seed.
  Eigen::MatrixXd sample(std::size_t n, std::uint64_t seed) const;

 private:
  UnitGrid grid_;
  Eigen::VectorXd p_;
};

}  // namespace cofsweep::fit
