#include "fit/gaussian_process.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "fit/minimize.h"

namespace cofsweep::fit {

namespace {

const double kSqrt5 = std::sqrt(5.0);

// Hyperparameter bounds, in unit-cube and standardised units. Lengths below 0.03 would
// let the mean fall back to the trend between two neighbouring points of a 20-point
// design; above 5 the kernel is flat over the cube (the feature does not depend on that
// input). The signal variance, of the residual about the trend, is at most 4 times the
// data's variance: without that bound the restricted likelihood of a few points drifts
// along a ridge of ever longer lengths and larger variances, towards a surrogate that is
// too confident between and beyond its points (on the stand-ins of tests/fit, 30 %
// more squared error than its variance says).
constexpr double kLogLengthLo = -3.5, kLogLengthHi = 1.6;   // ~0.03 .. ~5
constexpr double kLogSignalLo = -13.8, kLogSignalHi = 1.4;  // 1e-6 .. ~4
// Added to the diagonal, relative to the signal variance, so that noise-free inputs
// still factorise.
constexpr double kJitter = 1e-10;

Eigen::MatrixXd basis_at(const Eigen::MatrixXd& points, MeanFunction mean) {
  const Eigen::Index m = mean == MeanFunction::linear ? points.rows() + 1 : 1;
  Eigen::MatrixXd h(points.cols(), m);
  h.col(0).setOnes();
  if (mean == MeanFunction::linear) h.rightCols(points.rows()) = points.transpose();
  return h;
}

Eigen::MatrixXd kernel_matrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const GpHyperparameters& hyper) {
  // Squared distances as |a|^2 + |b|^2 - 2 a.b in length units, so that the exponential
  // runs vectorised over the whole matrix (the cancellation near r = 0 is harmless: the
  // kernel is flat there).
  const Eigen::MatrixXd sa = hyper.length.cwiseInverse().asDiagonal() * a;
  const Eigen::MatrixXd sb = hyper.length.cwiseInverse().asDiagonal() * b;
  Eigen::ArrayXXd r2 = (-2 * sa.transpose() * sb).array();
  r2.colwise() += sa.colwise().squaredNorm().transpose().array();
  r2.rowwise() += sb.colwise().squaredNorm().array();
  const Eigen::ArrayXXd r = r2.max(0.0).sqrt();
  return (hyper.signal_variance * (1 + kSqrt5 * r + 5.0 / 3.0 * r.square()) * (-kSqrt5 * r).exp()).matrix();
}

// The restricted log marginal likelihood (R&W eq. 2.45) and its gradient with respect
// to (log length_1 .. log length_d, log signal variance), R&W eq. 5.9 with the projection
// P = K^-1 - K^-1 H A^-1 H^T K^-1 in place of K^-1.
class Reml {
 public:
  Reml(const Eigen::MatrixXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& noise, const Eigen::MatrixXd& h)
      : y_(y), noise_(noise), h_(h) {
    const Eigen::Index n = x.cols();
    for (Eigen::Index j = 0; j < x.rows(); ++j) {
      Eigen::MatrixXd d(n, n);
      for (Eigen::Index b = 0; b < n; ++b)
        for (Eigen::Index a = 0; a < n; ++a) d(a, b) = (x(j, a) - x(j, b)) * (x(j, a) - x(j, b));
      sq_dist_.push_back(std::move(d));
    }
  }

  double operator()(const Eigen::VectorXd& log_hyper, Eigen::VectorXd& gradient) const {
    const Eigen::Index n = y_.size(), m = h_.cols(), dims = static_cast<Eigen::Index>(sq_dist_.size());
    const double signal = std::exp(log_hyper(dims));
    Eigen::MatrixXd r2 = Eigen::MatrixXd::Zero(n, n);
    for (Eigen::Index j = 0; j < dims; ++j) r2 += sq_dist_[j] * std::exp(-2 * log_hyper(j));
    const Eigen::MatrixXd r = r2.cwiseSqrt();
    const Eigen::MatrixXd e = (-kSqrt5 * r.array()).exp().matrix();
    const Eigen::MatrixXd kf = signal * ((1 + kSqrt5 * r.array() + 5.0 / 3.0 * r2.array()) * e.array()).matrix();
    Eigen::MatrixXd k = kf;
    k.diagonal() += noise_ + Eigen::VectorXd::Constant(n, kJitter * signal);
    const Eigen::LLT<Eigen::MatrixXd> llt(k);
    if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
    const Eigen::MatrixXd k_inv = llt.solve(Eigen::MatrixXd::Identity(n, n));
    const Eigen::MatrixXd k_inv_h = k_inv * h_;
    const Eigen::LLT<Eigen::MatrixXd> a_llt(h_.transpose() * k_inv_h);
    if (a_llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
    const Eigen::MatrixXd p = k_inv - k_inv_h * a_llt.solve(k_inv_h.transpose());
    const Eigen::VectorXd py = p * y_;
    const double log_det_k = 2 * llt.matrixLLT().diagonal().array().log().sum();
    const double log_det_a = 2 * a_llt.matrixLLT().diagonal().array().log().sum();
    const double value = -0.5 * y_.dot(py) - 0.5 * log_det_k - 0.5 * log_det_a -
                         0.5 * static_cast<double>(n - m) * std::log(2 * std::numbers::pi);
    gradient.resize(dims + 1);
    const auto derivative = [&](const Eigen::MatrixXd& dk) {
      return 0.5 * py.dot(dk * py) - 0.5 * (p.array() * dk.array()).sum();
    };
    // d k / d log l_j = signal (5/3) (1 + sqrt5 r) exp(-sqrt5 r) (dx_j / l_j)^2
    const Eigen::ArrayXXd common = signal * 5.0 / 3.0 * (1 + kSqrt5 * r.array()) * e.array();
    for (Eigen::Index j = 0; j < dims; ++j)
      gradient(j) = derivative((common * sq_dist_[j].array() * std::exp(-2 * log_hyper(j))).matrix());
    gradient(dims) = derivative(kf);
    return value;
  }

 private:
  const Eigen::VectorXd& y_;
  const Eigen::VectorXd& noise_;
  const Eigen::MatrixXd& h_;
  std::vector<Eigen::MatrixXd> sq_dist_;
};

// Maximise the REML over the box of bounds: optimise u with log_hyper = lo + (hi - lo) *
// logistic(u), so that BFGS runs unconstrained.
GpHyperparameters fit_hyperparameters(const Eigen::MatrixXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& noise,
                                      const Eigen::MatrixXd& h) {
  const Eigen::Index dims = x.rows();
  Eigen::VectorXd lo(dims + 1), hi(dims + 1);
  lo.head(dims).setConstant(kLogLengthLo);
  hi.head(dims).setConstant(kLogLengthHi);
  lo(dims) = kLogSignalLo;
  hi(dims) = kLogSignalHi;
  const Reml reml(x, y, noise, h);
  const auto to_hyper = [&](const Eigen::VectorXd& u) {
    return (lo.array() + (hi - lo).array() / (1 + (-u.array()).exp())).matrix().eval();
  };
  const Objective negative = [&](const Eigen::VectorXd& u, Eigen::VectorXd& grad_u) {
    const Eigen::VectorXd p = to_hyper(u);
    Eigen::VectorXd grad_p;
    const double value = reml(p, grad_p);
    if (!std::isfinite(value)) return std::numeric_limits<double>::infinity();
    grad_u = -(grad_p.array() * (p - lo).array() * (hi - p).array() / (hi - lo).array()).matrix();
    return -value;
  };
  // Three starts, from short to long lengths, at the data's own variance: the REML of
  // a few points often has a second maximum at a length beyond the data's spacing.
  Minimum best{Eigen::VectorXd(), std::numeric_limits<double>::infinity()};
  for (const double length : {0.2, 0.5, 1.5}) {
    Eigen::VectorXd p0(dims + 1);
    p0.head(dims).setConstant(std::log(length));
    p0(dims) = 0;
    const Eigen::VectorXd frac = (p0 - lo).cwiseQuotient(hi - lo);
    const Eigen::VectorXd u0 = (frac.array() / (1 - frac.array())).log().matrix();
    Minimum trial = minimize_bfgs(negative, u0, 60, 1e-5);
    if (trial.value < best.value) best = std::move(trial);
  }
  if (!std::isfinite(best.value)) throw std::runtime_error("Gaussian process: no hyperparameters factorise the data");
  const Eigen::VectorXd p = to_hyper(best.x);
  return {p.head(dims).array().exp().matrix(), std::exp(p(dims))};
}

void check_inputs(const Eigen::MatrixXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& noise, MeanFunction mean) {
  const Eigen::Index m = mean == MeanFunction::linear ? x.rows() + 1 : 1;
  if (y.size() != x.cols() || noise.size() != x.cols())
    throw std::invalid_argument("Gaussian process: one value and one noise variance per input");
  if (x.cols() <= m) throw std::invalid_argument("Gaussian process: needs more inputs than mean coefficients");
  if (!y.allFinite() || !noise.allFinite() || (noise.array() < 0).any())
    throw std::invalid_argument("Gaussian process: values and noise variances must be finite, variances >= 0");
}

}  // namespace

GaussianProcess::GaussianProcess(Eigen::MatrixXd x, Eigen::VectorXd y, Eigen::VectorXd noise_variance,
                                 MeanFunction mean, GpHyperparameters hyperparameters)
    : x_(std::move(x)), mean_(mean), hyper_(std::move(hyperparameters)) {
  standardise(y, noise_variance);
  factorise();
}

GaussianProcess::GaussianProcess(Eigen::MatrixXd x, Eigen::VectorXd y, Eigen::VectorXd noise_variance,
                                 MeanFunction mean)
    : x_(std::move(x)), mean_(mean) {
  standardise(y, noise_variance);
  hyper_ = fit_hyperparameters(x_, y_, noise_, basis(x_));
  factorise();
}

// Standardised values keep the hyperparameter bounds meaningful whatever the units.
void GaussianProcess::standardise(const Eigen::VectorXd& y, const Eigen::VectorXd& noise_variance) {
  check_inputs(x_, y, noise_variance, mean_);
  shift_ = y.mean();
  const double sd = std::sqrt((y.array() - shift_).square().sum() / static_cast<double>(y.size() - 1));
  const double floor = 1e-12 * (1 + std::abs(shift_));
  scale_ = sd > floor ? sd : floor;
  y_ = (y.array() - shift_) / scale_;
  noise_ = noise_variance / (scale_ * scale_);
}

Eigen::MatrixXd GaussianProcess::basis(const Eigen::MatrixXd& points) const { return basis_at(points, mean_); }

Eigen::MatrixXd GaussianProcess::kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) const {
  return kernel_matrix(a, b, hyper_);
}

void GaussianProcess::factorise() {
  const Eigen::Index n = x_.cols();
  Eigen::MatrixXd k = kernel(x_, x_);
  k.diagonal() += noise_ + Eigen::VectorXd::Constant(n, kJitter * hyper_.signal_variance);
  k_llt_.compute(k);
  if (k_llt_.info() != Eigen::Success) throw std::runtime_error("Gaussian process: kernel matrix does not factorise");
  const Eigen::MatrixXd h = basis(x_);
  w_ = k_llt_.matrixL().solve(h);
  a_llt_.compute(w_.transpose() * w_);
  if (a_llt_.info() != Eigen::Success)
    throw std::runtime_error("Gaussian process: the inputs do not determine the mean coefficients");
  const Eigen::VectorXd ly = k_llt_.matrixL().solve(y_);
  beta_ = a_llt_.solve(w_.transpose() * ly);
  const Eigen::VectorXd residual = y_ - h * beta_;
  alpha_ = k_llt_.solve(residual);
  // y^T P y = (y - H beta)^T K^-1 (y - H beta) at the generalised-least-squares beta.
  const double log_det_k = 2 * k_llt_.matrixLLT().diagonal().array().log().sum();
  const double log_det_a = 2 * a_llt_.matrixLLT().diagonal().array().log().sum();
  log_ml_ = -0.5 * residual.dot(alpha_) - 0.5 * log_det_k - 0.5 * log_det_a -
            0.5 * static_cast<double>(n - h.cols()) * std::log(2 * std::numbers::pi);
}

GaussianProcess::Prediction GaussianProcess::predict(const Eigen::MatrixXd& points) const {
  const Eigen::MatrixXd ks = kernel(x_, points);
  const Eigen::MatrixXd v = k_llt_.matrixL().solve(ks);
  const Eigen::MatrixXd hp = basis(points);
  const Eigen::MatrixXd r = hp.transpose() - w_.transpose() * v;
  const Eigen::VectorXd mean = ks.transpose() * alpha_ + hp * beta_;
  const Eigen::ArrayXd var = hyper_.signal_variance - v.colwise().squaredNorm().transpose().array() +
                             (r.array() * a_llt_.solve(r).array()).colwise().sum().transpose();
  return {(shift_ + scale_ * mean.array()).matrix(), (scale_ * scale_ * var.max(0.0)).matrix()};
}

Eigen::MatrixXd GaussianProcess::covariance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) const {
  const Eigen::MatrixXd va = k_llt_.matrixL().solve(kernel(x_, a));
  const Eigen::MatrixXd vb = k_llt_.matrixL().solve(kernel(x_, b));
  const Eigen::MatrixXd ra = basis(a).transpose() - w_.transpose() * va;
  const Eigen::MatrixXd rb = basis(b).transpose() - w_.transpose() * vb;
  return scale_ * scale_ * (kernel(a, b) - va.transpose() * vb + ra.transpose() * a_llt_.solve(rb));
}

GaussianProcess GaussianProcess::with_inputs(const Eigen::MatrixXd& x, const Eigen::VectorXd& noise_variance) const {
  GaussianProcess more = *this;
  const Eigen::VectorXd believed = (predict(x).mean.array() - shift_) / scale_;
  more.x_.conservativeResize(Eigen::NoChange, x_.cols() + x.cols());
  more.x_.rightCols(x.cols()) = x;
  more.y_.conservativeResize(y_.size() + x.cols());
  more.y_.tail(x.cols()) = believed;
  more.noise_.conservativeResize(noise_.size() + x.cols());
  more.noise_.tail(x.cols()) = noise_variance / (scale_ * scale_);
  more.factorise();
  return more;
}

}  // namespace cofsweep::fit
