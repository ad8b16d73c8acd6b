#include "plot/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <tuple>

namespace cofsweep::plot {

namespace {

constexpr double kWidth = 560, kHeight = 380;
constexpr double kLeft = 70, kRight = 20, kTop = 56, kBottom = 52;
constexpr std::size_t kNoteChars = 86;  // a note line across a panel
// Twelve colours that tell apart on white (tab10 and two more), then dash patterns.
const char* const kPalette[kPaletteSize] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
                                            "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#000080", "#469990"};
const char* const kDashes[] = {"", "6,4", "2,3", "9,3,2,3"};
constexpr double kLegendRow = 16, kLegendSwatch = 26, kLegendGap = 18;

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '\'')
      out += "&apos;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string number(double v) {
  char buf[32];
  if (v != 0 && (std::abs(v) < 1e-3 || std::abs(v) >= 1e5))
    std::snprintf(buf, sizeof buf, "%.3g", v);
  else
    std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string series_color(const PlotSeries& s, std::size_t k) {
  return s.color.empty() ? kPalette[k % kPaletteSize] : s.color;
}
std::string series_dash(const PlotSeries& s) { return !s.dash.empty() ? s.dash : s.dashed ? "6,4" : ""; }
std::string dash_attribute(const std::string& dash) {
  return dash.empty() ? std::string() : " stroke-dasharray='" + dash + "'";
}

// One legend entry: a swatch (line, band or point) and its text.
struct LegendEntry {
  enum class Swatch { Line, Band, Point } swatch = Swatch::Line;
  std::string label, color, dash, css_class;
  bool operator<(const LegendEntry& o) const {
    return std::tie(label, color, dash, swatch) < std::tie(o.label, o.color, o.dash, o.swatch);
  }
};

void render_panel(std::ostringstream& out, const PlotPanel& panel, double ox, double oy) {
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (const auto& s : panel.series) {
    for (std::size_t k = 0; k < s.x.size() && k < s.y.size(); ++k) {
      if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) continue;
      const double e = k < s.y_error.size() && std::isfinite(s.y_error[k]) ? s.y_error[k] : 0.0;
      x_lo = std::min(x_lo, s.x[k]);
      x_hi = std::max(x_hi, s.x[k]);
      y_lo = std::min(y_lo, s.y[k] - e);
      y_hi = std::max(y_hi, s.y[k] + e);
      if (k < s.band_lo.size() && k < s.band_hi.size() && std::isfinite(s.band_lo[k]) && std::isfinite(s.band_hi[k])) {
        y_lo = std::min(y_lo, s.band_lo[k]);
        y_hi = std::max(y_hi, s.band_hi[k]);
      }
    }
  }
  for (const auto& m : panel.markers) {
    if (m.kind == PlotMarker::Kind::VerticalLine) {
      if (std::isfinite(m.value)) x_lo = std::min(x_lo, m.value), x_hi = std::max(x_hi, m.value);
    } else if (m.kind == PlotMarker::Kind::HorizontalBand) {
      if (std::isfinite(m.lo) && std::isfinite(m.hi)) y_lo = std::min(y_lo, m.lo), y_hi = std::max(y_hi, m.hi);
    } else if (std::isfinite(m.value)) {
      y_lo = std::min(y_lo, m.value), y_hi = std::max(y_hi, m.value);
    }
  }
  if (x_lo > x_hi) x_lo = 0, x_hi = 1;
  if (y_lo > y_hi) y_lo = 0, y_hi = 1;
  if (x_hi == x_lo) x_lo -= 0.5, x_hi += 0.5;
  if (y_hi == y_lo) y_lo -= 0.5, y_hi += 0.5;
  const std::vector<double> xt = nice_ticks(x_lo, x_hi), yt = nice_ticks(y_lo, y_hi);
  x_lo = std::min(x_lo, xt.front());
  x_hi = std::max(x_hi, xt.back());
  y_lo = std::min(y_lo, yt.front());
  y_hi = std::max(y_hi, yt.back());
  const double pw = kWidth - kLeft - kRight, ph = kHeight - kTop - kBottom;
  auto px = [&](double x) { return ox + kLeft + (x - x_lo) / (x_hi - x_lo) * pw; };
  auto py = [&](double y) { return oy + kTop + (1.0 - (y - y_lo) / (y_hi - y_lo)) * ph; };

  out << "<g class='panel'>\n<text class='title' x='" << ox + kWidth / 2 << "' y='" << oy + 20
      << "' text-anchor='middle' font-size='15' font-weight='bold'>" << escape(panel.title) << "</text>\n";
  if (!panel.note.empty()) {
    // Two lines under the title at most, broken after "; ", the rest cut (and whole in a tooltip).
    std::vector<std::string> lines{""};
    for (std::size_t at = 0; at < panel.note.size();) {
      const std::size_t end = std::min(panel.note.find("; ", at), panel.note.size());
      const std::string part = panel.note.substr(at, end - at);
      if (!lines.back().empty() && text_length(lines.back()) + 2 + text_length(part) > kNoteChars) lines.emplace_back();
      lines.back() += (lines.back().empty() ? "" : "; ") + part;
      at = end + 2;
    }
    if (lines.size() > 2) lines.resize(2), lines[1] += " ...";
    for (std::size_t k = 0; k < lines.size(); ++k) {
      out << "<text class='note' x='" << ox + kWidth / 2 << "' y='" << oy + 34 + 13 * k
          << "' text-anchor='middle' font-size='11' fill='#a02020'>" << escape(truncate_label(lines[k], kNoteChars));
      if (k == 0 && (lines.size() > 1 || text_length(lines[0]) > kNoteChars))
        out << "<title>" << escape(panel.note) << "</title>";
      out << "</text>\n";
    }
  }
  out << "<rect class='plot-area' x='" << ox + kLeft << "' y='" << oy + kTop << "' width='" << pw << "' height='" << ph
      << "' fill='none' stroke='#444'/>\n";
  for (double t : xt) {
    out << "<line x1='" << px(t) << "' y1='" << oy + kTop << "' x2='" << px(t) << "' y2='" << oy + kTop + ph
        << "' stroke='#ddd'/>\n<text class='x-tick' x='" << px(t) << "' y='" << oy + kTop + ph + 16
        << "' text-anchor='middle' font-size='11'>" << number(t) << "</text>\n";
  }
  for (double t : yt) {
    out << "<line x1='" << ox + kLeft << "' y1='" << py(t) << "' x2='" << ox + kLeft + pw << "' y2='" << py(t)
        << "' stroke='#ddd'/>\n<text class='y-tick' x='" << ox + kLeft - 6 << "' y='" << py(t) + 4
        << "' text-anchor='end' font-size='11'>" << number(t) << "</text>\n";
  }
  out << "<text class='x-label' x='" << ox + kLeft + pw / 2 << "' y='" << oy + kHeight - 12
      << "' text-anchor='middle' font-size='12'>" << escape(panel.x_label) << "</text>\n";
  out << "<text class='y-label' transform='translate(" << ox + 16 << "," << oy + kTop + ph / 2 << ") rotate(-90)' "
      << "text-anchor='middle' font-size='12'>" << escape(panel.y_label) << "</text>\n";

  // Bands first (beneath the data), lines after the data.
  for (const auto& m : panel.markers) {
    if (m.kind != PlotMarker::Kind::HorizontalBand || !std::isfinite(m.lo) || !std::isfinite(m.hi)) continue;
    out << "<g class='" << escape(m.css_class) << "'><rect x='" << ox + kLeft << "' y='" << py(m.hi) << "' width='"
        << pw << "' height='" << std::max(0.5, py(m.lo) - py(m.hi)) << "' fill='" << m.color
        << "' fill-opacity='0.18'/>"
        << "<line x1='" << ox + kLeft << "' y1='" << py(m.value) << "' x2='" << ox + kLeft + pw << "' y2='"
        << py(m.value) << "' stroke='" << m.color << "' stroke-width='1.2'" << dash_attribute(m.dash) << "/></g>\n";
  }
  for (std::size_t k = 0; k < panel.series.size(); ++k) {
    const auto& s = panel.series[k];
    const std::string color = series_color(s, k);
    out << "<g class='series' data-series='" << escape(s.key.empty() ? s.label : s.key) << "' stroke='" << color << "'"
        << dash_attribute(series_dash(s)) << ">";
    if (!s.band_lo.empty() && s.band_lo.size() == s.x.size() && s.band_hi.size() == s.x.size()) {
      out << "<polygon class='series-band' fill='" << color << "' fill-opacity='0.18' stroke='none' points='";
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.band_hi[i])) out << px(s.x[i]) << "," << py(s.band_hi[i]) << " ";
      }
      for (std::size_t i = s.x.size(); i-- > 0;) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.band_lo[i])) out << px(s.x[i]) << "," << py(s.band_lo[i]) << " ";
      }
      out << "'/>";
    }
    if (s.line) {
      out << "<polyline fill='none' stroke-width='1.6' points='";
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) out << px(s.x[i]) << "," << py(s.y[i]) << " ";
      }
      out << "'/>";
    }
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (s.markers) {
        out << "<circle cx='" << px(s.x[i]) << "' cy='" << py(s.y[i]) << "' r='3.5' fill='" << color
            << "' stroke='none'/>";
      }
      if (i < s.y_error.size() && s.y_error[i] > 0) {
        out << "<line x1='" << px(s.x[i]) << "' y1='" << py(s.y[i] - s.y_error[i]) << "' x2='" << px(s.x[i]) << "' y2='"
            << py(s.y[i] + s.y_error[i]) << "' stroke-dasharray='none'/>";
      }
    }
    out << "</g>\n";
  }
  for (const auto& m : panel.markers) {
    if (m.kind == PlotMarker::Kind::HorizontalBand || !std::isfinite(m.value)) continue;
    out << "<g class='" << escape(m.css_class) << "'>";
    if (m.kind == PlotMarker::Kind::HorizontalLine) {
      out << "<line x1='" << ox + kLeft << "' y1='" << py(m.value) << "' x2='" << ox + kLeft + pw << "' y2='"
          << py(m.value) << "' stroke='" << m.color << "' stroke-width='1.2'" << dash_attribute(m.dash) << "/>";
    } else {
      const double x = px(m.value);
      out << "<line x1='" << x << "' y1='" << oy + kTop << "' x2='" << x << "' y2='" << oy + kTop + ph << "' stroke='"
          << m.color << "' stroke-width='1.4'" << dash_attribute(m.dash) << "/>";
      if (!m.text.empty()) {
        // Beside the line near the top of the plot area, on the side with more room.
        const bool right = x < ox + kLeft + pw / 2;
        out << "<text x='" << (right ? x + 5 : x - 5) << "' y='" << oy + kTop + 14 << "' text-anchor='"
            << (right ? "start" : "end") << "' font-size='11' fill='" << m.color
            << "' stroke='white' stroke-width='3' paint-order='stroke'>" << escape(m.text) << "</text>";
      }
    }
    out << "</g>\n";
  }
  out << "</g>\n";
}

std::vector<LegendEntry> legend_entries(const std::vector<PlotPanel>& panels) {
  std::vector<LegendEntry> entries;
  std::set<LegendEntry> seen;
  auto add = [&](const LegendEntry& e) {
    if (!e.label.empty() && seen.insert(e).second) entries.push_back(e);
  };
  for (const auto& panel : panels) {
    for (std::size_t k = 0; k < panel.series.size(); ++k) {
      const auto& s = panel.series[k];
      add({.swatch = !s.band_lo.empty() ? LegendEntry::Swatch::Band
                     : s.line           ? LegendEntry::Swatch::Line
                                        : LegendEntry::Swatch::Point,
           .label = s.label,
           .color = series_color(s, k),
           .dash = series_dash(s),
           .css_class = "series"});
    }
    for (const auto& m : panel.markers) {
      add({.swatch = m.kind == PlotMarker::Kind::HorizontalBand ? LegendEntry::Swatch::Band : LegendEntry::Swatch::Line,
           .label = m.label,
           .color = m.color,
           .dash = m.dash,
           .css_class = m.css_class});
    }
  }
  return entries;
}

}  // namespace

SeriesStyle series_style(std::size_t k, bool dashed) {
  const std::size_t round = k / kPaletteSize + (dashed ? 1 : 0);
  return {kPalette[k % kPaletteSize], kDashes[round % 4]};
}

std::size_t text_length(const std::string& s) {
  std::size_t n = 0;
  for (const unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

std::string truncate_label(const std::string& label, std::size_t max_chars) {
  if (text_length(label) <= max_chars) return label;
  if (max_chars == 0) return {};
  std::string out;
  std::size_t n = 0;
  for (const unsigned char c : label) {
    if ((c & 0xC0) != 0x80 && ++n == max_chars) break;  // the start of the character that makes room for the ellipsis
    out += static_cast<char>(c);
  }
  return out + "\xE2\x80\xA6";
}

std::vector<double> nice_ticks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 5.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double f : {1.0, 2.0, 5.0, 10.0}) {
    step = f * magnitude;
    if (span / step <= 7.0) break;
  }
  // Data beyond the outer ticks by less than kSlack of a step does not get a tick of its
  // own (a tau of -10 Pa at the start would cost the axis a step of 500 Pa); the axis still
  // reaches the data.
  constexpr double kSlack = 0.05;
  std::vector<double> ticks;
  for (double t = std::floor(lo / step + kSlack) * step; t <= hi + 0.5 * step; t += step) {
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
    if (ticks.size() > 20) break;
  }
  while (ticks.size() > 1 && ticks[ticks.size() - 2] >= hi - kSlack * step) ticks.pop_back();
  if (ticks.back() < hi - kSlack * step) ticks.push_back(ticks.back() + step);
  return ticks;
}

std::string render_svg(const std::vector<PlotPanel>& panels, int columns) {
  columns = std::max(1, std::min<int>(columns, static_cast<int>(panels.size())));
  const int rows = (static_cast<int>(panels.size()) + columns - 1) / columns;
  const double width = kWidth * columns, grid_height = kHeight * rows;

  // The legend: in the empty cells of the last row of panels if it fits there, else below
  // the panels; as many columns as the longest label lets fit.
  const std::vector<LegendEntry> entries = legend_entries(panels);
  std::size_t longest = 0;
  for (const auto& e : entries) longest = std::max(longest, text_length(e.label));
  const double entry_width = kLegendSwatch + 6 + kLegendCharWidth * static_cast<double>(longest) + kLegendGap;
  struct Layout {
    std::size_t columns = 1, rows = 0, max_chars = 0;
    double column_width = 0, height = 0;
  };
  auto layout = [&](double available) {
    Layout l;
    l.columns = entries.empty()
                    ? 1
                    : std::clamp<std::size_t>(static_cast<std::size_t>(available / entry_width), 1, entries.size());
    l.column_width = std::min(entry_width, available / static_cast<double>(l.columns));
    l.max_chars =
        static_cast<std::size_t>(std::max(4.0, (l.column_width - kLegendSwatch - 6 - kLegendGap) / kLegendCharWidth));
    l.rows = (entries.size() + l.columns - 1) / l.columns;
    l.height = entries.empty() ? 0 : kLegendRow * static_cast<double>(l.rows) + 12;
    return l;
  };
  const std::size_t empty_cells = static_cast<std::size_t>(rows * columns) - panels.size();
  Layout legend = layout(width - 20);
  double legend_x = 10, legend_y = grid_height + 2, height = grid_height + (entries.empty() ? 0 : legend.height + 12);
  if (empty_cells > 0 && !entries.empty()) {
    const Layout in_cell = layout(kWidth * static_cast<double>(empty_cells) - 30);
    // Only without cut labels and within the cell's height (beside the last panel's plot area).
    if (in_cell.height <= kHeight - kTop - 10 && in_cell.column_width >= entry_width - 1e-9) {
      legend = in_cell;
      legend_x = kWidth * static_cast<double>(panels.size() % static_cast<std::size_t>(columns)) + 20;
      legend_y = kHeight * static_cast<double>(rows - 1) + kTop;
      height = grid_height;
    }
  }
  const std::size_t legend_columns = legend.columns, max_chars = legend.max_chars;
  const double column_width = legend.column_width, legend_height = legend.height;

  std::ostringstream out;
  out << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << height << "' viewBox='0 0 "
      << width << " " << height << "' font-family='Helvetica, Arial, sans-serif'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n";
  for (std::size_t k = 0; k < panels.size(); ++k) {
    render_panel(out, panels[k], kWidth * static_cast<double>(k % columns), kHeight * static_cast<double>(k / columns));
  }
  if (!entries.empty()) {
    const double x0 = legend_x, y0 = legend_y;
    out << "<g class='legend'>\n<rect class='legend-box' x='" << x0 << "' y='" << y0 << "' width='"
        << column_width * static_cast<double>(legend_columns) << "' height='" << legend_height
        << "' fill='white' stroke='#bbb'/>\n";
    for (std::size_t k = 0; k < entries.size(); ++k) {
      const auto& e = entries[k];
      const double lx = x0 + 8 + column_width * static_cast<double>(k % legend_columns);
      const double ly = y0 + 6 + kLegendRow * static_cast<double>(k / legend_columns) + 11;
      out << "<g class='legend-entry' data-for='" << escape(e.css_class) << "'>";
      if (e.swatch == LegendEntry::Swatch::Band) {
        out << "<rect x='" << lx << "' y='" << ly - 9 << "' width='" << kLegendSwatch - 4 << "' height='10' fill='"
            << e.color << "' fill-opacity='0.25' stroke='" << e.color << "'/>";
      } else if (e.swatch == LegendEntry::Swatch::Point) {
        out << "<circle cx='" << lx + (kLegendSwatch - 4) / 2 << "' cy='" << ly - 4 << "' r='3.5' fill='" << e.color
            << "'/>";
      } else {
        out << "<line x1='" << lx << "' y1='" << ly - 4 << "' x2='" << lx + kLegendSwatch - 4 << "' y2='" << ly - 4
            << "' stroke='" << e.color << "' stroke-width='2'" << dash_attribute(e.dash) << "/>";
      }
      const std::string shown = truncate_label(e.label, max_chars);
      out << "<text x='" << lx + kLegendSwatch + 2 << "' y='" << ly << "' font-size='11' data-width='"
          << kLegendCharWidth * static_cast<double>(text_length(shown)) << "'>" << escape(shown);
      if (shown != e.label) out << "<title>" << escape(e.label) << "</title>";
      out << "</text></g>\n";
    }
    out << "</g>\n";
  }
  out << "</svg>\n";
  return out.str();
}

}  // namespace cofsweep::plot
