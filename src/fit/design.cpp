#include "fit/design.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fit/distributions.h"
#include "fit/random.h"

namespace cofsweep::fit {

namespace {

// Points of the posterior that the design integrates over, and the number of them (and
// of random points in the whole cube per dimension) offered as new points.
constexpr std::size_t kIntegrationPoints = 200;
constexpr std::size_t kPosteriorCandidates = 100;
constexpr std::size_t kCubeCandidatesPerDimension = 20;

Eigen::MatrixXd latin_hypercube(std::size_t d, std::size_t n, Random& random) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(n));
  std::vector<std::size_t> perm(n);
  for (std::size_t j = 0; j < d; ++j) {
    for (std::size_t i = 0; i < n; ++i) perm[i] = i;
    for (std::size_t i = n; i > 1; --i)  // Fisher-Yates with our own uniform
      std::swap(perm[i - 1], perm[static_cast<std::size_t>(random.uniform() * static_cast<double>(i))]);
    for (std::size_t i = 0; i < n; ++i)
      x(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(i)) =
          (static_cast<double>(perm[i]) + random.uniform()) / static_cast<double>(n);
  }
  return x;
}

double smallest_distance(const Eigen::MatrixXd& x) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index a = 0; a < x.cols(); ++a)
    for (Eigen::Index b = a + 1; b < x.cols(); ++b) best = std::min(best, (x.col(a) - x.col(b)).norm());
  return best;
}

// The interval's widening by the Student t, squared: (t_{nu_eff, (1+c)/2} / z_{(1+c)/2})^2.
double t_factor(double dof, double seed_share, double confidence) {
  const double p = 0.5 * (1 + confidence);
  const double nu = likelihood_dof(dof, seed_share);
  const double ratio = (nu >= 1e7 ? 1.0 : student_t_quantile(p, nu) / normal_quantile(p));
  return ratio * ratio;
}

Eigen::MatrixXd append(const Eigen::MatrixXd& a, const Eigen::VectorXd& column) {
  Eigen::MatrixXd out(a.rows(), a.cols() + 1);
  out << a, column;
  return out;
}

}  // namespace

std::vector<Eigen::VectorXd> initial_design(std::size_t dimension, std::size_t replicas, std::uint64_t seed) {
  std::vector<Eigen::VectorXd> design;
  const Eigen::VectorXd centre = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(dimension), 0.5);
  design.push_back(centre);
  if (dimension == 1) {
    design.push_back(Eigen::VectorXd::Constant(1, 0.15));
    design.push_back(Eigen::VectorXd::Constant(1, 0.85));
  } else {
    Random random(mix_seed(seed, {1}));
    Eigen::MatrixXd best;
    double best_distance = -1;
    for (int trial = 0; trial < 64; ++trial) {
      Eigen::MatrixXd x = latin_hypercube(dimension, 4 * dimension - 1, random);
      const double dist = smallest_distance(append(x, centre));
      if (dist > best_distance) {
        best_distance = dist;
        best = std::move(x);
      }
    }
    for (Eigen::Index i = 0; i < best.cols(); ++i) design.push_back(best.col(i));
  }
  for (std::size_t r = 0; r < replicas; ++r) design.push_back(centre);
  return design;
}

std::vector<DesignChoice> choose_batch(const DesignInput& in, std::size_t n, std::uint64_t seed) {
  const auto& gps = *in.surrogate;
  const std::size_t features = gps.size();
  const Eigen::Index d = in.sites.rows();
  const Eigen::MatrixXd theta = in.posterior->sample(kIntegrationPoints, mix_seed(seed, {1}));
  Eigen::MatrixXd fresh(d, static_cast<Eigen::Index>(kPosteriorCandidates + kCubeCandidatesPerDimension * d));
  fresh.leftCols(kPosteriorCandidates) = in.posterior->sample(kPosteriorCandidates, mix_seed(seed, {2}));
  Random random(mix_seed(seed, {3}));
  for (Eigen::Index i = kPosteriorCandidates; i < fresh.cols(); ++i)
    for (Eigen::Index j = 0; j < d; ++j) fresh(j, i) = random.uniform();

  // Per feature at the integration points: the mean (for a scatter proportional to f),
  // the likelihood variance without the surrogate, T = v + s^2, and the seed share.
  std::vector<Eigen::VectorXd> mean_theta(features), t_theta(features);
  double seed_share = 0;
  for (std::size_t k = 0; k < features; ++k) {
    mean_theta[k] = gps[k].predict(theta).mean;
    t_theta[k].resize(theta.cols());
    for (Eigen::Index i = 0; i < theta.cols(); ++i) {
      const double s2 = in.scatter->model == ScatterModel::constant
                            ? in.scatter->covariance(k, k)
                            : in.scatter->covariance(k, k) * mean_theta[k](i) * mean_theta[k](i);
      t_theta[k](i) = in.measurement_variance(k) + s2;
      if (t_theta[k](i) > 0) seed_share += s2 / t_theta[k](i);
    }
  }
  seed_share /= static_cast<double>(features * theta.cols());
  const auto run_noise = [&](std::size_t k, const Eigen::MatrixXd& x) {
    if (in.scatter->model == ScatterModel::constant)
      return Eigen::VectorXd::Constant(x.cols(), in.scatter->covariance(k, k)).eval();
    return (in.scatter->covariance(k, k) * gps[k].predict(x).mean.array().square()).matrix().eval();
  };

  Eigen::MatrixXd sites = in.sites, flight = in.in_flight;
  double dof = in.dof;
  std::vector<DesignChoice> chosen;
  for (std::size_t pick = 0; pick < n; ++pick) {
    Eigen::MatrixXd candidates(d, sites.cols() + fresh.cols());
    candidates << sites, fresh;
    Eigen::VectorXd reduction = Eigen::VectorXd::Zero(candidates.cols());
    double share = 0;  // J
    for (std::size_t k = 0; k < features; ++k) {
      const GaussianProcess gp = flight.cols() > 0 ? gps[k].with_inputs(flight, run_noise(k, flight)) : gps[k];
      const Eigen::VectorXd inv_t = t_theta[k].cwiseInverse();
      share += gp.predict(theta).variance.dot(inv_t) / static_cast<double>(theta.cols());
      const Eigen::MatrixXd c = gp.covariance(theta, candidates);
      const Eigen::VectorXd denominator = gp.predict(candidates).variance + run_noise(k, candidates);
      // sum_theta c(theta, x)^2 / T(theta), per candidate x
      const Eigen::VectorXd weighted = (c.array().square().colwise() * inv_t.array()).colwise().sum().transpose();
      reduction += (weighted.array() / denominator.array().max(1e-300)).matrix() / static_cast<double>(theta.cols());
    }
    const double q_now = t_factor(dof, seed_share, in.confidence);
    const double q_more = t_factor(dof + 1, seed_share, in.confidence);
    Eigen::Index best = 0;
    double best_gain = -std::numeric_limits<double>::infinity();
    const double left = static_cast<double>(in.runs_left) - static_cast<double>(pick);
    const bool replicate_only = dof < in.min_dof || left <= in.final_dof - dof;
    const Eigen::Index searched = replicate_only ? sites.cols() : candidates.cols();
    for (Eigen::Index i = 0; i < searched; ++i) {
      const double gain =
          i < sites.cols() ? q_now * (1 + share) - q_more * (1 + share - reduction(i)) : q_now * reduction(i);
      if (gain > best_gain) {
        best_gain = gain;
        best = i;
      }
    }
    const Eigen::VectorXd x = candidates.col(best);
    if (best < sites.cols()) {
      const auto site = static_cast<std::size_t>(best);
      // A site added by this batch is not one of the caller's: report it as new.
      chosen.push_back({x, best < in.sites.cols() ? std::optional<std::size_t>(site) : std::nullopt});
      dof += 1;
    } else {
      chosen.push_back({x, std::nullopt});
      sites = append(sites, x);
    }
    flight = append(flight, x);
  }
  return chosen;
}

}  // namespace cofsweep::fit
