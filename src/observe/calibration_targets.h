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

#include <string>
#include <vector>

namespace cofsweep::observe {

struct MeasuredData;

struct LevelTarget {
  std::string test;
  double sigma_pre_pa = 0;  // the level's preshear normal stress
  double preshear_ratio = 0, preshear_ratio_variance = 0;
  std::size_t preshear_intervals = 0;
  std::vector<double> failure_sigma_pa;  // normal stress of each shear-to-failure point
  std::vector<double> failure_ratio, failure_ratio_variance;
};

// Per level, in the file's order. The steady part of a preshear interval is the second
// half of its displacement where the file has one (a simulated or converted curve), else
// its last kSteadyPreshearSamples samples (the instrument's convention,
// observe/yield_locus.h). Variances: of the mean over the level's preshear intervals
// when it has several; else by batch means (five batches of the steady part: the samples
// of one curve are correlated, the batch means nearly not). The yield ratios' variance is
// the residual variance of the level's linear locus (three or more points), converted to
// the ratio; with fewer points the preshear ratio's relative variance. Throws
// std::invalid_argument for a level without a preshear interval.
std::vector<LevelTarget> calibration_targets(const MeasuredData& data);

}  // namespace cofsweep::observe
