// What a comparison of models takes from the calibration (docs/fit.md section 8): the
// chi-square tail of the misfit statistic, the misfit, the evidence and the predictive
// density of held-out features, on synthetic stand-ins of the DEM (tests/fit/synthetic.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "fit/calibration.h"
#include "fit/distributions.h"
#include "fit/synthetic.h"

namespace cofsweep::fit {
namespace {

TEST(ChiSquare, MatchesClosedFormsAndTables) {
  // Tables: the 95 % point of chi^2_1 is 3.841459, the 95 % point of chi^2_10 is 18.307038.
  EXPECT_NEAR(chi_square_cdf(3.841459, 1), 0.95, 1e-6);
  EXPECT_NEAR(chi_square_upper_tail(18.307038, 10), 0.05, 1e-6);
  // k = 2: P = 1 - exp(-x/2); k = 4: Q = exp(-x/2) (1 + x/2), also far in the tail.
  for (const double x : {0.1, 0.5, 4.0, 20.0}) EXPECT_NEAR(chi_square_cdf(x, 2), 1 - std::exp(-x / 2), 1e-12);
  for (const double x : {1.0, 7.0, 60.0, 200.0}) {
    const double q = std::exp(-x / 2) * (1 + x / 2);
    EXPECT_NEAR(chi_square_upper_tail(x, 4) / q, 1, 1e-9) << x;
  }
  EXPECT_EQ(chi_square_cdf(0, 3), 0);
  EXPECT_THROW(chi_square_cdf(1, 0), std::invalid_argument);
}

// A calibration of `m` against `measured` run to its end, two simulations at a time, each
// the model's features plus seed noise drawn from `noise_seed`; the Calibration itself is
// returned (synthetic::calibrate returns its Result only).
Calibration run_calibration(const synthetic::Model& m, const Measured& measured, std::uint64_t noise_seed) {
  synthetic::Random noise(noise_seed);
  Calibration cal(m.parameters, measured, {});
  while (!cal.done()) {
    const auto batch = cal.propose(2);
    if (batch.empty()) break;
    for (const auto& theta : batch) {
      std::vector<double> y = m.f(theta);
      const std::vector<double> e = synthetic::seed_noise(m, y, noise);
      for (std::size_t k = 0; k < y.size(); ++k) y[k] += e[k];
      cal.tell(theta, {y});
    }
  }
  return cal;
}

// The truth has a rolling friction (mu_r = 0.2) that the base model lacks (mu_r fixed at
// 0): its features lie 0.16, 0.16 and 0.12 above the base model's at the same mu, against
// a seed sd of 0.01 and a measurement sd of 0.005, far more than mu can absorb (the
// dilation feature falls with mu while the ratios rise).
struct Pair {
  Calibration base, extended;
};

Pair fit_both(std::uint64_t seed) {
  const synthetic::Model extended = synthetic::two_parameters(0.01, 0.005);
  synthetic::Model base;
  base.parameters = {extended.parameters[0]};
  base.f = [f = extended.f](const std::vector<double>& t) { return f({t[0], 0.0}); };
  base.seed_sd = extended.seed_sd;
  base.measurement_sd = extended.measurement_sd;
  synthetic::Random random(seed);
  const Measured measured = synthetic::measure(extended, {0.3, 0.2}, random);
  return {run_calibration(base, measured, seed * 7919 + 17), run_calibration(extended, measured, seed * 7919 + 17)};
}

TEST(Comparison, TheModelWithTheEffectFitsPredictsAndWins) {
  for (const std::uint64_t seed : {11u, 12u}) {
    const Pair p = fit_both(seed);
    const Misfit mb = p.base.misfit(), me = p.extended.misfit();
    const Evidence eb = p.base.evidence(), ee = p.extended.evidence();
    std::printf("seed %llu: misfit base %.1f (p %.2g), extended %.2f (p %.2g); log evidence %.1f / %.1f; BIC %.1f / %.1f\n",
                static_cast<unsigned long long>(seed), mb.statistic, mb.p_value, me.statistic, me.p_value,
                eb.log_evidence, ee.log_evidence, eb.bic(), ee.bic());
    ASSERT_EQ(mb.standardized.size(), 3U);
    EXPECT_EQ(mb.dof, 2);
    EXPECT_EQ(me.dof, 1);
    // The base model misses by 8 sd or more in a feature: its statistic is far in the tail.
    EXPECT_LT(mb.p_value, 1e-6);
    // The extended one is the truth: its statistic is one chi^2_1 draw (Student-t widened);
    // below its 1 - 1e-5 point for all but 1 in 1e5 draws of the normal case.
    EXPECT_GT(me.p_value, 1e-5);
    EXPECT_GT(ee.log_evidence, eb.log_evidence + 10);
    EXPECT_LT(ee.bic(), eb.bic() - 10);
    EXPECT_EQ(ee.parameters, 2U);
    ASSERT_EQ(ee.theta_max.size(), 2U);
    EXPECT_NEAR(ee.theta_max[1], 0.2, 0.05);
    // The dilation feature held out: the extended model predicts it from the ratios (they
    // need mu_r, which the dilation follows); the base model cannot.
    const Prediction hb = p.base.predict_held_out({2}), he = p.extended.predict_held_out({2});
    ASSERT_EQ(he.mean.size(), 1U);
    EXPECT_GT(he.log_density, hb.log_density + 5);
    EXPECT_LT(std::abs(he.measured[0] - he.mean[0]), 4.5 * he.sd[0]) << he.mean[0] << " +- " << he.sd[0];
    EXPECT_GE(he.sd[0], 0.005);  // never below the measurement's own sd
  }
}

TEST(Comparison, AHeldOutFeatureIsPredictedNotFitted) {
  const synthetic::Model m = synthetic::one_parameter(0.01, 0.005);
  synthetic::Random random(5);
  Measured measured = synthetic::measure(m, {0.3}, random);
  auto calibrate = [&](const Measured& data) { return run_calibration(m, data, 77); };
  const Calibration right = calibrate(measured);
  const Prediction p = right.predict_held_out({2});
  EXPECT_LT(std::abs(p.measured[0] - p.mean[0]), 4.5 * p.sd[0]);
  // The feature is predicted from the other two: moved by 20 of its predictive sd (0.011),
  // it lies 20 sd off the prediction. The likelihood is a Student t (the seed variance is
  // estimated), whose tail costs (nu + 1) / 2 ln(1 + z^2 / nu) nats, 13 at nu = 5 and more
  // for more degrees of freedom, rather than the normal's z^2 / 2. A fit that used the
  // feature would have moved toward it instead; the prediction stays where the kept
  // features put it (within its sd: the two calibrations' designs differ).
  measured.value[2] += 0.22;
  const Calibration moved = calibrate(measured);
  const Prediction q = moved.predict_held_out({2});
  std::printf("held out: %.4f +- %.4f, log density %.2f; moved by 0.22: %.4f +- %.4f, log density %.2f\n", p.mean[0],
              p.sd[0], p.log_density, q.mean[0], q.sd[0], q.log_density);
  EXPECT_LT(q.log_density, p.log_density - 8);
  EXPECT_NEAR(q.mean[0], p.mean[0], p.sd[0]);
  EXPECT_THROW(right.predict_held_out({}), std::invalid_argument);
  EXPECT_THROW(right.predict_held_out({0, 1, 2}), std::invalid_argument);
  EXPECT_THROW(right.predict_held_out({1, 1}), std::invalid_argument);
  EXPECT_THROW(right.predict_held_out({3}), std::invalid_argument);
  Calibration fresh(m.parameters, measured, {});
  EXPECT_THROW(fresh.evidence(), std::logic_error);
  EXPECT_THROW(fresh.misfit(), std::logic_error);
}

}  // namespace
}  // namespace cofsweep::fit
