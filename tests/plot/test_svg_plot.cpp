// The SVG renderer on its own: looks that never repeat, legends outside the plot areas and
// inside the drawing, labels cut with an ellipsis, reference lines and bands.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <utility>

#include "plot/svg_plot.h"
#include "plot/svg_reading.h"

namespace cofsweep::plot {
namespace {

namespace svg = test::svg;

TEST(SvgPlot, NoTwoOfTheFirstFortyEightStylesLookTheSame) {
  std::set<std::pair<std::string, std::string>> looks;
  for (std::size_t k = 0; k < 4 * kPaletteSize; ++k) {
    const SeriesStyle s = series_style(k);
    looks.insert({s.color, s.dash});
  }
  EXPECT_EQ(looks.size(), 4 * kPaletteSize);
  std::set<std::string> colours;
  for (std::size_t k = 0; k < kPaletteSize; ++k) colours.insert(series_style(k).color);
  EXPECT_EQ(colours.size(), kPaletteSize) << "the first kPaletteSize curves differ in colour";
  EXPECT_EQ(series_style(0).dash, "");
  EXPECT_NE(series_style(0, true).dash, "") << "a measured curve is dashed";
}

TEST(SvgPlot, LabelsAreCutWithAnEllipsisOnACharacterBoundary) {
  EXPECT_EQ(truncate_label("short", 10), "short");
  EXPECT_EQ(truncate_label("abcdefghij", 5), "abcd\xE2\x80\xA6");
  EXPECT_EQ(text_length(truncate_label("abcdefghij", 5)), 5u);
  // µ is two bytes: cut after it, not inside it.
  EXPECT_EQ(truncate_label("\xC2\xB5\xC2\xB5\xC2\xB5xyz", 3), "\xC2\xB5\xC2\xB5\xE2\x80\xA6");
}

TEST(SvgPlot, TheLegendIsBelowThePanelsInsideTheDrawingAndLongLabelsAreCut) {
  std::vector<PlotPanel> panels(3);
  const std::string long_label(400, 'x');
  for (auto& p : panels) {
    p.x_label = "x";
    p.y_label = "y";
    for (std::size_t k = 0; k < 14; ++k) {
      PlotSeries s{.label = k == 3 ? long_label : "curve " + std::to_string(k), .x = {0, 1, 2}, .y = {0, 1.0 * k, 2}};
      const SeriesStyle style = series_style(k);
      s.color = style.color;
      s.dash = style.dash;
      p.series.push_back(s);
    }
  }
  panels[1].markers.push_back({.kind = PlotMarker::Kind::HorizontalBand,
                               .value = 1,
                               .lo = 0.5,
                               .hi = 1.5,
                               .label = "band",
                               .css_class = "measured-band"});
  panels[2].markers.push_back({.kind = PlotMarker::Kind::VerticalLine,
                               .value = 1.5,
                               .label = "at",
                               .text = "mu = 1.50",
                               .css_class = "crossing"});
  const std::string out = render_svg(panels, 2);
  const svg::Box view = svg::viewport(out);
  EXPECT_EQ(svg::count_class(out, "panel"), 3u);
  EXPECT_EQ(svg::count_class(out, "series"), 42u);
  EXPECT_EQ(svg::count_class(out, "measured-band"), 1u);
  EXPECT_EQ(svg::count_class(out, "crossing"), 1u);
  EXPECT_NE(out.find(">mu = 1.50<"), std::string::npos);
  const std::vector<std::string> boxes = svg::tags_of_class(out, "legend-box");
  ASSERT_EQ(boxes.size(), 1u);
  const svg::Box legend = svg::rect(boxes.front());
  EXPECT_TRUE(legend.inside(view));
  for (const auto& area : svg::tags_of_class(out, "plot-area")) {
    EXPECT_TRUE(svg::rect(area).inside(view));
    EXPECT_FALSE(legend.overlaps(svg::rect(area))) << area;
  }
  // Each label once (the same curve in three panels), plus the band and the crossing.
  const auto texts = svg::legend_texts(out);
  EXPECT_EQ(texts.size(), 16u);
  bool cut = false;
  for (const auto& t : texts) {
    EXPECT_TRUE(t.box.inside(legend)) << t.text;
    EXPECT_LT(text_length(t.text), 200u) << t.text;
    cut = cut || t.text.find("\xE2\x80\xA6") != std::string::npos;
  }
  EXPECT_TRUE(cut) << "the long label is cut";
  EXPECT_NE(out.find("<title>" + long_label + "</title>"), std::string::npos) << "the whole label as a tooltip";
}

TEST(SvgPlot, ReferenceLinesAndBandsWidenTheAxisToShowThem) {
  PlotPanel p{.x_label = "x", .y_label = "y"};
  p.series.push_back({.label = "a", .x = {0, 1}, .y = {10, 11}});
  p.markers.push_back({.kind = PlotMarker::Kind::HorizontalLine, .value = 20, .css_class = "setpoint"});
  const std::string out = render_svg({p});
  const std::vector<double> ticks = svg::numbers_of_class(out, "y-tick");
  ASSERT_FALSE(ticks.empty());
  EXPECT_LE(ticks.front(), 10.0);
  EXPECT_GE(ticks.back(), 20.0);
  EXPECT_LE(ticks.back(), 25.0);
}

TEST(SvgPlot, TicksCoverTheRangeWithoutMuchToSpare) {
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{
           {0, 1}, {0.41, 0.86}, {-3, 1700}, {-30, 1700}, {1995, 2004}, {0, 1.5000001}}) {
    const std::vector<double> t = nice_ticks(lo, hi);
    EXPECT_GE(t.size(), 3u);
    EXPECT_LE(t.size(), 9u);
    const double step = t[1] - t[0];  // the data may pass the outer ticks by a twentieth of a step
    EXPECT_LE(t.front(), lo + 0.05 * step);
    EXPECT_GE(t.back(), hi - 0.05 * step);
    EXPECT_LE(t.back() - t.front(), 2.0 * (hi - lo)) << lo << " " << hi;
  }
}

}  // namespace
}  // namespace cofsweep::plot
