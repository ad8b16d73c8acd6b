#include "plot/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace cofsweep::plot {

namespace {

constexpr double kWidth = 560, kHeight = 380;
constexpr double kLeft = 70, kRight = 20, kTop = 36, kBottom = 52;
const char* const kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

std::string number(double v) {
  char buf[32];
  if (v != 0 && (std::abs(v) < 1e-3 || std::abs(v) >= 1e5)) std::snprintf(buf, sizeof buf, "%.3g", v);
  else std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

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

  out << "<text x='" << ox + kWidth / 2 << "' y='" << oy + 22 << "' text-anchor='middle' font-size='15' "
      << "font-weight='bold'>" << escape(panel.title) << "</text>\n";
  out << "<rect x='" << ox + kLeft << "' y='" << oy + kTop << "' width='" << pw << "' height='" << ph
      << "' fill='none' stroke='#444'/>\n";
  for (double t : xt) {
    out << "<line x1='" << px(t) << "' y1='" << oy + kTop << "' x2='" << px(t) << "' y2='" << oy + kTop + ph
        << "' stroke='#ddd'/>\n<text x='" << px(t) << "' y='" << oy + kTop + ph + 16
        << "' text-anchor='middle' font-size='11'>" << number(t) << "</text>\n";
  }
  for (double t : yt) {
    out << "<line x1='" << ox + kLeft << "' y1='" << py(t) << "' x2='" << ox + kLeft + pw << "' y2='" << py(t)
        << "' stroke='#ddd'/>\n<text x='" << ox + kLeft - 6 << "' y='" << py(t) + 4
        << "' text-anchor='end' font-size='11'>" << number(t) << "</text>\n";
  }
  out << "<text x='" << ox + kLeft + pw / 2 << "' y='" << oy + kHeight - 12 << "' text-anchor='middle' font-size='12'>"
      << escape(panel.x_label) << "</text>\n";
  out << "<text transform='translate(" << ox + 16 << "," << oy + kTop + ph / 2 << ") rotate(-90)' "
      << "text-anchor='middle' font-size='12'>" << escape(panel.y_label) << "</text>\n";

  int legend_row = 0;
  for (std::size_t k = 0; k < panel.series.size(); ++k) {
    const auto& s = panel.series[k];
    const std::string color = s.color.empty() ? kPalette[k % 10] : s.color;
    if (s.line) {
      out << "<polyline fill='none' stroke='" << color << "' stroke-width='1.6'"
          << (s.dashed ? " stroke-dasharray='6,4'" : "") << " points='";
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) out << px(s.x[i]) << "," << py(s.y[i]) << " ";
      }
      out << "'/>\n";
    }
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (s.markers) out << "<circle cx='" << px(s.x[i]) << "' cy='" << py(s.y[i]) << "' r='3.5' fill='" << color << "'/>\n";
      if (i < s.y_error.size() && s.y_error[i] > 0) {
        out << "<line x1='" << px(s.x[i]) << "' y1='" << py(s.y[i] - s.y_error[i]) << "' x2='" << px(s.x[i])
            << "' y2='" << py(s.y[i] + s.y_error[i]) << "' stroke='" << color << "'/>\n";
      }
    }
    if (!s.label.empty()) {
      const double lx = ox + kLeft + 10, ly = oy + kTop + 14 + 15 * legend_row++;
      out << "<line x1='" << lx << "' y1='" << ly - 4 << "' x2='" << lx + 22 << "' y2='" << ly - 4 << "' stroke='"
          << color << "' stroke-width='2'" << (s.dashed ? " stroke-dasharray='6,4'" : "") << "/>\n"
          << "<text x='" << lx + 28 << "' y='" << ly << "' font-size='11'>" << escape(s.label) << "</text>\n";
    }
  }
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 5.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double f : {1.0, 2.0, 5.0, 10.0}) {
    step = f * magnitude;
    if (span / step <= 7.0) break;
  }
  std::vector<double> ticks;
  for (double t = std::floor(lo / step) * step; t <= hi + 0.5 * step; t += step) {
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
    if (ticks.size() > 20) break;
  }
  if (ticks.back() < hi) ticks.push_back(ticks.back() + step);
  return ticks;
}

std::string render_svg(const std::vector<PlotPanel>& panels, int columns) {
  columns = std::max(1, std::min<int>(columns, static_cast<int>(panels.size())));
  const int rows = (static_cast<int>(panels.size()) + columns - 1) / columns;
  std::ostringstream out;
  out << "<svg xmlns='http://www.w3.org/2000/svg' width='" << kWidth * columns << "' height='" << kHeight * rows
      << "' font-family='Helvetica, Arial, sans-serif'>\n<rect width='100%' height='100%' fill='white'/>\n";
  for (std::size_t k = 0; k < panels.size(); ++k) {
    render_panel(out, panels[k], kWidth * static_cast<double>(k % columns), kHeight * static_cast<double>(k / columns));
  }
  out << "</svg>\n";
  return out.str();
}

}  // namespace cofsweep::plot
