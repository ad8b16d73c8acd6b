// What a calibration compares with the simulation, from a measured file: per preshear
// level (a `test`), the steady preshear ratio tau/sigma and the yield ratios tau_y/sigma_S
// of its shear-to-failure intervals, each with its measurement variance
// (docs/fit.md, "Features").
//
// Ratios rather than stresses: a rotational (annular) tester shears a constant area, so
// its tau/sigma is the ratio of the forces on the shear plane, which is what the
// simulated cell's F_s/F_n is; the translational cell's area-corrected tau/sigma is not
// (it rises with the displacement as the rings separate). A simulated level is run at
// the measured sigma_pre and shear-to-failure stresses, so ratios compare like with like.
#pragma once

#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace cofsweep::measured {
struct MeasuredData;
}

namespace cofsweep::observe {

struct LevelTarget {
  std::string test;
  double sigma_pre_pa = 0;  // the level's preshear normal stress
  double preshear_ratio = 0, preshear_ratio_variance = 0;
  std::size_t preshear_intervals = 0;
  // Where preshear_ratio_variance comes from, in words ("the mean over 7 preshear
  // intervals", "batch means of the preshear interval", "the yield points' scatter about
  // the level's linear locus (one preshear reading: an analysis report)", ...), or empty
  // when nothing gave it (a single reading without three yield points: variance 0).
  std::string preshear_noise;
  bool preshear_single_reading = false;     // one sample in one preshear interval: an analysis report's point
  double locus_residual_variance_pa2 = -1;  // the yield points' tau about their line (3 or more points), else -1
  std::vector<double> failure_sigma_pa;     // normal stress of each shear-to-failure point
  std::vector<double> failure_ratio, failure_ratio_variance;
  // The level's first preshear interval (the one from the fresh packing): its peak ratio
  // (peak_ratio) and, where the file has its displacement, its whole curve as bin means
  // (binned_ratios over curve_edges_m, from 0 to its last displacement); empty without.
  double preshear_peak_ratio = std::numeric_limits<double>::quiet_NaN(), preshear_peak_variance = 0;
  std::vector<double> curve_edges_m, curve_ratio, curve_ratio_variance;
  // The bed (the diagnosis' features beside the stresses; NaN where the file has none):
  // the lid's rise over the first preshear interval (its last lid height minus its
  // first; variance 2 x the white noise of the lid heights, at least (0.1 um)^2 per
  // reading), and the bulk density the instrument reports for the level
  // (instrument_level_<test> rho_b_kg_m3; variance (0.2 %)^2: mass and height to 0.1 %).
  double dilation_m = std::numeric_limits<double>::quiet_NaN(), dilation_variance = 0;
  double bulk_density_kg_m3 = std::numeric_limits<double>::quiet_NaN(), bulk_density_variance = 0;
};

// The relative sd of a reported bulk density (LevelTarget::bulk_density_variance).
inline constexpr double kBulkDensityRelativeSd = 0.002;
// The resolution of one lid-height reading (the floor of LevelTarget::dilation_variance).
inline constexpr double kLidHeightResolutionM = 1e-7;

// The peak of a curve as the objectives compare it: the largest ratio
// sum(numerator) / sum(denominator) over a running window of kPeakWindowFraction of its
// samples (at least kPeakWindowMin). Sample by sample the peak of a noisy curve would be
// the largest excursion of its noise; a window of the same fraction of both curves
// compares a measured and a simulated curve sampled at different rates.
inline constexpr double kPeakWindowFraction = 0.05;
inline constexpr std::size_t kPeakWindowMin = 3;
std::size_t peak_window(std::size_t samples);
double peak_ratio(std::span<const double> numerator, std::span<const double> denominator);

// The whole-curve objective: sum(numerator) / sum(denominator) in kCurveBins equal bins
// of the displacement from 0 to the last displacement (the last edge just past it).
inline constexpr std::size_t kCurveBins = 8;
std::vector<double> curve_bin_edges(double last_displacement_m);
std::vector<double> binned_ratios(std::span<const double> displacement_m, std::span<const double> numerator,
                                  std::span<const double> denominator, std::span<const double> edges);

// The variance of one sample's white measurement noise in a series, from its second
// differences (a smooth trend, the curve's rise, cancels): sum (y[i+1] - 2 y[i] + y[i-1])^2
// / (6 (n - 2)). 0 for fewer than 3 values.
double white_noise_variance(std::span<const double> values);

// Per level, in the file's order. The steady part of a preshear interval is the second
// half of its displacement where the file has one (a simulated or converted curve), else
// its last kSteadyPreshearSamples samples (the instrument's convention,
// observe/yield_locus.h). Variances: of the mean over the level's preshear intervals
// when it has several; else by batch means (five batches of the steady part: the samples
// of one curve are correlated, the batch means nearly not). The yield ratios' variance is
// the residual variance of the level's linear locus (three or more points), converted to
// the ratio; with fewer points the preshear ratio's relative variance. The peak's and
// the curve bins' variance is the white noise of the first preshear interval's
// tau/sigma samples (white_noise_variance) over the samples averaged (the window, the
// bin): the granular system's own fluctuation is the seed scatter, which the
// calibration adds from its replicas. Throws std::invalid_argument for a level without
// a preshear interval.
//
// A level whose preshear is a single reading (an analysis report keeps one preshear point
// per level, no interval samples) gets the variance of one reading of this instrument on
// this sample: the yield points' residual variance about the level's linear locus (each
// yield point is one reading, after its own preshear) over sigma_pre^2, as the yield
// ratios get it (docs/fit.md, "A report alone"). With fewer than three yield points it
// stays 0 (preshear_noise empty): set_single_reading_sd then gives it, or the fit refuses.
std::vector<LevelTarget> calibration_targets(const measured::MeasuredData& data);

// A stated relative sd of one reading of tau/sigma (cofsweep fit --measurement-sd): the
// variance of every single-reading feature of the level (its preshear point, and its yield
// points where they are fewer than three) becomes (sd x ratio)^2, and preshear_noise says so.
void set_single_reading_sd(LevelTarget& level, double relative_sd);

}  // namespace cofsweep::observe
