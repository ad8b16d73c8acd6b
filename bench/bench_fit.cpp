// The calibration (src/fit) on the synthetic stand-ins of tests/fit/synthetic.h, with
// many draws: coverage of the 90 % interval (beside the exact posterior's, from the true
// f and variances), errors, half-widths and simulations used, the seed scatter it
// estimates, the effect of doubling the measurement noise, two parameters. Its output is
// the table in docs/fit.md.
//
//   build/bench/bench_fit [draws in 1-D = 2000] [draws in 2-D = 200]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include "fit/calibration.h"
#include "fit/distributions.h"
#include "fit/synthetic.h"

namespace {

using namespace cofsweep::fit;

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (const double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

void distribution(const char* what, const std::vector<double>& v) {
  std::printf("| %s | %.4g | %.4g | %.4g | %.4g |\n", what, mean(v), quantile(v, 0.5), quantile(v, 0.9),
              *std::max_element(v.begin(), v.end()));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// One parameter, mu* uniform over the prior [0, 1].
void one_parameter_panel(double seed_sd, double measurement_sd, int draws) {
  const auto t0 = std::chrono::steady_clock::now();
  const synthetic::Model model = synthetic::one_parameter(seed_sd, measurement_sd);
  const double mu_steep = synthetic::mu_where_slope_is(0.5);
  synthetic::Random random(2024);
  int covered = 0, covered_exact = 0, steep = 0, covered_steep = 0, flagged_flat = 0, flat = 0;
  int bin_n[10] = {}, bin_cov[10] = {}, bin_exact[10] = {}, bin_flag[10] = {};
  double bin_width[10] = {};
  std::map<StopReason, int> stops;
  std::vector<double> error, half_width, simulations, simulations_all, scatter_ratio, ratio_to_bound;
  std::vector<double> first_feature_ratio, replicate_dof;
  int extended = 0;
  for (int d = 0; d < draws; ++d) {
    const double mu = random.uniform();
    const synthetic::Draw draw = synthetic::draw(model, {mu}, 10000 + d);
    const ParameterResult& p = draw.result.parameters[0];
    const auto exact = synthetic::exact_interval(model, draw.measured)[0];
    const bool c = synthetic::covered(draw, 0), ce = exact.first <= mu && mu <= exact.second;
    covered += c;
    covered_exact += ce;
    const int b = std::min(9, static_cast<int>(mu * 10));
    ++bin_n[b];
    bin_cov[b] += c;
    bin_exact[b] += ce;
    bin_flag[b] += !p.identifiable;
    bin_width[b] += p.ci_high - p.ci_low;
    ++stops[draw.result.stop_reason];
    simulations_all.push_back(static_cast<double>(draw.result.n_simulations));
    double s2 = 0;
    for (const double s : draw.result.seed_scatter_sd)
      s2 += s * s / static_cast<double>(draw.result.seed_scatter_sd.size());
    scatter_ratio.push_back(std::sqrt(s2) / seed_sd);
    first_feature_ratio.push_back(draw.result.seed_scatter_sd[0] / seed_sd);
    replicate_dof.push_back(draw.result.seed_scatter_dof);
    // The likelihood-ratio interval reaches beyond the equal-tailed one by more than a
    // tenth of its width at either end.
    const double w = p.credible_high - p.credible_low;
    extended += p.credible_low - p.ci_low > 0.1 * w || p.ci_high - p.credible_high > 0.1 * w;
    if (mu <= mu_steep) {
      ++steep;
      covered_steep += c;
      error.push_back(std::abs(p.estimate - mu));
      half_width.push_back(0.5 * (p.ci_high - p.ci_low));
      simulations.push_back(static_cast<double>(draw.result.n_simulations));
      // The best any calibration can do: z sqrt(v + s^2) / (slope sqrt(K)) from the
      // measured sample alone (3 features with independent noise).
      const double bound = normal_quantile(0.95) * std::hypot(seed_sd, measurement_sd) /
                           (synthetic::stress_ratio_slope(mu) * std::sqrt(3.0));
      ratio_to_bound.push_back(0.5 * (p.ci_high - p.ci_low) / bound);
    } else if (synthetic::stress_ratio_slope(mu) < 0.15) {
      ++flat;
      flagged_flat += !p.identifiable;
    }
  }
  std::printf("\n### One parameter: seed sd %.3g, measurement sd %.3g, 3 features, %d draws of mu* ~ U[0, 1]\n\n",
              seed_sd, measurement_sd, draws);
  std::printf("coverage of the 90 %% interval: %.3f (exact posterior on the same draws: %.3f; binomial sd %.3f)\n",
              static_cast<double>(covered) / draws, static_cast<double>(covered_exact) / draws,
              std::sqrt(0.09 / draws));
  std::printf("where d(tau/sigma)/d(mu) >= 0.5 (mu* <= %.3f, %d draws): coverage %.3f\n", mu_steep, steep,
              static_cast<double>(covered_steep) / steep);
  std::printf("where the slope is < 0.15 (mu* > %.3f, %d draws): flagged not identifiable in %.1f %%\n",
              synthetic::mu_where_slope_is(0.15), flat, 100.0 * flagged_flat / std::max(flat, 1));
  std::printf("stopped: converged %d, at the budget %d\n\n", stops[StopReason::converged], stops[StopReason::budget]);
  std::printf("| where slope >= 0.5 | mean | median | 90 %% | max |\n|---|---|---|---|---|\n");
  distribution("abs(mu_hat - mu*)", error);
  distribution("half-width", half_width);
  distribution("half-width / best possible", ratio_to_bound);
  distribution("simulations", simulations);
  std::printf("\n| all draws | mean | median | 90 %% | max |\n|---|---|---|---|---|\n");
  distribution("simulations", simulations_all);
  distribution("seed sd estimate / true", scatter_ratio);
  distribution("the same, first feature alone", first_feature_ratio);
  distribution("replicate degrees of freedom", replicate_dof);
  std::printf("\nthe first feature's seed sd within 25 %% of the true one in %.1f %% of the draws\n",
              100.0 *
                  static_cast<double>(std::count_if(first_feature_ratio.begin(), first_feature_ratio.end(),
                                                    [](double r) { return std::abs(r - 1) <= 0.25; })) /
                  draws);
  std::printf("the likelihood-ratio interval widened the equal-tailed one by > 10 %% in %d draws\n", extended);
  std::printf(
      "\nrms error (slope >= 0.5): %.4f; seed sd estimate within 25 %% of the true one in %.1f %% of the draws\n",
      std::sqrt(std::inner_product(error.begin(), error.end(), error.begin(), 0.0) / static_cast<double>(error.size())),
      100.0 *
          static_cast<double>(std::count_if(scatter_ratio.begin(), scatter_ratio.end(),
                                            [](double r) { return std::abs(r - 1) <= 0.25; })) /
          draws);
  std::printf(
      "\n| mu* | draws | coverage | exact posterior | mean width | not identifiable |\n|---|---|---|---|---|---|\n");
  for (int b = 0; b < 10; ++b)
    std::printf("| %.1f-%.1f | %d | %.3f | %.3f | %.4f | %.0f %% |\n", b / 10.0, (b + 1) / 10.0, bin_n[b],
                static_cast<double>(bin_cov[b]) / bin_n[b], static_cast<double>(bin_exact[b]) / bin_n[b],
                bin_width[b] / bin_n[b], 100.0 * bin_flag[b] / bin_n[b]);
  std::printf("\n(%.0f s)\n", seconds_since(t0));
}

void noise_doubling(int draws) {
  const synthetic::Model model = synthetic::one_parameter(0.01, 0.005);
  synthetic::Random random(77);
  double width[2] = {0, 0};
  int wider = 0;
  for (int d = 0; d < draws; ++d) {
    const double mu = 0.05 + 0.4 * random.uniform();
    double w[2];
    for (int twice = 0; twice < 2; ++twice) {
      const synthetic::Draw draw = synthetic::draw(model, {mu}, 600 + d, {}, 1, twice ? 2.0 : 1.0);
      w[twice] = draw.result.parameters[0].ci_high - draw.result.parameters[0].ci_low;
      width[twice] += w[twice] / draws;
    }
    wider += w[1] > w[0];
  }
  std::printf("\n### Doubling the measurement sd (0.005 -> 0.01; seed sd 0.01), %d draws of mu* in [0.05, 0.45]\n\n",
              draws);
  std::printf("mean width %.4f -> %.4f (ratio %.3f; sqrt of the variance ratio: %.3f); wider in %d of %d draws\n",
              width[0], width[1], width[1] / width[0], std::sqrt((1e-4 + 1e-4) / (1e-4 + 2.5e-5)), wider, draws);
}

void two_parameter_panel(int draws) {
  const auto t0 = std::chrono::steady_clock::now();
  const synthetic::Model model = synthetic::two_parameters(0.01, 0.005);
  synthetic::Random random(99);
  int covered[2] = {}, covered_exact[2] = {}, both = 0, identified = 0;
  std::vector<double> simulations, half_width[2], end_error[2];
  for (int d = 0; d < draws; ++d) {
    const std::vector<double> truth{0.05 + 0.4 * random.uniform(), 0.03 + 0.24 * random.uniform()};
    const synthetic::Draw draw = synthetic::draw(model, truth, 1200 + d, {}, 4);
    const auto exact = synthetic::exact_interval(model, draw.measured);
    simulations.push_back(static_cast<double>(draw.result.n_simulations));
    bool all = true, ident = true;
    for (std::size_t j = 0; j < 2; ++j) {
      const ParameterResult& p = draw.result.parameters[j];
      const bool c = synthetic::covered(draw, j);
      covered[j] += c;
      all = all && c;
      ident = ident && p.identifiable;
      covered_exact[j] += exact[j].first <= truth[j] && truth[j] <= exact[j].second;
      half_width[j].push_back(0.5 * (p.ci_high - p.ci_low));
      end_error[j].push_back(std::max(std::abs(p.ci_low - exact[j].first), std::abs(p.ci_high - exact[j].second)) /
                             (exact[j].second - exact[j].first));
    }
    both += all;
    identified += ident;
  }
  std::printf(
      "\n### Two parameters (mu in [0, 1], mu_r in [0, 0.3]; seed sd 0.01, measurement sd 0.005), %d draws,"
      " 4 in flight\n\n",
      draws);
  std::printf("coverage: mu %.3f (exact posterior %.3f), mu_r %.3f (exact %.3f), both %.3f; both identifiable in %d\n",
              static_cast<double>(covered[0]) / draws, static_cast<double>(covered_exact[0]) / draws,
              static_cast<double>(covered[1]) / draws, static_cast<double>(covered_exact[1]) / draws,
              static_cast<double>(both) / draws, identified);
  std::printf("\n| | mean | median | 90 %% | max |\n|---|---|---|---|---|\n");
  distribution("simulations", simulations);
  distribution("half-width mu", half_width[0]);
  distribution("half-width mu_r", half_width[1]);
  distribution("end vs exact / width, mu", end_error[0]);
  distribution("end vs exact / width, mu_r", end_error[1]);
  std::printf("\n(%.0f s)\n", seconds_since(t0));
}

}  // namespace

int main(int argc, char** argv) {
  const int draws_1d = argc > 1 ? std::atoi(argv[1]) : 2000;
  const int draws_2d = argc > 2 ? std::atoi(argv[2]) : 200;
  one_parameter_panel(0.01, 0.005, draws_1d);
  one_parameter_panel(0.02, 0.01, draws_1d);
  noise_doubling(std::max(draws_1d / 10, 20));
  two_parameter_panel(draws_2d);
}
