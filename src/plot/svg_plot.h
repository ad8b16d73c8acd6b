// Line charts as SVG, without dependencies: what `cofsweep plot` draws (stress curves,
// steady values against a swept parameter) and what the docs show.
#pragma once

#include <string>
#include <vector>

namespace cofsweep::plot {

struct PlotSeries {
  std::string label;  // shown in the legend (empty: no legend entry)
  std::vector<double> x, y;
  std::vector<double> y_error;  // optional error bars (same length as y)
  std::string color;            // empty: from the palette
  bool dashed = false;
  bool markers = false;  // points instead of (or with) a line
  bool line = true;
};

struct PlotPanel {
  std::string title;
  std::string x_label, y_label;
  std::vector<PlotSeries> series;
};

// Panels on a grid of `columns` columns; each panel 560 x 380 px.
std::string render_svg(const std::vector<PlotPanel>& panels, int columns = 2);

// Tick positions for the range [lo, hi]: 4 to 8 "nice" values (1, 2, 5 times 10^k).
std::vector<double> nice_ticks(double lo, double hi);

}  // namespace cofsweep::plot
