// Line charts as SVG, without dependencies: what `cofsweep plot` draws (stress curves,
// steady values against a swept parameter) and what the docs show.
//
// The SVG is also what the tests read, so its elements say what they are: every series is
// a <g class='series' data-series='KEY'>, every plot area a <rect class='plot-area'>,
// reference lines and bands carry class 'setpoint', 'measured-band' or 'crossing', and the
// figure's one legend is a <g class='legend'> below the panels (outside every plot area)
// whose box is a <rect class='legend-box'>.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace cofsweep::plot {

struct PlotSeries {
  std::string label;  // shown in the legend (empty: no legend entry)
  std::string key;    // data-series attribute: the curve's identity across panels (empty: the label)
  std::vector<double> x, y;
  std::vector<double> y_error;  // optional error bars (same length as y)
  // Optional band around the line (same length as x): filled from band_lo to band_hi.
  std::vector<double> band_lo, band_hi;
  std::string color;     // empty: from the palette, by the series' index in the panel
  std::string dash;      // stroke-dasharray ("": solid)
  bool dashed = false;   // shorthand for dash "6,4" when dash is empty
  bool markers = false;  // points instead of (or with) a line
  bool line = true;
};

// A reference drawn across a panel: a horizontal line (a servo set point), a vertical line
// (a crossing), a horizontal band (a measured mean +- sd with its mean as a line).
struct PlotMarker {
  enum class Kind { HorizontalLine, VerticalLine, HorizontalBand };
  Kind kind = Kind::HorizontalLine;
  double value = 0;       // the line (for a band: its centre line)
  double lo = 0, hi = 0;  // the band
  std::string label;      // legend entry (empty: none)
  std::string text;       // written beside the marker inside the panel (a vertical line's "mu = 0.24")
  std::string color = "#555555";
  std::string dash;
  std::string css_class;  // class of its element
};

struct PlotPanel {
  std::string title;
  std::string note;  // a second line under the title (what the panel could not show)
  std::string x_label, y_label;
  std::vector<PlotSeries> series;
  std::vector<PlotMarker> markers;
};

// The look of curve k of a figure: kPaletteSize distinct colours, then the same colours
// again with dash patterns, so that no two of the first 4 x kPaletteSize curves look the
// same. `dashed` (measured curves) starts from a dashed pattern.
inline constexpr std::size_t kPaletteSize = 12;
struct SeriesStyle {
  std::string color, dash;
};
SeriesStyle series_style(std::size_t k, bool dashed = false);

// Panels on a grid of `columns` columns, each panel 560 x 380 px, and below them the
// figure's legend: every labelled series (once per label and look) and marker, in columns
// sized to the longest label, labels longer than the legend's width cut with an ellipsis.
std::string render_svg(const std::vector<PlotPanel>& panels, int columns = 2);

// Tick positions for the range [lo, hi]: 4 to 8 "nice" values (1, 2, 5 times 10^k).
std::vector<double> nice_ticks(double lo, double hi);

// `label` cut to at most `max_chars` characters (UTF-8 code points), the last one an
// ellipsis when it was cut.
std::string truncate_label(const std::string& label, std::size_t max_chars);
// Characters (code points) of a UTF-8 text.
std::size_t text_length(const std::string& s);
// The width the renderer reckons a text of font size 11 takes (px per character).
inline constexpr double kLegendCharWidth = 6.2;

}  // namespace cofsweep::plot
