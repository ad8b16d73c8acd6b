#include "measured/rheocompass.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>

#include "common/input_error.h"

namespace cofsweep::measured {
namespace {

constexpr std::size_t kMaxShownChars = 60;

std::string shown(std::string_view s) {
  return s.size() <= kMaxShownChars ? std::string(s) : std::string(s.substr(0, kMaxShownChars)) + "...";
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t newline = text.find('\n', pos);
    const std::size_t stop = newline == std::string_view::npos ? text.size() : newline;
    std::string_view line = text.substr(pos, stop - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    pos = stop + 1;
  }
  return lines;
}

std::vector<std::string_view> split_tabs(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t tab = line.find('\t', pos);
    cells.push_back(trim(line.substr(pos, tab == std::string_view::npos ? std::string_view::npos : tab - pos)));
    if (tab == std::string_view::npos) return cells;
    pos = tab + 1;
  }
}

// A number as RheoCompass writes it: decimal point, or the decimal comma of a German or
// French installation (a tab-separated file has no other use for a comma).
std::optional<double> parse_number(std::string_view s) {
  if (s.empty()) return std::nullopt;
  std::string text(s);
  if (text.find('.') == std::string::npos && std::count(text.begin(), text.end(), ',') == 1) {
    text[text.find(',')] = '.';
  }
  std::string_view v = text;
  if (v.size() > 1 && v[0] == '+') v.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), value);
  if (ec != std::errc() || end != v.data() + v.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::optional<long> parse_integer(std::string_view s) {
  long value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return value;
}

std::string file_name(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// --- decoding ---------------------------------------------------------------------------

void append_utf8(std::string& out, std::uint32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

std::string decode_utf16(const std::string& path, std::string_view bytes, bool big_endian) {
  if (bytes.size() % 2 != 0) throw InputError(path, 0, "UTF-16 text with an odd number of bytes (cut short?)");
  std::string out;
  out.reserve(bytes.size() / 2);
  long line = 1;
  auto unit = [&](std::size_t i) {
    const auto hi = static_cast<unsigned char>(bytes[big_endian ? i : i + 1]);
    const auto lo = static_cast<unsigned char>(bytes[big_endian ? i + 1 : i]);
    return static_cast<std::uint32_t>(hi << 8 | lo);
  };
  for (std::size_t i = 0; i < bytes.size(); i += 2) {
    std::uint32_t c = unit(i);
    if (c >= 0xD800 && c <= 0xDBFF && i + 2 < bytes.size() && unit(i + 2) >= 0xDC00 && unit(i + 2) <= 0xDFFF) {
      c = 0x10000 + ((c - 0xD800) << 10) + (unit(i + 2) - 0xDC00);
      i += 2;
    } else if (c >= 0xD800 && c <= 0xDFFF) {
      throw InputError(path, line, "invalid UTF-16 text (an unpaired surrogate)");
    }
    if (c == '\n') ++line;
    append_utf8(out, c);
  }
  return out;
}

bool is_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const std::size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    if (n == 0 || i + n > s.size()) return false;
    for (std::size_t k = 1; k < n; ++k) {
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return false;
    }
    i += n;
  }
  return true;
}

// --- the interval export ------------------------------------------------------------

enum class Quantity { Point, NormalStress, PreshearNormalStress, ShearStress, Gap, Time, IntervalTime };

struct Column {
  Quantity quantity;
  std::size_t cell = 0;
  std::string heading;  // as written, for messages
  std::string unit;     // without brackets
  double scale = 1.0;   // to SI
};

std::optional<Quantity> quantity_of(const std::string& name) {
  static const std::map<std::string, Quantity> kNames = {
      {"point no.", Quantity::Point},
      {"normal stress", Quantity::NormalStress},
      {"preshear normal stress", Quantity::PreshearNormalStress},
      {"shear stress", Quantity::ShearStress},
      {"gap", Quantity::Gap},
      {"time", Quantity::Time},
      {"interval time", Quantity::IntervalTime},
  };
  const auto it = kNames.find(name);
  return it == kNames.end() ? std::nullopt : std::optional(it->second);
}

std::optional<double> unit_scale(Quantity q, const std::string& unit) {
  static const std::map<std::string, double> kStress = {{"Pa", 1.0}, {"hPa", 1e2}, {"kPa", 1e3}, {"MPa", 1e6}};
  static const std::map<std::string, double> kLength = {{"m", 1.0},          {"cm", 1e-2},        {"mm", 1e-3},
                                                        {"\xC2\xB5m", 1e-6}, {"\xCE\xBCm", 1e-6}, {"um", 1e-6}};
  static const std::map<std::string, double> kTime = {{"s", 1.0}, {"ms", 1e-3}, {"min", 60.0}, {"h", 3600.0}};
  const std::map<std::string, double>* table = nullptr;
  switch (q) {
    case Quantity::Point:
      if (unit.empty() || unit == "1") return 1.0;
      return std::nullopt;
    case Quantity::NormalStress:
    case Quantity::PreshearNormalStress:
    case Quantity::ShearStress:
      table = &kStress;
      break;
    case Quantity::Gap:
      table = &kLength;
      break;
    case Quantity::Time:
    case Quantity::IntervalTime:
      table = &kTime;
      break;
  }
  const auto it = table->find(unit);
  return it == table->end() ? std::nullopt : std::optional(it->second);
}

// "[Pa]" -> "Pa"; not a unit cell: nullopt.
std::optional<std::string> bracketed(std::string_view cell) {
  if (cell.size() < 2 || cell.front() != '[' || cell.back() != ']') return std::nullopt;
  return std::string(trim(cell.substr(1, cell.size() - 2)));
}

// A column heading "Shear stress [Pa]" -> ("Shear stress", "Pa"); without a bracketed
// unit at its end, (the heading, "").
std::pair<std::string_view, std::string> name_and_unit(std::string_view heading) {
  if (const std::size_t open = heading.rfind('['); open != std::string_view::npos && heading.back() == ']') {
    return {trim(heading.substr(0, open)), *bracketed(heading.substr(open))};
  }
  return {heading, ""};
}

bool all_empty(const std::vector<std::string_view>& cells) {
  return std::all_of(cells.begin(), cells.end(), [](std::string_view c) { return c.empty(); });
}

class ExportParser {
 public:
  ExportParser(const std::string& path, std::string_view text) : path_(path), lines_(split_lines(text)) {}

  std::vector<IntervalExport> parse() {
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      const long line = static_cast<long>(i) + 1;
      const std::vector<std::string_view> cells = split_tabs(lines_[i]);
      if (all_empty(cells)) {
        // A blank line ends a block's rows; between the heading and the units it is padding.
        if (rows_ > 0) in_data_ = false;
        continue;
      }
      const std::string_view first = cells[0];
      if (result_block_ && first != "Test:" && first != "Result:") {
        result_line(cells, line);
        continue;
      }
      if (first.empty()) {
        row(cells, line);
        continue;
      }
      in_data_ = false;
      if (first == "Interval and data points:") {
        start_interval(cells, line);
      } else if (first == "Interval data:") {
        header(cells, line);
      } else if (first.back() == ':') {
        header_value(first, cells, line);
      } else {
        fail(line, "not understood: '" + shown(trim(lines_[i])) +
                       "' (expected 'Key:' lines and tab-separated interval blocks)");
      }
    }
    finish_interval();
    finish_result_table();
    if (tests_.empty()) fail(1, "no 'Interval and data points:' block");
    for (const IntervalExport& t : tests_) {
      if (t.intervals.empty()) {
        fail(t.line > 0 ? t.line : 1,
             "no 'Interval and data points:' block" + (t.test.empty() ? std::string() : " in test '" + t.test + "'"));
      }
    }
    return std::move(tests_);
  }

 private:
  [[noreturn]] void fail(long line, const std::string& what) const { throw InputError(path_, line, what); }

  // The test being read; the file's first one is made when its first line comes.
  IntervalExport& current_test() {
    if (tests_.empty()) new_test(1);
    return tests_.back();
  }

  void new_test(long line) {
    IntervalExport t;
    t.path = path_;
    t.project = project_;
    t.line = line;
    tests_.push_back(std::move(t));
    seen_intervals_.clear();
  }

  // The instrument's own evaluations of the measurements ("Yield locus function",
  // "Flowability"), which follow the tests' measurements.
  static bool is_instrument_result(const std::string& name) {
    const std::string n = lower(name);
    return n.find("yield locus") != std::string::npos || n.find("flowability") != std::string::npos;
  }

  void header_value(std::string_view key, const std::vector<std::string_view>& cells, long line) {
    const std::string value = cells.size() > 1 ? std::string(cells[1]) : std::string();
    if (key == "Project:") {
      project_ = value;
      for (IntervalExport& t : tests_) {
        if (t.project.empty()) t.project = value;
      }
    } else if (key == "Test:") {
      finish_interval();
      finish_result_table();
      result_block_ = false;
      result_target_.reset();
      // A test named again after its measurement: the instrument's results that follow are its.
      for (std::size_t k = 0; k < tests_.size(); ++k) {
        if (!value.empty() && tests_[k].test == value && !tests_[k].intervals.empty()) {
          result_target_ = k;
          return;
        }
      }
      // A `Test:` line before any interval names the test being read (whatever came before it).
      if (tests_.empty() || !tests_.back().intervals.empty()) new_test(line);
      tests_.back().test = value;
      tests_.back().line = line;
    } else if (key == "Result:") {
      finish_interval();
      finish_result_table();
      if (is_instrument_result(value)) {
        if (tests_.empty() || (tests_.back().intervals.empty() && !result_target_)) {
          fail(line, "the instrument's result '" + shown(value) + "' before any measured interval");
        }
        result_block_ = true;
        result_is_locus_ = lower(value).find("yield locus") != std::string::npos;
        IntervalExport& target = tests_[result_target_.value_or(tests_.size() - 1)];
        target.instrument_results.push_back(value);
        return;
      }
      if (result_block_ || result_target_) {
        fail(line,
             "a measurement result '" + shown(value) + "' after the instrument's results without its own 'Test:' line");
      }
      IntervalExport& t = current_test();
      if (!t.result.empty() || !t.intervals.empty()) {
        fail(line, "a second 'Result:' in one test" + (t.test.empty() ? std::string() : " ('" + t.test + "')") +
                       "; each test holds one measurement, the next one starts with its 'Test:' line");
      }
      t.result = value;
    }  // other "Key:" lines (instrument, date, temperature, ...) say nothing about the stresses
  }

  // --- the instrument's result blocks: their tables of yield points are kept, the rest read past.
  void result_line(const std::vector<std::string_view>& cells, long line) {
    const std::string_view first = cells[0];
    if (first == "Interval and data points:") {
      finish_result_table();
      result_table_ = std::vector<StressPoint>{};
      result_sigma_.reset();
      result_tau_.reset();
      result_units_ = false;
      return;
    }
    if (!result_table_ || !result_is_locus_) return;  // a Flowability block, or text between tables
    if (first == "Interval data:") {
      for (std::size_t c = 1; c < cells.size(); ++c) {
        const auto [name, unit] = name_and_unit(cells[c]);
        const std::string n = lower(name);
        if (n.find("preshear") != std::string::npos) continue;
        if (n.find("normal stress") != std::string::npos && !result_sigma_)
          result_sigma_ = Column{Quantity::NormalStress, c, std::string(name), unit, 1.0};
        else if (n.find("shear stress") != std::string::npos && !result_tau_)
          result_tau_ = Column{Quantity::ShearStress, c, std::string(name), unit, 1.0};
      }
      result_heading_line_ = line;
      return;
    }
    if (!first.empty() || !result_sigma_ || !result_tau_) return;
    const bool unit_line = std::all_of(cells.begin(), cells.end(),
                                       [](std::string_view c) { return c.empty() || bracketed(c).has_value(); });
    if (unit_line) {
      for (Column* c : {&*result_sigma_, &*result_tau_}) {
        if (c->cell < cells.size() && !cells[c->cell].empty()) c->unit = *bracketed(cells[c->cell]);
      }
      return;
    }
    if (!result_units_) {
      for (Column* c : {&*result_sigma_, &*result_tau_}) {
        const std::optional<double> scale = unit_scale(c->quantity, c->unit);
        if (!scale)
          fail(result_heading_line_,
               "the instrument's yield locus: column '" + c->heading + "': unknown unit '" + shown(c->unit) + "'");
        c->scale = *scale;
      }
      result_units_ = true;
    }
    double v[2] = {0, 0};
    int k = 0;
    for (const Column* c : {&*result_sigma_, &*result_tau_}) {
      const std::string_view cell = c->cell < cells.size() ? cells[c->cell] : std::string_view();
      if (is_undefined_instrument_value(cell)) return;  // a point the instrument did not evaluate
      const std::optional<double> value = parse_number(cell);
      if (!value)
        fail(line, "the instrument's yield locus: column '" + c->heading + "': '" + shown(cell) + "' is not a number");
      v[k++] = *value * c->scale;
    }
    result_table_->push_back({v[0], v[1]});
  }

  void finish_result_table() {
    if (!result_table_) return;
    if (!result_table_->empty() && !tests_.empty()) {
      tests_[result_target_.value_or(tests_.size() - 1)].instrument_points.push_back(std::move(*result_table_));
    }
    result_table_.reset();
  }

  void start_interval(const std::vector<std::string_view>& cells, long line) {
    finish_interval();
    if (result_target_) {
      fail(line, "measured intervals after 'Test:\t" + shown(tests_[*result_target_].test) +
                     "', a test measured before (a new measurement starts with a new test name)");
    }
    current_test();
    const std::optional<long> number = cells.size() > 1 ? parse_integer(cells[1]) : std::nullopt;
    if (!number || *number < 0) {
      fail(line, "'Interval and data points:' must be followed by the interval number, got '" +
                     shown(cells.size() > 1 ? cells[1] : "") + "'");
    }
    if (!seen_intervals_.insert(*number).second) fail(line, "interval " + std::to_string(*number) + " appears twice");
    announced_points_ = -1;
    if (cells.size() > 2 && !cells[2].empty()) {
      const std::optional<long> count = parse_integer(cells[2]);
      if (!count || *count < 0) fail(line, "the number of data points '" + shown(cells[2]) + "' is not an integer");
      announced_points_ = *count;
    }
    current_ = ExportInterval{};
    current_->number = *number;
    current_->line = line;
    columns_.clear();
    rows_ = 0;
  }

  void finish_interval() {
    if (!current_) return;
    if (announced_points_ >= 0 && rows_ != announced_points_) {
      fail(current_->line, "interval " + std::to_string(current_->number) + " announces " +
                               std::to_string(announced_points_) + " data points but has " + std::to_string(rows_) +
                               " (file cut short?)");
    }
    current_test().intervals.push_back(std::move(*current_));
    current_.reset();
  }

  void header(const std::vector<std::string_view>& cells, long line) {
    if (!current_) fail(line, "'Interval data:' before any 'Interval and data points:' line");
    if (!columns_.empty())
      fail(line, "a second 'Interval data:' heading in interval " + std::to_string(current_->number));
    for (std::size_t c = 1; c < cells.size(); ++c) {
      const auto [name, unit] = name_and_unit(cells[c]);
      const std::optional<Quantity> q = quantity_of(lower(name));
      if (!q) continue;  // a column that does not bear on the yield locus (torque, status, ...)
      for (const Column& other : columns_) {
        if (other.quantity == *q) fail(line, "column '" + std::string(name) + "' appears twice");
      }
      columns_.push_back({*q, c, std::string(name), unit, 1.0});
    }
    auto has = [this](Quantity q) {
      return std::any_of(columns_.begin(), columns_.end(), [q](const Column& c) { return c.quantity == q; });
    };
    if (!has(Quantity::ShearStress)) fail(line, "interval heading without a 'Shear Stress' column");
    if (!has(Quantity::NormalStress) && !has(Quantity::PreshearNormalStress)) {
      fail(line, "interval heading without a 'Normal Stress' (or 'Preshear Normal Stress') column");
    }
    header_line_ = line;
    units_checked_ = false;
    in_data_ = true;
  }

  // The units come on their own line under the heading (or in the heading as "Gap [mm]").
  void check_units() {
    for (Column& c : columns_) {
      if (c.unit.empty() && c.quantity != Quantity::Point) {
        fail(header_line_, "column '" + c.heading + "' has no unit (neither '" + c.heading +
                               " [unit]' nor a unit line under the heading)");
      }
      const std::optional<double> scale = unit_scale(c.quantity, c.unit);
      if (!scale)
        fail(units_line_ > 0 ? units_line_ : header_line_,
             "column '" + c.heading + "': unknown unit '" + shown(c.unit) + "'");
      c.scale = *scale;
    }
    units_checked_ = true;
  }

  void row(const std::vector<std::string_view>& cells, long line) {
    if (!current_ || columns_.empty() || !in_data_) {
      fail(line, "data outside an interval block (no 'Interval data:' heading above it)");
    }
    const bool unit_line = std::all_of(cells.begin(), cells.end(),
                                       [](std::string_view c) { return c.empty() || bracketed(c).has_value(); });
    if (unit_line) {
      if (units_checked_) fail(line, "a unit line among the data rows");
      for (Column& c : columns_) {
        if (c.cell < cells.size() && !cells[c.cell].empty()) c.unit = *bracketed(cells[c.cell]);
      }
      units_line_ = line;
      return;
    }
    if (!units_checked_) check_units();
    ++rows_;
    ExportSample s;
    s.line = line;
    double normal = std::numeric_limits<double>::quiet_NaN(), preshear_normal = normal;
    long undefined = 0;  // NaN, infinite or '-' cells of this row: the instrument has no value there
    for (const Column& c : columns_) {
      const std::string_view cell = c.cell < cells.size() ? cells[c.cell] : std::string_view();
      if (cell.empty()) continue;  // not recorded at this point
      if (c.quantity != Quantity::Point && is_undefined_instrument_value(cell)) {
        ++undefined;  // read as an empty cell, and counted
        continue;
      }
      if (c.quantity == Quantity::Point) {
        if (!point(cell, s.point, line)) {
          ++current_->invalid_rows;
          return;
        }
        continue;
      }
      const std::optional<double> value = parse_number(cell);
      if (!value) fail(line, "column '" + c.heading + "': '" + shown(cell) + "' is not a number");
      const double si = *value * c.scale;
      switch (c.quantity) {
        case Quantity::NormalStress:
          normal = si;
          break;
        case Quantity::PreshearNormalStress:
          preshear_normal = si;
          break;
        case Quantity::ShearStress:
          s.shear_stress_pa = si;
          break;
        case Quantity::Gap:
          s.gap_m = si;
          break;
        case Quantity::Time:
          s.time_s = si;
          break;
        case Quantity::IntervalTime:
          if (!has_time()) s.time_s = si;
          break;
        case Quantity::Point:
          break;
      }
    }
    // Preshear points may carry their normal stress in the preshear column only.
    s.normal_stress_pa = std::isfinite(normal) ? normal : preshear_normal;
    if (!std::isfinite(s.normal_stress_pa) || !std::isfinite(s.shear_stress_pa)) {
      ++(undefined > 0 ? current_->rows_undefined : current_->rows_without_stress);
      return;
    }
    current_->undefined_cells += undefined;
    current_->samples.push_back(s);
  }

  // "12", or "12 (invalid)" for a point the instrument rejected (false: leave it out).
  bool point(std::string_view cell, long& point, long line) const {
    std::string_view number = cell, note;
    if (const std::size_t open = cell.find('('); open != std::string_view::npos && cell.back() == ')') {
      number = trim(cell.substr(0, open));
      note = trim(cell.substr(open + 1, cell.size() - open - 2));
    }
    const std::optional<long> value = parse_integer(number);
    if (!value || *value < 0) fail(line, "column 'Point No.': '" + shown(cell) + "' is not a point number");
    if (!note.empty()) {
      if (lower(note) != "invalid") fail(line, "column 'Point No.': unknown mark '(" + shown(note) + ")'");
      return false;
    }
    point = *value;
    return true;
  }

  [[nodiscard]] bool has_time() const {
    return std::any_of(columns_.begin(), columns_.end(), [](const Column& c) { return c.quantity == Quantity::Time; });
  }

  const std::string& path_;
  std::vector<std::string_view> lines_;
  std::vector<IntervalExport> tests_;
  std::string project_;
  bool result_block_ = false, result_is_locus_ = false, result_units_ = false;
  std::optional<std::size_t> result_target_;  // the test the instrument's results belong to (default: the last)
  std::optional<std::vector<StressPoint>> result_table_;
  std::optional<Column> result_sigma_, result_tau_;
  long result_heading_line_ = 0;
  std::optional<ExportInterval> current_;
  std::set<long> seen_intervals_;
  std::vector<Column> columns_;
  long announced_points_ = -1, rows_ = 0, header_line_ = 0, units_line_ = 0;
  bool units_checked_ = false, in_data_ = false;
};

// --- the analysis text --------------------------------------------------------------

struct Value {
  double number = 0.0;
  std::string unit;
  bool infinite = false;   // "infinite"
  bool undefined = false;  // NaN, infinite, '-' or nothing: the instrument gives none
  std::string text;        // the number as written
};

class ReportParser {
 public:
  ReportParser(const std::string& path, std::string_view text) : path_(path), lines_(split_lines(text)) {
    report_.path = path;
  }

  YieldLocusReport parse() {
    bool titled = false;
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      const long line = static_cast<long>(i) + 1;
      const std::string_view raw = lines_[i];
      const std::string_view t = trim(raw);
      if (t.empty()) continue;
      if (!titled) {
        if (t == "Yield locus function")
          titled = true;
        else if (t.find(':') == std::string_view::npos)
          fail(line, "expected the heading 'Yield locus function', got '" + shown(t) + "'");
        continue;  // "Created by step no.: 1" and the like come before the heading
      }
      if (t.find_first_not_of('-') == std::string_view::npos) continue;  // the heading's underline
      const std::size_t indent = raw.find_first_not_of(' ');
      if (indent >= kContinuationIndent) {
        continuation(t, line);
        continue;
      }
      last_key_ = Key::None;
      if (t == "PARAMETERS:") {
        section_ = Section::Parameters;
      } else if (t == "ANALYSIS RESULTS:") {
        section_ = Section::Results;
      } else if (t == "Preshear" || t.starts_with("Preshear level ")) {
        start_level(t, line);
      } else if (t == "Shear-to-failure points") {
        if (section_ != Section::Level) fail(line, "'Shear-to-failure points' outside a preshear level");
      } else {
        key_value(t, line);
      }
    }
    if (!titled) fail(1, "no heading 'Yield locus function': not a RheoCompass yield locus analysis");
    finish_level();
    if (report_.levels.empty())
      fail(static_cast<long>(lines_.size()), "no preshear level ('Preshear' heading) in the analysis");
    return std::move(report_);
  }

 private:
  static constexpr std::size_t kContinuationIndent = 20;  // wrapped values line up at column 46
  enum class Section { Header, Parameters, Results, Level };
  enum class Key { None, Project, InputData, PreshearList, ShearList, Other };

  [[noreturn]] void fail(long line, const std::string& what) const { throw InputError(path_, line, what); }

  void continuation(std::string_view t, long line) {
    switch (last_key_) {
      case Key::Project:
        report_.project += " " + std::string(t);
        break;
      case Key::InputData:
        report_.input_data += " " + std::string(t);
        break;
      case Key::PreshearList:
        list(t, report_.preshear_intervals, line);
        break;
      case Key::ShearList:
        list(t, report_.shear_intervals, line);
        break;
      case Key::Other:
        break;  // a wrapped parameter text
      case Key::None:
        fail(line, "not understood: '" + shown(t) + "'");
    }
  }

  void list(std::string_view text, std::vector<long>& out, long line) const {
    std::size_t pos = 0;
    while (pos <= text.size()) {
      const std::size_t semicolon = text.find(';', pos);
      const std::string_view item =
          trim(text.substr(pos, semicolon == std::string_view::npos ? std::string_view::npos : semicolon - pos));
      if (!item.empty()) {
        const std::optional<long> n = parse_integer(item);
        if (!n || *n < 0) fail(line, "interval list: '" + shown(item) + "' is not an interval number");
        out.push_back(*n);
      }
      if (semicolon == std::string_view::npos) break;
      pos = semicolon + 1;
    }
  }

  void start_level(std::string_view t, long line) {
    finish_level();
    const long expected = static_cast<long>(report_.levels.size()) + 1;
    if (t != "Preshear") {
      const std::optional<long> n = parse_integer(trim(t.substr(std::string_view("Preshear level ").size())));
      if (!n || *n != expected)
        fail(line, "expected 'Preshear level " + std::to_string(expected) + "', got '" + shown(t) + "'");
    } else if (expected != 1) {
      fail(line, "a second level headed 'Preshear' (levels are numbered when there are several)");
    }
    level_ = ReportLevel{};
    level_->line = line;
    section_ = Section::Level;
    have_sigma_pre_ = have_tau_pre_ = false;
    pending_sigma_.reset();
  }

  void finish_level() {
    if (!level_) return;
    if (!have_sigma_pre_ || !have_tau_pre_)
      fail(level_->line, "preshear level without its preshear normal stress and preshear stress");
    if (pending_sigma_) fail(pending_line_, "shear-to-failure normal stress without its yield shear stress");
    report_.levels.push_back(std::move(*level_));
    level_.reset();
  }

  Value value(std::string_view text, long line, std::string_view key) const {
    Value v;
    std::size_t end = 0;
    while (end < text.size() && text[end] != ' ' && text[end] != '\t') ++end;
    std::string_view number = text.substr(0, end);
    v.unit = std::string(trim(text.substr(end)));
    static constexpr std::string_view kDegree = "\xC2\xB0";
    if (number.ends_with(kDegree)) {
      number.remove_suffix(kDegree.size());
      v.unit = "deg";
    }
    if (is_undefined_instrument_value(number)) {
      v.infinite = lower(number).find("inf") != std::string::npos;
      v.undefined = true;
      return v;
    }
    const std::optional<double> n = parse_number(number);
    if (!n) fail(line, "'" + std::string(key) + "': '" + shown(text) + "' is not a number");
    v.number = *n;
    v.text = std::string(number);
    return v;
  }

  // A stress in Pa; nullopt where the instrument gives none.
  std::optional<double> stress(std::string_view text, long line, std::string_view key) const {
    const Value v = value(text, line, key);
    if (v.undefined && (v.unit.empty() || v.unit == "Pa" || v.unit == "kPa")) return std::nullopt;
    if (v.unit == "Pa" && !v.undefined) return v.number;
    if (v.unit == "kPa" && !v.undefined) return v.number * 1e3;
    fail(line, "'" + std::string(key) + "': unknown stress unit '" + shown(v.unit) + "'");
  }

  // A stress the level cannot do without (its preshear point).
  double measured_stress(std::string_view text, long line, std::string_view key) const {
    const std::optional<double> v = stress(text, line, key);
    if (!v)
      fail(line,
           "'" + std::string(key) + "': the instrument gives no value ('" + shown(text) + "'), and a level needs it");
    return *v;
  }

  std::optional<double> angle(std::string_view text, long line, std::string_view key) const {
    const Value v = value(text, line, key);
    if (v.undefined && (v.unit.empty() || v.unit == "deg")) return std::nullopt;
    if (v.undefined || v.unit != "deg")
      fail(line, "'" + std::string(key) + "': '" + shown(text) + "' is not an angle in degrees");
    return v.number;
  }

  // A value in SI from the units of `table` (unit -> power of ten), scaled in its decimal text
  // so that 12.77 mm is the double nearest 0.01277 m; nullopt where the instrument gives none.
  std::optional<double> scaled(std::string_view text, long line, std::string_view key,
                               const std::map<std::string, int>& table, const char* what) const {
    const Value v = value(text, line, key);
    const auto it = table.find(v.unit);
    if (v.undefined && (v.unit.empty() || it != table.end())) return std::nullopt;
    if (it == table.end() || v.undefined)
      fail(line, "'" + std::string(key) + "': unknown " + what + " unit '" + shown(v.unit) + "'");
    const std::string_view number = v.text;
    const bool has_exponent = number.find_first_of("eE") != std::string_view::npos;
    const std::optional<double> si =
        has_exponent ? std::nullopt : parse_number(v.text + "e" + std::to_string(it->second));
    return si.value_or(v.number * std::pow(10.0, it->second));
  }

  // An optional result: its value, or the instrument's "none" remembered under `metadata_key`.
  void result(std::optional<double>& field, std::optional<double> v, const char* metadata_key) {
    field = v;
    if (!v) level_->given_none.insert(metadata_key);
  }

  void key_value(std::string_view t, long line) {
    const std::size_t colon = t.find(':');
    if (colon == std::string_view::npos) fail(line, "not understood: '" + shown(t) + "'");
    const std::string_view key = trim(t.substr(0, colon));
    const std::string_view text = trim(t.substr(colon + 1));
    last_key_ = Key::Other;
    if (section_ != Section::Level) {
      if (key == "Project") {
        report_.project = std::string(text);
        last_key_ = Key::Project;
      } else if (key == "Input data") {
        report_.input_data = std::string(text);
        last_key_ = Key::InputData;
      } else if (key == "Found preshear interval nos.") {
        report_.preshear_list_line = line;
        list(text, report_.preshear_intervals, line);
        last_key_ = Key::PreshearList;
      } else if (key == "Found shear-to-failure interval nos.") {
        report_.shear_list_line = line;
        list(text, report_.shear_intervals, line);
        last_key_ = Key::ShearList;
      }  // other header and parameter lines (result data, regression type, counts) are not data
      return;
    }
    ReportLevel& l = *level_;
    auto is = [key](std::string_view prefix) { return key.starts_with(prefix); };
    static const std::map<std::string, int> kDensity = {{"kg/m\xC2\xB3", 0}, {"kg/m3", 0}, {"g/cm\xC2\xB3", 3},
                                                        {"g/cm3", 3},        {"g/ml", 3},  {"g/l", 0}};
    static const std::map<std::string, int> kLength = {{"m", 0},          {"cm", -2},        {"mm", -3},
                                                       {"\xC2\xB5m", -6}, {"\xCE\xBCm", -6}, {"um", -6}};
    if (is("Preshear normal stress")) {
      l.preshear.sigma_pa = measured_stress(text, line, key);
      have_sigma_pre_ = true;
    } else if (is("Preshear stress")) {
      l.preshear.tau_pa = measured_stress(text, line, key);
      have_tau_pre_ = true;
    } else if (is("Shear-to-failure normal stress")) {
      if (pending_sigma_) fail(line, "shear-to-failure normal stress twice without a yield shear stress between");
      pending_sigma_ = stress(text, line, key).value_or(std::numeric_limits<double>::quiet_NaN());
      pending_line_ = line;
    } else if (is("Yield shear stress")) {
      if (!pending_sigma_) fail(line, "yield shear stress without a shear-to-failure normal stress before it");
      const std::optional<double> tau = stress(text, line, key);
      // A point the instrument has no stress for is left out and counted.
      if (tau && std::isfinite(*pending_sigma_))
        l.points.push_back({*pending_sigma_, *tau});
      else
        ++l.points_undefined;
      pending_sigma_.reset();
    } else if (is("Cohesion")) {
      result(l.cohesion_pa, stress(text, line, key), "c_pa");
    } else if (is("Tensile strength")) {
      result(l.tensile_strength_pa, stress(text, line, key), "sigma_t_pa");
    } else if (is("Unconfined yield strength")) {
      result(l.sigma_c_pa, stress(text, line, key), "sigma_c_pa");
    } else if (is("Major principle stress") || is("Major principal stress")) {
      result(l.sigma_1_pa, stress(text, line, key), "sigma_1_pa");
    } else if (is("Coefficient of flowability")) {
      const Value v = value(text, line, key);  // "2.3     cohesive", "infinite     free-flowing", "NaN"
      if (v.infinite)
        l.ff_c_infinite = true;
      else if (v.undefined)
        l.given_none.insert("ff_c");
      else
        l.ff_c = v.number;
    } else if (is("Angle of internal friction")) {
      result(l.phi_sf_deg, angle(text, line, key), "phi_sf_deg");
    } else if (is("Effective angle of internal friction")) {
      result(l.phi_e_deg, angle(text, line, key), "phi_e_deg");
    } else if (is("Slope angle of linearized yield locus")) {
      result(l.phi_lin_deg, angle(text, line, key), "phi_lin_deg");
    } else if (is("Sample height")) {
      result(l.sample_height_m, scaled(text, line, key, kLength, "length"), "sample_height_m");
    } else if (is("Bulk solid density")) {
      result(l.bulk_density_kg_m3, scaled(text, line, key, kDensity, "density"), "rho_b_kg_m3");
    } else {
      fail(line, "not understood in a preshear level: '" + shown(key) + "'");
    }
  }

  const std::string& path_;
  std::vector<std::string_view> lines_;
  YieldLocusReport report_;
  Section section_ = Section::Header;
  Key last_key_ = Key::None;
  std::optional<ReportLevel> level_;
  bool have_sigma_pre_ = false, have_tau_pre_ = false;
  std::optional<double> pending_sigma_;
  long pending_line_ = 0;
};

// --- import -------------------------------------------------------------------------

// A shearing interval's largest shear stress is at least this fraction of its normal
// stress; consolidation and relaxation intervals (shear stress about 0) are below it.
constexpr double kShearingRatio = 0.05;
// Normal stresses within this fraction are one level; a preshear is at least this much
// above the shear-to-failure stress that follows it.
constexpr double kLevelTolerance = 0.10;

std::vector<StressPoint> stresses(const ExportInterval& interval) {
  std::vector<StressPoint> out;
  out.reserve(interval.samples.size());
  for (const ExportSample& s : interval.samples) out.push_back({s.normal_stress_pa, s.shear_stress_pa});
  return out;
}

double steady_sigma(const ExportInterval& interval) { return steady_preshear_point(stresses(interval)).sigma_pa; }

struct PlannedRun {
  const ExportInterval* interval = nullptr;
  std::string phase;
};

struct PlannedLevel {
  std::vector<PlannedRun> runs;
  const ReportLevel* reported = nullptr;
};

struct Plan {
  std::vector<PlannedLevel> levels;
  std::string phase_source;
  std::vector<long> left_out;  // intervals that are neither preshear nor shear to failure
};

std::string join(const std::vector<long>& numbers) {
  std::string s;
  for (const long n : numbers) s += (s.empty() ? "" : ", ") + std::to_string(n);
  return s;
}

// Shear-to-failure intervals go to the level of the preshear interval before them.
void attach_shear_runs(Plan& plan, const std::vector<std::pair<long, std::size_t>>& preshear_level,
                       const std::vector<const ExportInterval*>& shear, const std::string& path, long line) {
  for (const ExportInterval* s : shear) {
    std::optional<std::size_t> level;
    for (const auto& [number, index] : preshear_level) {
      if (number < s->number) level = index;
    }
    if (!level) {
      throw InputError(
          path, line, "shear-to-failure interval " + std::to_string(s->number) + " comes before any preshear interval");
    }
    plan.levels[*level].runs.push_back({s, "shear"});
  }
}

Plan plan_from_report(const IntervalExport& e, const YieldLocusReport& r) {
  Plan plan;
  plan.phase_source = file_name(e.path) + ": from the analysis " + file_name(r.path) + " (its found interval nos.)";
  std::map<long, const ExportInterval*> by_number;
  for (const ExportInterval& i : e.intervals) by_number[i.number] = &i;
  auto find = [&](long number, long line) {
    const auto it = by_number.find(number);
    if (it == by_number.end() || it->second->samples.empty()) {
      throw InputError(r.path, line,
                       "interval " + std::to_string(number) + " is not in the export " + file_name(e.path) +
                           (it == by_number.end() ? "" : " with stresses"));
    }
    return it->second;
  };
  std::set<long> listed;
  for (const long n : r.preshear_intervals) listed.insert(n);
  for (const long n : r.shear_intervals) {
    if (listed.contains(n)) {
      throw InputError(r.path, r.shear_list_line,
                       "interval " + std::to_string(n) + " is listed as preshear and as shear to failure");
    }
    listed.insert(n);
  }
  for (const ExportInterval& i : e.intervals) {
    if (!listed.contains(i.number)) plan.left_out.push_back(i.number);
  }
  plan.levels.resize(r.levels.size());
  for (std::size_t k = 0; k < r.levels.size(); ++k) plan.levels[k].reported = &r.levels[k];
  // Each preshear interval belongs to the reported level of the nearest preshear normal stress.
  std::vector<std::pair<long, std::size_t>> preshear_level;
  std::vector<long> preshear = r.preshear_intervals;
  std::sort(preshear.begin(), preshear.end());
  for (const long n : preshear) {
    const ExportInterval* interval = find(n, r.preshear_list_line);
    const double sigma = steady_sigma(*interval);
    std::size_t best = 0;
    for (std::size_t k = 1; k < r.levels.size(); ++k) {
      if (std::abs(sigma - r.levels[k].preshear.sigma_pa) < std::abs(sigma - r.levels[best].preshear.sigma_pa))
        best = k;
    }
    plan.levels[best].runs.push_back({interval, "preshear"});
    preshear_level.emplace_back(n, best);
  }
  std::vector<long> shear_numbers = r.shear_intervals;
  std::sort(shear_numbers.begin(), shear_numbers.end());
  std::vector<const ExportInterval*> shear;
  for (const long n : shear_numbers) shear.push_back(find(n, r.shear_list_line));
  attach_shear_runs(plan, preshear_level, shear, r.path, r.shear_list_line);
  for (std::size_t k = 0; k < plan.levels.size(); ++k) {
    const auto count = std::count_if(plan.levels[k].runs.begin(), plan.levels[k].runs.end(),
                                     [](const PlannedRun& run) { return run.phase == "shear"; });
    if (static_cast<std::size_t>(count) != r.levels[k].points.size()) {
      throw InputError(r.path, r.levels[k].line,
                       "this level has " + std::to_string(r.levels[k].points.size()) +
                           " shear-to-failure points, but the export's intervals give it " + std::to_string(count) +
                           " (preshear intervals grouped by their normal stress)");
    }
  }
  return plan;
}

// Without an analysis: preshear and shear-to-failure intervals alternate, each preshear
// at least 10 % above the shear to failure after it (ASTM D6773; Schulze 2021, ch. 3); or
// every shearing interval is a shear to failure, their normal stresses rising or falling.
// A pattern that fits both (a falling series of an even count) or neither is refused.
Plan plan_from_pattern(const IntervalExport& e) {
  Plan plan;
  std::vector<const ExportInterval*> shearing;
  for (const ExportInterval& i : e.intervals) {
    double max_tau = -1.0, mean_sigma = 0.0;
    for (const ExportSample& s : i.samples) {
      max_tau = std::max(max_tau, s.shear_stress_pa);
      mean_sigma += s.normal_stress_pa;
    }
    if (!i.samples.empty()) mean_sigma /= static_cast<double>(i.samples.size());
    if (!i.samples.empty() && max_tau > 0.0 && max_tau >= kShearingRatio * mean_sigma)
      shearing.push_back(&i);
    else
      plan.left_out.push_back(i.number);
  }
  if (shearing.empty()) throw InputError(e.path, 0, "no interval with shear stress (only consolidation or rest)");
  std::vector<double> sigma;
  for (const ExportInterval* i : shearing) sigma.push_back(steady_sigma(*i));
  const std::size_t n = shearing.size();
  bool alternating = n >= 2 && n % 2 == 0;
  for (std::size_t k = 1; k < n && alternating; k += 2) {
    alternating = sigma[k] < (1.0 - kLevelTolerance) * sigma[k - 1];
  }
  bool monotone_up = true, monotone_down = true;
  for (std::size_t k = 1; k < n; ++k) {
    monotone_up = monotone_up && sigma[k] >= sigma[k - 1];
    monotone_down = monotone_down && sigma[k] <= sigma[k - 1];
  }
  const bool monotone = monotone_up || monotone_down;
  if (alternating && !monotone) {
    plan.phase_source = file_name(e.path) + ": from the interval pattern (preshear and shear to failure alternate)";
    std::vector<std::pair<long, std::size_t>> preshear_level;
    std::vector<double> level_sigma;
    std::vector<const ExportInterval*> shear;
    for (std::size_t k = 0; k < n; ++k) {
      if (k % 2 == 1) {
        shear.push_back(shearing[k]);
        continue;
      }
      std::size_t level = level_sigma.size();
      for (std::size_t l = 0; l < level_sigma.size(); ++l) {
        if (std::abs(sigma[k] - level_sigma[l]) <= kLevelTolerance * level_sigma[l]) level = l;
      }
      if (level == level_sigma.size()) {
        level_sigma.push_back(sigma[k]);
        plan.levels.emplace_back();
      }
      plan.levels[level].runs.push_back({shearing[k], "preshear"});
      preshear_level.emplace_back(shearing[k]->number, level);
    }
    attach_shear_runs(plan, preshear_level, shear, e.path, 0);
  } else if (!alternating && monotone) {
    plan.phase_source = file_name(e.path) + ": from the interval pattern (shear to failure only, no preshear)";
    plan.levels.emplace_back();
    for (const ExportInterval* i : shearing) plan.levels.back().runs.push_back({i, "shear"});
  } else {
    std::string list;
    for (std::size_t k = 0; k < n; ++k) {
      list += (k == 0 ? "" : ", ") + std::to_string(shearing[k]->number) + " (" +
              std::to_string(static_cast<long>(std::lround(sigma[k]))) + " Pa)";
    }
    throw InputError(e.path, shearing.front()->line,
                     "cannot tell preshear from shear-to-failure intervals by their normal stresses: " + list +
                         "; give the instrument's 'Yield locus function' analysis with the export");
  }
  return plan;
}

std::string format_value(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general);
  return ec == std::errc() ? std::string(buf, end) : "?";
}

// The instrument's own numbers for a level, as the metadata keeps them.
std::string reported_values(const ReportLevel& l) {
  std::string s = "sigma_p_pa=" + format_value(l.preshear.sigma_pa) + " tau_p_pa=" + format_value(l.preshear.tau_pa);
  const std::pair<const char*, const std::optional<double>*> fields[] = {{"c_pa", &l.cohesion_pa},
                                                                         {"sigma_t_pa", &l.tensile_strength_pa},
                                                                         {"sigma_c_pa", &l.sigma_c_pa},
                                                                         {"sigma_1_pa", &l.sigma_1_pa},
                                                                         {"ff_c", &l.ff_c},
                                                                         {"phi_sf_deg", &l.phi_sf_deg},
                                                                         {"phi_e_deg", &l.phi_e_deg},
                                                                         {"phi_lin_deg", &l.phi_lin_deg}};
  for (const auto& [key, value] : fields) {
    if (*value)
      s += std::string(" ") + key + "=" + format_value(**value);
    else if (std::string_view(key) == "ff_c" && l.ff_c_infinite)
      s += " ff_c=infinite";
    else if (l.given_none.contains(key))
      s += std::string(" ") + key + "=none";
  }
  // The bed: its bulk density and the sample height it was taken at.
  const std::pair<const char*, const std::optional<double>*> bed[] = {{"rho_b_kg_m3", &l.bulk_density_kg_m3},
                                                                      {"sample_height_m", &l.sample_height_m}};
  for (const auto& [key, value] : bed) {
    if (*value)
      s += std::string(" ") + key + "=" + format_value(**value);
    else if (l.given_none.contains(key))
      s += std::string(" ") + key + "=none";
  }
  return s;
}

std::string normalized_name(std::string_view s) {
  std::string out;
  for (const char c : lower(s)) {
    if (c != ' ' && c != '\t') out += c;
  }
  return out;
}

// "Mineral Oil 0.5% on 0.5 mm Glass Beads, <All measuring results>, From interval 1, Point 1" -> the test.
std::string report_test_name(const YieldLocusReport& r) {
  const std::size_t end = r.input_data.find(", <");
  return std::string(trim(std::string_view(r.input_data).substr(0, end)));
}

}  // namespace

bool is_undefined_instrument_value(std::string_view text) {
  const std::string t = lower(trim(text));
  return t.empty() || t == "nan" || t == "-nan" || t == "+nan" || t == "infinite" || t == "-infinite" || t == "inf" ||
         t == "-inf" || t == "+inf" || t == "infinity" || t == "-infinity" || t == "-" || t == "--" ||
         t == "\xE2\x88\x9E" || t == "-\xE2\x88\x9E";  // and the sign of infinity
}

std::string decode_export_text(const std::string& path, const std::string& bytes) {
  const std::string_view b = bytes;
  if (b.starts_with("\xFF\xFE")) return decode_utf16(path, b.substr(2), false);
  if (b.starts_with("\xFE\xFF")) return decode_utf16(path, b.substr(2), true);
  if (b.size() >= 4 && b[0] != 0 && b[1] == 0 && b[2] != 0 && b[3] == 0) return decode_utf16(path, b, false);
  if (b.size() >= 4 && b[0] == 0 && b[1] != 0 && b[2] == 0 && b[3] != 0) return decode_utf16(path, b, true);
  const std::string_view text = b.starts_with("\xEF\xBB\xBF") ? b.substr(3) : b;
  if (is_utf8(text)) return std::string(text);
  std::string out;
  for (const char c : text) append_utf8(out, static_cast<unsigned char>(c));
  return out;
}

std::vector<IntervalExport> parse_interval_exports(const std::string& path, std::string_view text) {
  return ExportParser(path, text).parse();
}

IntervalExport parse_interval_export(const std::string& path, std::string_view text) {
  return std::move(ExportParser(path, text).parse().front());
}

YieldLocusReport parse_yield_locus_report(const std::string& path, std::string_view text) {
  return ReportParser(path, text).parse();
}

MeasuredData import_rheocompass(const std::vector<std::string>& paths, const ImportOptions& options) {
  if (options.particle_diameter_m < 0.0 || !std::isfinite(options.particle_diameter_m)) {
    throw std::invalid_argument("the particle diameter must be a positive finite number of metres (or 0: not known)");
  }
  std::vector<IntervalExport> exports;     // one per test: an export file can hold several
  std::vector<std::size_t> tests_in_file;  // of each export's file
  std::vector<YieldLocusReport> reports;
  for (const std::string& path : paths) {
    const std::string text = decode_export_text(path, read_input_bytes(path));
    bool is_report = false, is_export = false;
    for (const std::string_view line : split_lines(text)) {
      is_report = is_report || trim(line) == "Yield locus function";
      is_export = is_export || line.starts_with("Interval and data points:");
    }
    if (is_report)
      reports.push_back(parse_yield_locus_report(path, text));
    else if (is_export) {
      std::vector<IntervalExport> tests = parse_interval_exports(path, text);
      for (IntervalExport& t : tests) {
        tests_in_file.push_back(tests.size());
        exports.push_back(std::move(t));
      }
    } else {
      throw InputError(path, 1,
                       "neither a RheoCompass interval export (no 'Interval and data points:' line) nor a "
                       "'Yield locus function' analysis");
    }
  }
  if (exports.empty() && reports.empty()) throw std::invalid_argument("no files to import");

  // Each analysis goes with the export of the test it names, or with the only export.
  std::vector<const YieldLocusReport*> report_of(exports.size(), nullptr);
  for (const YieldLocusReport& r : reports) {
    if (exports.empty()) break;
    std::optional<std::size_t> match;
    if (exports.size() == 1 && reports.size() == 1) match = 0;
    for (std::size_t k = 0; k < exports.size() && !match; ++k) {
      if (!exports[k].test.empty() && normalized_name(exports[k].test) == normalized_name(report_test_name(r)))
        match = k;
    }
    if (!match) {
      std::string names;
      for (const IntervalExport& e : exports) names += (names.empty() ? "'" : ", '") + e.test + "'";
      throw InputError(r.path, 0,
                       "cannot tell which export this analysis belongs to: its input data '" +
                           shown(report_test_name(r)) + "' names none of the exports' tests (" + names + ")");
    }
    if (report_of[*match]) {
      throw InputError(r.path, 0, "a second analysis for the export " + file_name(exports[*match].path));
    }
    report_of[*match] = &r;
  }

  MeasuredData data;
  data.particle_diameter_m = options.particle_diameter_m;
  std::vector<std::string> sources, projects, phase_sources, notes;
  auto add_project = [&projects](const std::string& p) {
    if (!p.empty() && std::find(projects.begin(), projects.end(), p) == projects.end()) projects.push_back(p);
  };
  std::string name = options.name;
  int next_test = 1;
  for (const YieldLocusReport& r : reports) {
    long undefined = 0;
    for (const ReportLevel& l : r.levels) undefined += l.points_undefined;
    if (undefined > 0) {
      notes.push_back(file_name(r.path) + ": " + std::to_string(undefined) +
                      " shear-to-failure points the instrument gives no stress for (NaN, infinite, '-') left out");
    }
  }

  std::set<std::string> used_ids;
  for (std::size_t k = 0; k < exports.size(); ++k) {
    const IntervalExport& e = exports[k];
    const bool several = tests_in_file[k] > 1;
    // Messages and notes name the test where the file holds several.
    const std::string label = file_name(e.path) + (several ? " test '" + e.test + "'" : "");
    const Plan plan = report_of[k] ? plan_from_report(e, *report_of[k]) : plan_from_pattern(e);
    std::string results;
    for (const std::string& r : e.instrument_results) results += ", the instrument's '" + r + "'";
    sources.push_back(file_name(e.path) + " (interval export" + (e.test.empty() ? "" : ", test '" + e.test + "'") +
                      (e.result.empty() ? "" : ", result '" + e.result + "'") + results + ")");
    if (report_of[k]) sources.push_back(file_name(report_of[k]->path) + " (yield locus analysis)");
    add_project(e.project);
    if (name.empty()) name = e.test;
    phase_sources.push_back(several ? label + plan.phase_source.substr(file_name(e.path).size()) : plan.phase_source);
    long without_stress = 0, invalid = 0, undefined_rows = 0, undefined_cells = 0;
    for (const ExportInterval& i : e.intervals) {
      without_stress += i.rows_without_stress;
      invalid += i.invalid_rows;
      undefined_rows += i.rows_undefined;
      undefined_cells += i.undefined_cells;
    }
    if (undefined_rows > 0) {
      notes.push_back(label + ": " + std::to_string(undefined_rows) +
                      " points whose stress the instrument gives as NaN, infinite or '-' left out");
    }
    if (undefined_cells > 0) {
      notes.push_back(label + ": " + std::to_string(undefined_cells) +
                      " other NaN, infinite or '-' cells read as not recorded");
    }
    if (!plan.left_out.empty()) {
      notes.push_back(label + ": intervals " + join(plan.left_out) +
                      " left out (neither preshear nor shear to failure)");
    }
    if (without_stress > 0) {
      notes.push_back(label + ": " + std::to_string(without_stress) +
                      " points without a normal or shear stress left out");
    }
    if (invalid > 0) {
      notes.push_back(label + ": " + std::to_string(invalid) + " points marked invalid left out");
    }
    std::vector<std::string> level_ids;
    for (std::size_t n = 0; n < plan.levels.size(); ++n) {
      const PlannedLevel& level = plan.levels[n];
      // Several tests in one file: '<Test>/level k', its intervals numbered within the test.
      std::string id = std::to_string(next_test++);
      if (several) {
        const std::string test = e.test.empty() ? "test " + std::to_string(k + 1) : e.test;
        id = test + "/level " + std::to_string(n + 1);
        if (used_ids.contains(id)) id = file_name(e.path) + ":" + id;
      }
      used_ids.insert(id);
      level_ids.push_back(id);
      std::vector<PlannedRun> runs = level.runs;
      std::sort(runs.begin(), runs.end(),
                [](const PlannedRun& a, const PlannedRun& b) { return a.interval->number < b.interval->number; });
      for (const PlannedRun& run : runs) {
        MeasuredTest t{id, run.phase, run.interval->number, {}};
        for (const ExportSample& s : run.interval->samples) {
          if (s.normal_stress_pa < 0.0) {
            throw InputError(e.path, s.line,
                             "negative normal stress " + format_value(s.normal_stress_pa) + " Pa in " + run.phase +
                                 " interval " + std::to_string(run.interval->number));
          }
          MeasuredSample m;
          m.normal_stress_pa = s.normal_stress_pa;
          m.shear_stress_pa = s.shear_stress_pa;
          m.time_s = s.time_s;
          m.gap_m = s.gap_m;
          m.point = s.point;
          m.line = s.line;
          t.samples.push_back(m);
        }
        data.tests.push_back(std::move(t));
      }
      if (level.reported) data.metadata["instrument_level_" + id] = reported_values(*level.reported);
    }
    // The yield points the instrument evaluated in the export itself ("Result: Yield locus
    // function"): one table per level, or all of them for a test of one level.
    if (!e.instrument_points.empty()) {
      auto points_text = [](const std::vector<StressPoint>& points) {
        std::string t;
        for (const StressPoint& p : points)
          t += (t.empty() ? "" : ",") + format_value(p.sigma_pa) + ":" + format_value(p.tau_pa);
        return t;
      };
      std::vector<std::vector<StressPoint>> per_level = e.instrument_points;
      if (per_level.size() != level_ids.size() && level_ids.size() == 1) {
        std::vector<StressPoint> all;
        for (const auto& table : per_level) all.insert(all.end(), table.begin(), table.end());
        per_level = {all};
      }
      if (per_level.size() == level_ids.size()) {
        for (std::size_t n = 0; n < level_ids.size(); ++n) {
          std::string& kept = data.metadata["instrument_level_" + level_ids[n]];
          kept += (kept.empty() ? "" : " ") + std::string("yield_points_pa=") + points_text(per_level[n]);
        }
      } else {
        std::string tables;
        for (const auto& table : e.instrument_points) tables += (tables.empty() ? "" : "; ") + points_text(table);
        notes.push_back(label + ": the instrument's yield locus has " + std::to_string(e.instrument_points.size()) +
                        " tables of yield points for " + std::to_string(level_ids.size()) +
                        " levels, kept here unmatched: " + tables);
      }
    }
  }

  // An analysis without its export: its own preshear and failure points are the data.
  if (exports.empty()) {
    for (const YieldLocusReport& r : reports) {
      sources.push_back(file_name(r.path) + " (yield locus analysis)");
      add_project(r.project);
      if (name.empty()) name = report_test_name(r);
      std::size_t points = 0;
      for (const ReportLevel& l : r.levels) points += l.points.size();
      // The found interval lists name the instrument's intervals in report order when they fit.
      const bool numbered = !r.preshear_intervals.empty() && r.shear_intervals.size() == points;
      phase_sources.push_back(
          file_name(r.path) + ": the analysis's preshear and failure points" +
          (numbered ? " (failure points take the found shear-to-failure intervals in order, a level's preshear point "
                      "the preshear interval before its first)"
                    : " (intervals numbered in report order: the analysis lists none that fit)"));
      std::vector<long> shear_numbers = r.shear_intervals, preshear_numbers = r.preshear_intervals;
      std::sort(shear_numbers.begin(), shear_numbers.end());
      std::sort(preshear_numbers.begin(), preshear_numbers.end());
      std::size_t next_point = 0;
      long next_number = 1;
      for (const ReportLevel& l : r.levels) {
        const std::string id = std::to_string(next_test++);
        long preshear_number = next_number++;
        if (numbered && !l.points.empty()) {
          const long first_shear = shear_numbers[next_point];
          std::optional<long> before;
          for (const long n : preshear_numbers) {
            if (n < first_shear) before = n;
          }
          preshear_number = before.value_or(first_shear - 1);
        }
        MeasuredSample pre;
        pre.normal_stress_pa = l.preshear.sigma_pa;
        pre.shear_stress_pa = l.preshear.tau_pa;
        data.tests.push_back({id, "preshear", preshear_number, {pre}});
        for (const StressPoint& p : l.points) {
          MeasuredSample m;
          m.normal_stress_pa = p.sigma_pa;
          m.shear_stress_pa = p.tau_pa;
          data.tests.push_back({id, "shear", numbered ? shear_numbers[next_point] : next_number++, {m}});
          ++next_point;
        }
        data.metadata["instrument_level_" + id] = reported_values(l);
      }
    }
  }

  auto joined = [](const std::vector<std::string>& parts) {
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : "; ") + p;
    return s;
  };
  if (!name.empty()) data.metadata["name"] = name;
  data.metadata["source"] = "Anton Paar RheoCompass, imported by cofsweep import: " + joined(sources);
  if (!projects.empty()) data.metadata["project"] = joined(projects);
  data.metadata["phase_source"] = joined(phase_sources);
  data.metadata["instrument"] = "Anton Paar powder shear cell (RheoCompass export)";
  if (!notes.empty()) data.metadata["note"] = joined(notes);
  return data;
}

}  // namespace cofsweep::measured
