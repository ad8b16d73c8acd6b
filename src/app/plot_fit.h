// The pictures of a fit archive's /fit group (`cofsweep plot fit.h5`): the surrogate of
// each level's preshear ratio along the fitted parameter with the simulations, the
// measured band and the interval; the posterior of each parameter; the measured against
// the best-fit features as stresses (the yield locus, for --objective yield-locus).
#pragma once

#include <vector>

#include "plot/svg_plot.h"
#include "store/archive.h"

namespace cofsweep::app {

// Throws InputError (naming `source`) for a /fit group that lacks what the panels need.
std::vector<plot::PlotPanel> fit_panels(const store::ResultGroup& fit, const std::string& source);

}  // namespace cofsweep::app
