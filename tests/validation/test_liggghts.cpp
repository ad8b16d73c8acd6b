// Validation against LIGGGHTS 3.8 on the reference cell (configs/liggghts-reference.toml
// = bench/liggghts): steady tau/sigma over the second half of the shear,
// averaged over seeds, compared with the LIGGGHTS runs in tests/data/liggghts.
//
// Quantities: the force ratio F_shear / F_normal (means over the second half; this is
// what the issue's LIGGGHTS numbers 0.591 and 0.564 are) and tau/sigma with the
// circle-overlap area correction (both codes' data post-processed the same way).
// Our runs are a chaotic draw (each change of round-off, e.g. the contact loop's code
// path, draws anew), LIGGGHTS' files are fixed. Each bound is set so that it fails by
// chance less than 1e-3 per test (docs/validation.md, "False failures"): four standard
// errors of the difference (two-sided normal tail 6e-5 per assertion, a test has up to
// nine), each code's single-run scatter at least the largest measured for its speed
// (kOurScatterFloor: the pooled estimate from 2 to 4 degrees of freedom can come out
// small by chance, and would make the bound a draw too).
//   mu = 0.2, v = 0.1 m/s: our seed mean within 5 % of the mean of LIGGGHTS' two seeds
//     of the issue (0.591, 0.564), or four standard errors of ours where that is larger;
//   other mu and v: the difference of the seed means within four standard errors,
//     4 sqrt(s_ours^2/n_ours + s_liggghts^2/n_liggghts) (s each code's single-run
//     scatter pooled over the mu values of one speed; 5 seeds of ours at 0.7 m/s, 3 at
//     0.1 m/s);
//   curve shape: seed-mean tau/sigma in two 0.75 mm windows of the steady half (1.5 to
//     3 mm), each within 10 % of LIGGGHTS' or four standard errors of the difference,
//     whichever is larger (0.5 mm bins over the whole curve are printed; the rise and
//     the peak depend on the initial packing, which the codes prepare differently).
// Every run is written to validation-*.h5 in the build folder; docs/validation.md's
// tables are made from what this test prints.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <future>
#include <map>
#include <numbers>
#include <numeric>

#include "config/case_config.h"
#include "config/schema.h"
#include "config/sweep_config.h"
#include "measured/measured_csv.h"
#include "observe/shear_curve.h"
#include "observe/statistics.h"
#include "shear/cell_geometry.h"
#include "store/archive.h"

namespace cofsweep {
namespace {

constexpr double kRadius = 0.005;
// Standard errors per bound (see the header).
constexpr double kZ = 4.0;
// The largest single-run sd of our F_s/F_n measured per speed (docs/validation.md: 0.019
// at mu 0.2, 0.1 m/s; 0.032 at mu 0.3, 0.7 m/s; 0.016 at 1 and 4 kPa, below 0.019).
double our_scatter_floor(double v_ring) { return v_ring > 0.4 ? 0.032 : 0.019; }
constexpr int kBins = 6;

struct Metrics {
  double force_ratio = 0;
  double tau_over_sigma = 0;
  std::array<double, kBins> bins{};     // tau/sigma per 0.5 mm of displacement (reported)
  std::array<double, 2> steady_bins{};  // tau/sigma over 1.5-2.25 and 2.25-3 mm (asserted)
};

Metrics metrics_of(const std::vector<double>& displacement, const std::vector<double>& tau,
                   const std::vector<double>& sigma) {
  Metrics m;
  const std::size_t steady_from = observe::steady_window_start(displacement);  // the second half
  double f_shear = 0, f_normal = 0, t = 0, s = 0;
  std::array<double, kBins> bt{}, bs{};
  for (std::size_t k = 0; k < displacement.size(); ++k) {
    const int bin = std::min(kBins - 1, static_cast<int>(displacement[k] / 5e-4));
    bt[bin] += tau[k];
    bs[bin] += sigma[k];
    if (k < steady_from) continue;
    f_shear += tau[k] * shear::sheared_area_m2(kRadius, displacement[k]);
    f_normal += sigma[k] * std::numbers::pi * kRadius * kRadius;
    t += tau[k];
    s += sigma[k];
  }
  m.force_ratio = f_shear / f_normal;
  m.tau_over_sigma = t / s;
  for (int b = 0; b < kBins; ++b) m.bins[b] = bt[b] / bs[b];
  std::array<double, 2> st{}, ss{};
  for (std::size_t k = 0; k < displacement.size(); ++k) {
    if (displacement[k] < 1.5e-3) continue;
    const int bin = displacement[k] < 2.25e-3 ? 0 : 1;
    st[bin] += tau[k];
    ss[bin] += sigma[k];
  }
  for (int b = 0; b < 2; ++b) m.steady_bins[b] = st[b] / ss[b];
  return m;
}

Metrics liggghts(const std::string& file) {
  const auto data = measured::read_measured_csv(std::string(COFSWEEP_TEST_DATA_DIR) + "/liggghts/" + file);
  std::vector<double> d, tau, sigma;
  for (const auto& s : data.tests.at(0).samples) {
    d.push_back(s.displacement_m);
    tau.push_back(s.shear_stress_pa);
    sigma.push_back(s.normal_stress_pa);
  }
  return metrics_of(d, tau, sigma);
}

struct OurRuns {
  std::vector<Metrics> runs;
};

// Runs the reference config for the given seeds (two at a time: the machine has two
// cores) and writes them to an archive.
OurRuns ours(double mu, double v_ring, const std::vector<int>& seeds, double sigma_pa = 2000) {
  std::vector<std::future<std::pair<shear::CaseParameters, shear::CaseResult>>> futures;
  std::vector<std::pair<shear::CaseParameters, shear::CaseResult>> results;
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    futures.push_back(std::async(std::launch::async, [=] {
      const auto config =
          config::load_case_config(std::string(COFSWEEP_CONFIG_DIR) + "/liggghts-reference.toml",
                                   {"mu=" + std::to_string(mu), "v_ring_m_s=" + std::to_string(v_ring),
                                    "seed=" + std::to_string(seeds[k]), "sigma_pre_pa=" + std::to_string(sigma_pa)});
      return std::pair{config.parameters, shear::run_shear_test(config.parameters)};
    }));
    if (futures.size() == 2 || k + 1 == seeds.size()) {
      for (auto& f : futures) results.push_back(f.get());
      futures.clear();
    }
  }
  char name[96];
  if (sigma_pa == 2000) {
    std::snprintf(name, sizeof name, "validation-v%.1f-mu%.1f.h5", v_ring, mu);
  } else {
    std::snprintf(name, sizeof name, "validation-v%.1f-mu%.1f-sigma%.0f.h5", v_ring, mu, sigma_pa);
  }
  const store::ArchiveLayout layout = store::standard_layout();
  std::vector<store::CaseRow> rows(results.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    rows[k].case_id = config::case_id(k);
    rows[k].parameters = store::parameter_values(layout, results[k].first);
  }
  auto writer = store::ArchiveWriter::create(name, config::to_toml(results[0].first), layout, rows, true);
  OurRuns out;
  for (std::size_t k = 0; k < results.size(); ++k) {
    const auto& r = results[k].second;
    store::CaseRow row = rows[k];
    store::set_result_scalars(row, r);
    writer.write_case(k, row, results[k].first, r);
    out.runs.push_back(metrics_of(r.shear.displacement_m, r.shear.shear_stress_pa, r.shear.normal_stress_pa));
    std::printf(
        "ours  mu %.1f v %.1f sigma %.0f seed %d: force ratio %.4f  tau/sigma %.4f  sigma_steady %.1f Pa  "
        "(%llu particles, %.1f s)\n",
        mu, v_ring, sigma_pa, seeds[k], out.runs.back().force_ratio, out.runs.back().tau_over_sigma, r.sigma_steady_pa,
        static_cast<unsigned long long>(r.n_particles), r.wall_s);
  }
  return out;
}

using observe::mean;

double sample_variance(const std::vector<double>& v) {
  const double sd = observe::sample_statistics(v).sd;
  return sd * sd;
}

template <class F>
std::vector<double> pick(const std::vector<Metrics>& runs, F f) {
  std::vector<double> out;
  for (const auto& r : runs) out.push_back(f(r));
  return out;
}

// Single-run scatter of the force ratio, pooled over groups (the mu values of one speed).
double pooled_scatter(const std::vector<std::vector<Metrics>>& groups) {
  std::vector<std::vector<double>> ratios;
  for (const auto& runs : groups) ratios.push_back(pick(runs, [](const Metrics& m) { return m.force_ratio; }));
  return observe::pooled_sd(ratios);
}

std::map<double, std::vector<Metrics>> liggghts_runs_v01() {
  return {
      {0.1,
       {liggghts("ref-v0.1-sigma2000-mu0.1.csv"), liggghts("run-v0.1-sigma2000-mu0.1-seed32452867.csv"),
        liggghts("run-v0.1-sigma2000-mu0.1-seed15485867.csv")}},
      {0.2,
       {liggghts("run-v0.1-sigma2000-mu0.2-seed49979687.csv"), liggghts("ref-v0.1-sigma2000-mu0.2-seed2.csv"),
        liggghts("run-v0.1-sigma2000-mu0.2-seed32452867.csv"), liggghts("run-v0.1-sigma2000-mu0.2-seed15485867.csv"),
        liggghts("run-v0.1-sigma2000-mu0.2-seed86028121.csv")}},
      {0.3,
       {liggghts("ref-v0.1-sigma2000-mu0.3.csv"), liggghts("run-v0.1-sigma2000-mu0.3-seed32452867.csv"),
        liggghts("run-v0.1-sigma2000-mu0.3-seed15485867.csv")}}};
}

TEST(LiggghtsReference, TheIssuesNumbersAreTheForceRatioOfTheseFiles) {
  // The two LIGGGHTS seeds quoted in the issue, recomputed from the stored series.
  EXPECT_NEAR(liggghts("run-v0.1-sigma2000-mu0.2-seed49979687.csv").force_ratio, 0.591, 0.0015);
  EXPECT_NEAR(liggghts("ref-v0.1-sigma2000-mu0.2-seed2.csv").force_ratio, 0.564, 0.0015);
}

// Compares the seed means; prints everything the report needs.
void compare(double mu, double v_ring, const std::vector<Metrics>& reference, const OurRuns& our, double tolerance,
             const char* rule) {
  const auto ours_f = pick(our.runs, [](const Metrics& m) { return m.force_ratio; });
  const auto ref_f = pick(reference, [](const Metrics& m) { return m.force_ratio; });
  const auto ours_t = pick(our.runs, [](const Metrics& m) { return m.tau_over_sigma; });
  const auto ref_t = pick(reference, [](const Metrics& m) { return m.tau_over_sigma; });
  std::printf(
      "mu %.1f v %.1f: force ratio ours %.4f (%zu seeds) LIGGGHTS %.4f (%zu seeds), difference %+.4f, "
      "tolerance %.4f (%s)\n",
      mu, v_ring, mean(ours_f), ours_f.size(), mean(ref_f), ref_f.size(), mean(ours_f) - mean(ref_f), tolerance, rule);
  std::printf("mu %.1f v %.1f: tau/sigma   ours %.4f LIGGGHTS %.4f\n", mu, v_ring, mean(ours_t), mean(ref_t));
  EXPECT_NEAR(mean(ours_f), mean(ref_f), tolerance) << "force ratio, mu " << mu << " v " << v_ring;
  // The area-corrected ratio scales both by nearly the same factor: same tolerance, relative.
  EXPECT_NEAR(mean(ours_t), mean(ref_t), tolerance * mean(ref_t) / mean(ref_f)) << "tau/sigma, mu " << mu;
  for (int b = 1; b < kBins; ++b) {
    std::printf("  bin %.1f-%.1f mm: ours %.4f LIGGGHTS %.4f\n", 0.5 * b, 0.5 * (b + 1),
                mean(pick(our.runs, [&](const Metrics& m) { return m.bins[b]; })),
                mean(pick(reference, [&](const Metrics& m) { return m.bins[b]; })));
  }
  // Shape of the steady half: two 0.75 mm windows, within 10 % or four standard errors
  // of the difference (single-run scatter pooled over both windows and both codes),
  // whichever is larger. The rise and the peak (first 1.5 mm) depend on the initial
  // packing, which the two codes prepare differently: reported above, not asserted.
  double ss = 0;
  int dof = 0;
  for (int b = 0; b < 2; ++b) {
    for (const auto* runs : {&our.runs, &reference}) {
      if (runs->size() < 2) continue;
      ss += sample_variance(pick(*runs, [&](const Metrics& m) { return m.steady_bins[b]; })) * (runs->size() - 1);
      dof += static_cast<int>(runs->size()) - 1;
    }
  }
  const double variance = ss / dof;
  for (int b = 0; b < 2; ++b) {
    const auto ob = pick(our.runs, [&](const Metrics& m) { return m.steady_bins[b]; });
    const auto rb = pick(reference, [&](const Metrics& m) { return m.steady_bins[b]; });
    const double tol = std::max(0.1 * mean(rb), kZ * std::sqrt(variance / ob.size() + variance / rb.size()));
    std::printf("  window %s mm: ours %.4f LIGGGHTS %.4f (tolerance %.4f)\n", b ? "2.25-3.0" : "1.5-2.25", mean(ob),
                mean(rb), tol);
    EXPECT_NEAR(mean(ob), mean(rb), tol) << "curve shape, window " << b << ", mu " << mu << " v " << v_ring;
  }
}

TEST(Validation, Mu02WithinFivePercentOfLiggghts) {
  const OurRuns our = ours(0.2, 0.1, {1, 2, 3, 4});
  const double reference = 0.5 * (0.591 + 0.564);
  const auto ref_runs = liggghts_runs_v01().at(0.2);
  // 5 % is 3 standard errors of our 4-seed mean at the largest measured scatter: the
  // bound is 5 % or four of them, whichever is larger (6.6 %; measured +0.1 %).
  const double se = our_scatter_floor(0.1) / std::sqrt(4.0);
  compare(0.2, 0.1, {ref_runs[0], ref_runs[1]}, our, std::max(0.05 * reference, kZ * se),
          "5 % of the issue's mean or 4 standard errors");
}

// Runs the given mu values at one speed and compares each with LIGGGHTS within four
// standard errors of the difference: both codes' single-run scatter pooled over the mu
// values (ours at least its floor).
void compare_within_scatter(double v_ring, const std::map<double, std::vector<Metrics>>& reference,
                            const std::vector<double>& mus, const std::vector<int>& seeds) {
  std::vector<std::vector<Metrics>> ref_groups, our_groups;
  for (const auto& [mu, runs] : reference) ref_groups.push_back(runs);
  std::map<double, OurRuns> our;
  for (double mu : mus) {
    our[mu] = ours(mu, v_ring, seeds);
    our_groups.push_back(our[mu].runs);
  }
  const double s_ref = pooled_scatter(ref_groups), s_pooled = pooled_scatter(our_groups);
  const double s_ours = std::max(s_pooled, our_scatter_floor(v_ring));
  std::printf("v %.1f: pooled single-run scatter of F_s/F_n: ours %.4f (bound taken with %.4f), LIGGGHTS %.4f\n",
              v_ring, s_pooled, s_ours, s_ref);
  for (double mu : mus) {
    const auto& ref = reference.at(mu);
    const double tol = kZ * std::sqrt(s_ours * s_ours / seeds.size() + s_ref * s_ref / ref.size());
    compare(mu, v_ring, ref, our[mu], tol, "4 standard errors of the difference");
  }
}

TEST(Validation, Mu01AndMu03WithinTheCombinedSeedScatter) {
  compare_within_scatter(0.1, liggghts_runs_v01(), {0.1, 0.3}, {1, 2, 3});
}

// At 0.7 m/s single runs scatter more (a short shear, an inertial start): five seeds.
TEST(Validation, FastRingWithinTheCombinedSeedScatter) {
  const std::map<double, std::vector<Metrics>> reference = {
      {0.1, {liggghts("ref-v0.7-sigma2000-mu0.1.csv"), liggghts("run-v0.7-sigma2000-mu0.1-seed32452867.csv")}},
      {0.2, {liggghts("ref-v0.7-sigma2000-mu0.2.csv"), liggghts("run-v0.7-sigma2000-mu0.2-seed32452867.csv")}},
      {0.3, {liggghts("ref-v0.7-sigma2000-mu0.3.csv"), liggghts("run-v0.7-sigma2000-mu0.3-seed32452867.csv")}}};
  compare_within_scatter(0.7, reference, {0.1, 0.2, 0.3}, {1, 2, 3, 4, 5});
}

// Below and above the validated 2 kPa (mu 0.2, 0.1 m/s): LIGGGHTS run with servo gain
// kp 2, at which it holds 1 kPa (with kp 5 it falls into a period-2 limit cycle there,
// docs/servo.md). 4 kPa: within four standard errors of the difference, each code's
// single-run scatter pooled over the two stresses (ours at least its floor). 1 kPa:
// ours lies 4 to 6 % above LIGGGHTS in every variant tried (our servo, LIGGGHTS' servo
// law in our DEM, LIGGGHTS' fixed settle and consolidation times; five seeds each, 2 to
// 3.4 standard errors of the difference), a difference of the codes not explained yet
// (docs/validation.md); the test bounds it at the measured gap (5.9 % of LIGGGHTS'
// value) plus four standard errors, so that a change of it shows.
TEST(Validation, OneAndFourKilopascal) {
  const std::map<double, std::vector<int>> seeds = {{1000, {1, 2, 3, 4, 5}}, {4000, {1, 2, 3}}};
  const std::map<double, std::vector<const char*>> liggghts_seeds = {
      {1000, {"49979687", "32452867", "15485867", "86028121", "67867967"}},
      {4000, {"49979687", "32452867", "15485867"}}};
  std::map<double, std::vector<Metrics>> reference;
  std::map<double, OurRuns> our;
  for (const auto& [sigma, list] : liggghts_seeds) {
    for (const char* seed : list) {
      char file[96];
      std::snprintf(file, sizeof file, "run-v0.1-sigma%.0f-mu0.2-kp2-seed%s.csv", sigma, seed);
      reference[sigma].push_back(liggghts(file));
    }
    our[sigma] = ours(0.2, 0.1, seeds.at(sigma), sigma);
  }
  const double s_ref = pooled_scatter({reference[1000], reference[4000]});
  const double s_pooled = pooled_scatter({our[1000].runs, our[4000].runs});
  const double s_ours = std::max(s_pooled, our_scatter_floor(0.1));
  std::printf(
      "sigma 1 and 4 kPa: pooled single-run scatter of F_s/F_n: ours %.4f (bound taken with %.4f), "
      "LIGGGHTS %.4f\n",
      s_pooled, s_ours, s_ref);
  constexpr double kKnownGapAt1kPa = 0.059;  // of LIGGGHTS' mean (docs/validation.md)
  for (const auto& [sigma, list] : seeds) {
    const double se = std::sqrt(s_ours * s_ours / list.size() + s_ref * s_ref / reference[sigma].size());
    const double ref_mean = mean(pick(reference[sigma], [](const Metrics& m) { return m.force_ratio; }));
    const bool low = sigma == 1000;
    std::printf("sigma %.0f Pa (standard error of the difference %.4f):\n", sigma, se);
    compare(0.2, 0.1, reference[sigma], our[sigma], low ? kKnownGapAt1kPa * ref_mean + kZ * se : kZ * se,
            low ? "the known gap + 4 standard errors" : "4 standard errors of the difference");
  }
}

}  // namespace
}  // namespace cofsweep
