// How the DEM's seed-to-seed scatter of a feature depends on the parameters.
#pragma once

namespace cofsweep::fit {

// constant: the same covariance everywhere; proportional: proportional to f (the same
// coefficient of variation everywhere).
enum class ScatterModel { constant, proportional };

}  // namespace cofsweep::fit
