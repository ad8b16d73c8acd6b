// Reading back what plot::render_svg writes, for the tests: the elements by class, their
// attributes, the panels, the legend and the boxes the renderer lays out.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace cofsweep::test::svg {

// The value of attribute `name` in the start tag `tag` ("" when absent). No std::regex:
// GCC 12 warns inside <regex> under the sanitizers, and warnings are errors.
inline std::string attribute(const std::string& tag, const std::string& name) {
  for (const char space : {' ', '\n', '\t'}) {
    const std::string needle = std::string(1, space) + name + "='";
    const std::size_t at = tag.find(needle);
    if (at == std::string::npos) continue;
    const std::size_t begin = at + needle.size(), end = tag.find('\'', begin);
    return tag.substr(begin, end - begin);
  }
  return {};
}
inline double number_attribute(const std::string& tag, const std::string& name) {
  const std::string v = attribute(tag, name);
  return v.empty() ? std::nan("") : std::stod(v);
}

// Start tags (the text from '<' to the first '>') of the elements whose class is `cls`.
inline std::vector<std::string> tags_of_class(const std::string& text, const std::string& cls) {
  std::vector<std::string> out;
  const std::string needle = "class='" + cls + "'";
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) {
    const std::size_t begin = text.rfind('<', at), end = text.find('>', at);
    out.push_back(text.substr(begin, end - begin + 1));
  }
  return out;
}
inline std::size_t count_class(const std::string& text, const std::string& cls) {
  return tags_of_class(text, cls).size();
}

// The text of the elements <text class='cls'>...</text>.
inline std::vector<std::string> texts_of_class(const std::string& text, const std::string& cls) {
  std::vector<std::string> out;
  const std::string needle = "class='" + cls + "'";
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) {
    const std::size_t begin = text.find('>', at) + 1, end = text.find('<', begin);
    out.push_back(text.substr(begin, end - begin));
  }
  return out;
}
inline std::vector<double> numbers_of_class(const std::string& text, const std::string& cls) {
  std::vector<double> out;
  for (const auto& t : texts_of_class(text, cls)) out.push_back(std::stod(t));
  return out;
}

// The panels' texts, in order (each from its <g class='panel'> to the next).
inline std::vector<std::string> panels(const std::string& svg) {
  std::vector<std::string> out;
  const std::string needle = "<g class='panel'>";
  for (std::size_t at = svg.find(needle); at != std::string::npos;) {
    const std::size_t next = svg.find(needle, at + 1);
    const std::size_t end = next == std::string::npos ? svg.find("<g class='legend'>") : next;
    out.push_back(svg.substr(at, end - at));
    at = next;
  }
  return out;
}

struct Box {
  double x = 0, y = 0, width = 0, height = 0;
  [[nodiscard]] bool inside(const Box& outer) const {
    return x >= outer.x && y >= outer.y && x + width <= outer.x + outer.width && y + height <= outer.y + outer.height;
  }
  [[nodiscard]] bool overlaps(const Box& o) const {
    return x < o.x + o.width && o.x < x + width && y < o.y + o.height && o.y < y + height;
  }
};
inline Box rect(const std::string& tag) {
  return {number_attribute(tag, "x"), number_attribute(tag, "y"), number_attribute(tag, "width"),
          number_attribute(tag, "height")};
}
// The whole drawing (the <svg>'s width and height).
inline Box viewport(const std::string& svg) {
  const std::string tag = svg.substr(0, svg.find('>') + 1);
  return {0, 0, number_attribute(tag, "width"), number_attribute(tag, "height")};
}

// The legend entries' texts (without a <title>) and boxes as the renderer reckons them.
struct LegendText {
  std::string text;
  Box box;
};
inline std::vector<LegendText> legend_texts(const std::string& svg) {
  std::vector<LegendText> out;
  const std::size_t legend = svg.find("<g class='legend'>");
  if (legend == std::string::npos) return out;
  for (std::size_t at = svg.find("<g class='legend-entry'", legend); at != std::string::npos;
       at = svg.find("<g class='legend-entry'", at + 1)) {
    const std::size_t t = svg.find("<text", at), close = svg.find('>', t);
    const std::string tag = svg.substr(t, close - t + 1);
    const std::size_t end = svg.find('<', close + 1);
    out.push_back(
        {svg.substr(close + 1, end - close - 1),
         {number_attribute(tag, "x"), number_attribute(tag, "y") - 11, number_attribute(tag, "data-width"), 14}});
  }
  return out;
}

}  // namespace cofsweep::test::svg
