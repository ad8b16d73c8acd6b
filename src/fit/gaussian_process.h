// Gaussian-process regression of one feature over the unit cube: the surrogate of the
// calibration. Matern-5/2 kernel with one length per input dimension, a constant or
// linear mean whose coefficients are estimated with the data (flat prior on them), a
// known noise variance per input (the nugget: the seed scatter of a mean of replicates),
// hyperparameters by maximising the restricted marginal likelihood from several starts.
// Rasmussen & Williams, Gaussian Processes for Machine Learning (2006): eqs. 2.25-2.26
// (prediction), 2.41-2.45 (explicit basis functions), 4.17 (Matern 5/2), 5.9 (gradient).
#pragma once

#include <Eigen/Dense>
#include <cstddef>

namespace cofsweep::fit {

enum class MeanFunction { constant, linear };

struct GpHyperparameters {
  Eigen::VectorXd length;      // per input dimension, in unit-cube coordinates
  double signal_variance = 1;  // of the standardised values (values / their sd)
};

class GaussianProcess {
 public:
  // x: d x n inputs (one column per point, in [0, 1]^d), y: n values, noise_variance: n
  // variances of the values about f (>= 0). Needs more points than mean coefficients
  // (1 or d + 1). Fits the hyperparameters.
  GaussianProcess(Eigen::MatrixXd x, Eigen::VectorXd y, Eigen::VectorXd noise_variance, MeanFunction mean);
  // The same with given hyperparameters (no fit).
  GaussianProcess(Eigen::MatrixXd x, Eigen::VectorXd y, Eigen::VectorXd noise_variance, MeanFunction mean,
                  GpHyperparameters hyperparameters);

  // Of the latent f (without the noise), at the columns of `points` (d x m).
  struct Prediction {
    Eigen::VectorXd mean, variance;
  };
  Prediction predict(const Eigen::MatrixXd& points) const;
  // Posterior covariance of f between the columns of a and b.
  Eigen::MatrixXd covariance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) const;

  // This process (same hyperparameters) as it will be once f + noise is observed at more
  // inputs: the variance does not depend on the values, so they are taken as the current
  // predicted mean ("kriging believer"). For proposals whose results are still to come.
  GaussianProcess with_inputs(const Eigen::MatrixXd& x, const Eigen::VectorXd& noise_variance) const;

  const GpHyperparameters& hyperparameters() const { return hyper_; }
  double log_marginal_likelihood() const { return log_ml_; }  // restricted, of the standardised values
  std::size_t size() const { return static_cast<std::size_t>(x_.cols()); }

 private:
  void standardise(const Eigen::VectorXd& y, const Eigen::VectorXd& noise_variance);
  void factorise();
  Eigen::MatrixXd basis(const Eigen::MatrixXd& points) const;  // (columns of points) x m
  Eigen::MatrixXd kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) const;

  Eigen::MatrixXd x_;
  Eigen::VectorXd y_;      // standardised: (y - shift_) / scale_
  Eigen::VectorXd noise_;  // standardised: noise_variance / scale_^2
  MeanFunction mean_;
  double shift_ = 0, scale_ = 1;
  GpHyperparameters hyper_;
  // Factorisation: K = L L^T (kernel + noise), H the n x m basis at the inputs,
  // W = L^-1 H, A = W^T W (the precision of the mean coefficients), beta (their
  // estimate), alpha = K^-1 (y - H beta).
  Eigen::LLT<Eigen::MatrixXd> k_llt_;
  Eigen::MatrixXd w_;
  Eigen::LLT<Eigen::MatrixXd> a_llt_;
  Eigen::VectorXd beta_, alpha_;
  double log_ml_ = 0;
};

}  // namespace cofsweep::fit
