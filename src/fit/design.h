// Where to simulate: the initial design, and the greedy batch of next runs that shrinks
// the expected interval most (docs/fit.md, "Adaptive design").
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <vector>

#include "fit/gaussian_process.h"
#include "fit/posterior.h"
#include "fit/seed_scatter.h"

namespace cofsweep::fit {

// Unit-cube points of the initial design, in the order to run them: in 1-D 0.5, 0.15,
// 0.85; in d-D the centre and a maximin Latin hypercube of 4d - 1 points (the best of 64
// by their smallest distance); then `replicas` more runs at the centre, so that the seed
// scatter has an estimate from the start.
std::vector<Eigen::VectorXd> initial_design(std::size_t dimension, std::size_t replicas, std::uint64_t seed);

struct DesignInput {
  const std::vector<GaussianProcess>* surrogate;  // one per feature, fitted to the results told
  const SeedScatter* scatter;
  Eigen::VectorXd measurement_variance;  // v_k
  const GridPosterior* posterior;
  double confidence;
  Eigen::MatrixXd sites;      // d x s: the distinct points run or in flight (a run there is a replicate)
  Eigen::MatrixXd in_flight;  // d x p: the runs issued whose results are to come (repeats allowed)
  double dof;                 // replicate degrees of freedom once the runs in flight are back
  double min_dof;             // below this, only replicates are chosen
  // And once the runs the budget has left (this batch included) are only just enough to
  // bring the degrees of freedom to final_dof: the seed scatter the interval rests on is
  // estimated from at least final_dof of them (0: no such reserve).
  double final_dof = 0;
  std::size_t runs_left = 0;
};

struct DesignChoice {
  Eigen::VectorXd x;                // unit coordinates
  std::optional<std::size_t> site;  // a replicate at this column of DesignInput::sites
};

// n runs, chosen one after the other, each as if the ones before were in flight.
// Each run is scored by how much it shrinks W = (q(nu) / z)^2 (1 + J): J the posterior
// mean of the surrogate's variance as a share of v + s^2, summed over the features (the
// surrogates' errors are taken as fully correlated, so K features carrying the same
// information have K times the share of one),
// q(nu) the Student-t quantile of the interval for the replicate degrees of freedom
// (z the normal one). A new point lowers J by its posterior-weighted variance reduction
// (R&W eq. 2.26 for one more observation); a replicate lowers J the same way at its site
// and also adds a degree of freedom. While the degrees of freedom are below min_dof only
// replicates are chosen: with fewer, s^2 is uncertain by a factor of several (the 90 %
// range of chi^2_2 / 2 is 0.05 .. 3), and a surrogate whose nugget is too small
// interpolates the seed noise, looks uncertain everywhere and draws every later run to a
// new point, so that the nugget is never corrected. Deterministic in the seed.
std::vector<DesignChoice> choose_batch(const DesignInput& input, std::size_t n, std::uint64_t seed);

}  // namespace cofsweep::fit
