// What a fit compares and what it fits: the objectives (which features of a measured
// test are matched) and the fitted parameters with their priors (docs/fit.md,
// "Objectives" and "Priors").
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "config/schema.h"
#include "fit/calibration.h"

namespace cofsweep::calibrate {

// What is compared (docs/fit.md, "Objectives"): the steady preshear ratio of each level
// (default); that and the preshear's peak ratio; the whole preshear curve as bin means;
// the steady ratio and the yield ratios of the shear-to-failure points (the yield locus).
enum class FitObjective { Steady, Peak, Curve, YieldLocus };
const char* objective_name(FitObjective o);
// From its name; throws InputError("--objective") for another.
FitObjective parse_objective(const std::string& name);

// The bed's features a fit may compare beside the objective's (the diagnosis does where
// every level has them): per level the lid's rise over the preshear and the bulk density
// after consolidation (observe::LevelTarget::dilation_m, bulk_density_kg_m3).
struct BedFeatures {
  bool dilation = false, bulk_density = false;
};

// A calibrated parameter: its config key (a real number of the schema), the column of the
// archive's case table that holds it, and its prior.
struct FittedParameter {
  const config::ParamSpec* spec = nullptr;
  std::string column;  // the short name where the key has one
  fit::Parameter prior;
};

// The default prior range of a config key, where the project has one (docs/fit.md,
// "Priors"): the sliding and rolling friction of particles and walls.
struct PriorRange {
  double lo = 0, hi = 0;
};
std::optional<PriorRange> default_prior(const std::string& key);

// "mu", "mu=0.05:0.6", "contact.rolling_friction=0:0.3": the parameters and their prior
// ranges (defaults for the usual ones: mu [0.02, 0.8], mu_r [0, 0.3], mu_wall [0.02, 0.8]).
// Throws InputError("--params") naming the bad entry.
std::vector<FittedParameter> parse_fitted_parameters(const std::vector<std::string>& entries);

}  // namespace cofsweep::calibrate
