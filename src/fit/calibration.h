// Bayesian calibration of simulation parameters (the sliding friction mu, the rolling
// friction mu_r, ...) against measured features of shear tests, as an ask/tell loop: the
// calibration proposes parameter points to simulate, is told each simulation's features
// as they arrive (in any order, several in flight) and decides when it is done.
// The statistical model, the design and the stopping rule: docs/fit.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fit/scatter_model.h"

namespace cofsweep::fit {

// One calibrated parameter and its flat prior on [lo, hi] (flat in log(theta) with
// log_scale, which needs lo > 0). The list is generic: several candidate models can
// share one surrogate over an extended parameter space.
struct Parameter {
  std::string name;
  double lo = 0, hi = 1;
  bool log_scale = false;
};

// One simulation's K features (steady tau/sigma at each normal stress, peaks, yield
// shear stresses, ...), in the same order as the measured ones.
struct Features {
  std::vector<double> value;
};

// The K measured features and their measurement variance (known, from the measured
// curve, e.g. by batch means). Not included: the granular sample's own scatter, which is
// the simulations' seed scatter and estimated from their replicates.
struct Measured {
  std::vector<double> value, variance;
};

struct Options {
  double confidence = 0.9;
  std::size_t max_simulations = 0;   // 0: 20 for one parameter, 120 for more
  std::size_t initial_replicas = 2;  // extra runs at the centre of the initial design (>= 1)
  double min_replicate_dof = 4;      // replicas first until the seed scatter has this many degrees of freedom
  // The last runs of the budget are replicas if the seed scatter has fewer degrees of
  // freedom than this, and the calibration does not count as converged before it has
  // them: an sd from 5 degrees of freedom is uncertain by -30 % / +60 % (90 %), from 10 by
  // -25 % / +35 %. Capped at half the budget.
  double final_replicate_dof = 10;
  ScatterModel scatter = ScatterModel::constant;
  std::size_t grid_points = 0;  // of the posterior, per dimension; 0: 2000, 200, 60 for 1, 2, 3 parameters
  // Converged when, over the last `stable_additions` results, no end of any interval
  // moved by more than `stable_fraction` of its width, and the surrogate's sd over the
  // posterior is below `surrogate_sd_fraction` of the noise sqrt(v + s^2) of every feature.
  double stable_fraction = 0.1;
  std::size_t stable_additions = 3;
  double surrogate_sd_fraction = 0.25;
  // Not identifiable: an interval wider than `max_width_fraction` of the prior range (a
  // flat posterior's 0.9 interval covers 0.9 of it), or features so flat at the estimate
  // or at either end of its interval that the data's local resolution there (the
  // coarsest of the three), z / sqrt(g^T C^-1 g) (g the surrogate's
  // gradient, C the likelihood covariance, z the normal quantile of the interval), is
  // coarser than `max_resolution_fraction` of the prior range: the features saturate.
  double max_width_fraction = 0.8;
  double max_resolution_fraction = 0.1;
  std::uint64_t seed = 1;  // of the initial design and of the proposals' sampling
};

enum class StopReason { running, converged, budget };

struct ParameterResult {
  std::string name;
  double estimate = 0;  // posterior median
  // The interval at Options::confidence: the hull of the posterior's equal-tailed interval
  // and the likelihood-ratio interval (both also given). Where the posterior is nearly
  // normal the two agree; where the features saturate over a long range of the prior, the
  // posterior's mass follows that range's volume and its equal-tailed interval can leave
  // out a truth at the shoulder, which the likelihood-ratio interval keeps (docs/fit.md).
  double ci_low = 0, ci_high = 0;
  double credible_low = 0, credible_high = 0;
  double likelihood_low = 0, likelihood_high = 0;
  bool identifiable = false;
  // The posterior density at the prior's bound is at least exp(-z^2 / 2) of its peak (z
  // the normal quantile of the interval): the data do not bound the parameter there.
  bool low_end_is_prior = false, high_end_is_prior = false;
  double width_fraction = 0;       // interval width / prior width (of log(theta) with log_scale)
  double resolution_fraction = 0;  // the data's local 90 % resolution (coarsest of estimate and ends) / prior width
};

struct Result {
  double confidence = 0.9;
  std::vector<ParameterResult> parameters;  // empty while there is no posterior yet
  std::vector<double> seed_scatter_sd;      // per feature, of one run at the estimate
  double seed_scatter_dof = 0;              // replicate degrees of freedom behind it
  std::size_t n_simulations = 0;            // results told
  std::size_t n_points = 0;                 // distinct parameter points among them
  StopReason stop_reason = StopReason::running;
  std::string text;  // what the result says, one line per parameter, for people
};

// The surrogate of each feature at one point.
struct SurrogateValue {
  std::vector<double> mean, sd;
};

// The marginal posterior of one parameter on its grid.
struct Marginal {
  std::vector<double> theta;        // cell centres
  std::vector<double> probability;  // of each cell, summing to 1
};

// What a comparison of models needs (docs/fit.md section 8), from the current fit.
// The likelihood is the calibration's own: the measured features against the surrogate,
// with the measurement variance, the seed scatter (Student t for its estimated variance)
// and the surrogate's own uncertainty; the prior flat on the parameters' ranges.
struct Evidence {
  double log_evidence = 0;        // log of the likelihood's mean over the prior: the marginal likelihood
  double max_log_likelihood = 0;  // the likelihood's largest value on the posterior's grid
  std::vector<double> theta_max;  // the grid cell where it is
  std::size_t features = 0, parameters = 0;
  // Schwarz's criterion, -2 max log L + d ln K (smaller is better).
  [[nodiscard]] double bic() const;
};

// The predictive distribution of some features (held out) given the others: the posterior
// from the kept features alone, and at each of its points the held-out features'
// distribution conditional on the kept ones (the likelihood's correlations: the seed
// scatter's and the surrogate's). A held-out feature is thus predicted, never fitted.
struct Prediction {
  double log_density = 0;        // log p(measured held-out | measured kept)
  std::vector<double> measured;  // the held-out features' measured values
  std::vector<double> mean, sd;  // their predictive mean and sd
};

// How far the measured features lie from the fit at the likelihood's largest grid cell:
// residual = measured - surrogate mean, sd = the likelihood's sd (measurement, seed scatter
// and surrogate), statistic = r^T C^-1 r with the likelihood's covariance C, and its
// p-value against chi^2 with features - parameters degrees of freedom (at least 1). The
// chi^2 null is approximate (estimated parameters, an estimated seed variance); a
// diagnosis calibrates its threshold on draws without an effect.
struct Misfit {
  std::vector<double> residual, sd, standardized;
  double statistic = 0, dof = 0, p_value = 1;
};

class Calibration {
 public:
  Calibration(std::vector<Parameter> parameters, Measured measured, Options options = {});
  ~Calibration();
  Calibration(Calibration&&) noexcept;
  Calibration& operator=(Calibration&&) noexcept;

  // Up to n points to simulate next, one run each (a point repeated, or equal to one
  // already run, is a replica: give it another seed). Fewer, even none, while results
  // are needed to decide, or when the budget is spoken for; none once done().
  std::vector<std::vector<double>> propose(std::size_t n);
  // The features of one simulation at theta. A proposed point must come back with the
  // same values, bit for bit (that is how replicas are recognised); a point not proposed
  // is accepted as extra data. Results told after done() still update the result.
  void tell(const std::vector<double>& theta, const Features& features);
  // A proposed simulation that will not come back (failed for good): frees its place.
  void abandon(const std::vector<double>& theta);

  bool done() const;
  std::size_t in_flight() const;  // proposed, neither told nor abandoned
  Result result() const;
  // For plots, once result().parameters is not empty.
  SurrogateValue surrogate(const std::vector<double>& theta) const;
  Marginal marginal(std::size_t parameter) const;
  // For a comparison of models, once result().parameters is not empty (else
  // std::logic_error). held_out: indices of features, each once, at least one kept.
  Evidence evidence() const;
  Prediction predict_held_out(const std::vector<std::size_t>& held_out) const;
  Misfit misfit() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace cofsweep::fit
