#include "measured/measured_csv.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "common/input_error.h"
#include "common/text_file.h"

namespace cofsweep::measured {
namespace {

// Keys the project knows (docs/formats.md and apparatus/material notes), in the order the
// writer puts them; others are reported as unknown.
constexpr std::array<std::string_view, 17> kKnownMetadataKeys = {
    "cofsweep-measured",
    "name",
    "source",
    "project",
    "phase_source",
    "particle_diameter_m",
    "particle_density_kg_m3",
    "youngs_modulus_pa",
    "poisson_ratio",
    "restitution",
    "cell_diameter_m",
    "ring_height_m",
    "flange_width_m",
    "shear_velocity_m_s",
    "material",
    "instrument",
    "note",
};

// `instrument_level_<test>`: the instrument's own evaluation of a preshear level, as `cofsweep import` keeps it.
constexpr std::string_view kInstrumentLevelPrefix = "instrument_level_";

bool is_known_metadata_key(std::string_view key) {
  if (key.starts_with(kInstrumentLevelPrefix) && key.size() > kInstrumentLevelPrefix.size()) return true;
  return std::find(kKnownMetadataKeys.begin(), kKnownMetadataKeys.end(), key) != kKnownMetadataKeys.end();
}

constexpr std::size_t kMaxShownChars = 60;  // long garbage fields are cut in messages

std::string shown(std::string_view s) {
  return s.size() <= kMaxShownChars ? std::string(s) : std::string(s.substr(0, kMaxShownChars)) + "...";
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

enum class NumberStatus { Ok, Empty, NotANumber, NotFinite };

// Locale-independent and allocation-free; accepts a leading '+' as other tools write it.
NumberStatus parse_double(std::string_view s, double& value) {
  if (s.empty()) return NumberStatus::Empty;
  if (s.size() > 1 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (end != s.data() + s.size()) return NumberStatus::NotANumber;
  if (ec == std::errc::result_out_of_range) return NumberStatus::NotFinite;
  if (ec != std::errc()) return NumberStatus::NotANumber;
  return std::isfinite(value) ? NumberStatus::Ok : NumberStatus::NotFinite;
}

// Splits one CSV record; fields are trimmed, "double-quoted" fields may hold commas and
// "" for a quote. Returns an error text, empty on success.
std::string split_csv(std::string_view line, std::vector<std::string>& fields) {
  fields.clear();
  std::size_t i = 0;
  for (;;) {
    std::size_t start = i;
    while (start < line.size() && (line[start] == ' ' || line[start] == '\t')) ++start;
    if (start < line.size() && line[start] == '"') {
      std::string field;
      std::size_t k = start + 1;
      for (;;) {
        const std::size_t quote = line.find('"', k);
        if (quote == std::string_view::npos) return "unterminated quoted field " + std::to_string(fields.size() + 1);
        field.append(line.substr(k, quote - k));
        if (quote + 1 < line.size() && line[quote + 1] == '"') {
          field += '"';
          k = quote + 2;
          continue;
        }
        k = quote + 1;
        break;
      }
      while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
      if (k < line.size() && line[k] != ',') {
        return "unexpected text after the closing quote of field " + std::to_string(fields.size() + 1);
      }
      fields.push_back(std::move(field));
      if (k >= line.size()) return {};
      i = k + 1;
    } else {
      const std::size_t comma = line.find(',', i);
      const std::size_t stop = comma == std::string_view::npos ? line.size() : comma;
      fields.emplace_back(trim(line.substr(i, stop - i)));
      if (comma == std::string_view::npos) return {};
      i = comma + 1;
    }
  }
}

// Iterates over lines without copying; accepts LF and CRLF.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t newline = text_.find('\n', pos_);
    const std::size_t stop = newline == std::string_view::npos ? text_.size() : newline;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = stop + 1;
    ++number_;
    return true;
  }
  [[nodiscard]] long number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  long number_ = 0;
};

}  // namespace

std::string read_input_bytes(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, 0, "is a directory, not a data file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxMeasuredCsvBytes) {
    throw InputError(path, 0,
                     "file is " + std::to_string(size) + " bytes; data files larger than 1 GiB (" +
                         std::to_string(kMaxMeasuredCsvBytes) + " bytes) are refused");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw InputError(path, 0, std::string("cannot open file: ") + (err != 0 ? std::strerror(err) : "unknown error"));
  }
  std::string bytes;
  if (!ec) {
    bytes.resize(static_cast<std::size_t>(size));
    in.read(bytes.data(), static_cast<std::streamsize>(size));
    bytes.resize(static_cast<std::size_t>(in.gcount()));
  } else {
    // Not a regular file (a pipe, say): read to the end, still under the size limit.
    constexpr std::size_t kChunk = 1 << 16;
    char chunk[kChunk];
    while (in.read(chunk, kChunk) || in.gcount() > 0) {
      bytes.append(chunk, static_cast<std::size_t>(in.gcount()));
      if (bytes.size() > kMaxMeasuredCsvBytes) throw InputError(path, 0, "input is larger than 1 GiB and is refused");
    }
  }
  if (in.bad()) throw InputError(path, 0, "read error");
  return bytes;
}

namespace {

std::string run_label(const std::string& id, const std::string& phase) {
  return phase.empty() ? "test '" + id + "'" : "test '" + id + "' phase '" + phase + "'";
}

std::string run_label(const std::string& id, const std::string& phase, long interval) {
  return interval < 0 ? run_label(id, phase) : "test '" + id + "' interval " + std::to_string(interval);
}

class MeasuredCsvParser {
 public:
  explicit MeasuredCsvParser(const std::string& path) : path_(path) { data_.path = path; }

  MeasuredData parse(std::string_view text) {
    if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
    LineReader lines(text);
    std::string_view line;
    bool have_header = false;
    while (lines.next(line)) {
      const std::string_view trimmed = trim(line);
      if (trimmed.empty()) continue;
      if (trimmed.front() != '#') {
        have_header = true;
        break;
      }
      parse_metadata(trimmed.substr(1), lines.number());
    }
    check_required_metadata(text.empty());
    if (!have_header) {
      throw InputError(path_, std::max(1L, lines.number()),
                       "no column header after the metadata (expected a line naming the columns test, "
                       "normal_stress_pa, shear_stress_pa) and no data rows (empty test)");
    }
    const long header_line = lines.number();
    parse_header(line, header_line);
    while (lines.next(line)) {
      const std::string_view trimmed = trim(line);
      if (trimmed.empty()) continue;
      if (trimmed.front() == '#') fail(lines.number(), "comment lines are only allowed before the header");
      parse_row(trimmed, lines.number());
    }
    if (data_.tests.empty()) fail(header_line, "no data rows after the header (empty test)");
    return std::move(data_);
  }

 private:
  [[noreturn]] void fail(long line, const std::string& message) const { throw InputError(path_, line, message); }

  void parse_metadata(std::string_view body, long line) {
    body = trim(body);
    if (body.empty()) return;  // a bare '#' separates nothing and means nothing
    const std::size_t colon = body.find(':');
    if (colon == std::string_view::npos) {
      fail(line, "metadata line must read '# key: value', got '# " + shown(body) + "'");
    }
    const std::string key(trim(body.substr(0, colon)));
    const std::string value(trim(body.substr(colon + 1)));
    if (key.empty()) fail(line, "metadata line has an empty key");
    if (const auto seen = metadata_line_.find(key); seen != metadata_line_.end()) {
      fail(line, "metadata key '" + key + "' appears twice (first on line " + std::to_string(seen->second) + ")");
    }
    metadata_line_.emplace(key, line);
    if (key == "cofsweep-measured") {
      if (value != "1" && value != "2" && value != "3") {
        fail(line,
             "unsupported cofsweep-measured version '" + shown(value) + "': only versions 1, 2 and 3 are supported");
      }
      data_.version = value == "1" ? 1 : value == "2" ? 2 : 3;
    } else if (key == "particle_diameter_m") {
      double d = 0.0;
      const NumberStatus status = parse_double(value, d);
      if (status != NumberStatus::Ok || !(d > 0.0)) {
        fail(line,
             "metadata 'particle_diameter_m' must be a positive finite number (metres), got '" + shown(value) + "'");
      }
      data_.particle_diameter_m = d;
    }
    if (!is_known_metadata_key(key)) data_.unknown_metadata_keys.push_back(key);
    data_.metadata.emplace(key, value);
  }

  void check_required_metadata(bool empty_file) const {
    if (!metadata_line_.contains("cofsweep-measured")) {
      fail(1, std::string(empty_file ? "empty file: " : "") +
                  "missing the metadata line '# cofsweep-measured: 3' (or '# cofsweep-measured: 2', '# "
                  "cofsweep-measured: 1') "
                  "that marks a "
                  "cofsweep-measured CSV file");
    }
    // Optional from version 3 on (a yield locus does not need it); versions 1 and 2 require it.
    if (data_.version < 3 && !metadata_line_.contains("particle_diameter_m")) {
      fail(1, "missing required metadata '# particle_diameter_m: <metres>' before the header (required in version " +
                  std::to_string(data_.version) + "; optional from version 3)");
    }
  }

  void parse_header(std::string_view line, long line_number) {
    std::vector<std::string> names;
    if (const std::string error = split_csv(line, names); !error.empty()) fail(line_number, "header: " + error);
    column_count_ = names.size();
    std::map<std::string, std::size_t> index_of;
    for (std::size_t i = 0; i < names.size(); ++i) {
      const std::string& name = names[i];
      if (name.empty()) fail(line_number, "header column " + std::to_string(i + 1) + " has no name");
      if (const auto [it, inserted] = index_of.emplace(name, i); !inserted) {
        fail(line_number, "duplicate column '" + name + "' (columns " + std::to_string(it->second + 1) + " and " +
                              std::to_string(i + 1) + ")");
      }
    }
    auto take = [&index_of](const std::string& name) -> std::optional<std::size_t> {
      const auto it = index_of.find(name);
      if (it == index_of.end()) return std::nullopt;
      const std::size_t i = it->second;
      index_of.erase(it);
      return i;
    };
    test_col_ = take("test");
    normal_col_ = take("normal_stress_pa");
    shear_col_ = take("shear_stress_pa");
    phase_col_ = take("phase");
    time_col_ = take("time_s");
    displacement_col_ = take("displacement_m");
    point_col_ = take("point");
    lid_height_col_ = take("lid_height_m");
    if (data_.version >= 2) {  // in version 1 these are extra columns, as they were read then
      interval_col_ = take("interval");
      gap_col_ = take("gap_m");
    }

    std::string missing;
    int missing_count = 0;
    for (const auto& [name, col] : {std::pair{"test", test_col_}, std::pair{"normal_stress_pa", normal_col_},
                                    std::pair{"shear_stress_pa", shear_col_}}) {
      if (col) continue;
      missing += std::string(missing.empty() ? "" : ", ") + "'" + name + "'";
      ++missing_count;
    }
    if (missing_count > 0) {
      fail(line_number, std::string(missing_count == 1 ? "missing required column " : "missing required columns ") +
                            missing + " in the header");
    }
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (!index_of.contains(names[i])) continue;
      data_.extra_columns.push_back(names[i]);
      extra_cols_.emplace_back(i, &data_.extra_values[names[i]]);  // map nodes do not move
    }
  }

  double number(std::size_t col, std::string_view column_name, long line) const {
    const std::string& text = fields_[col];
    double value = 0.0;
    switch (parse_double(text, value)) {
      case NumberStatus::Ok:
        return value;
      case NumberStatus::Empty:
        fail(line, "column '" + std::string(column_name) + "': empty value, a number is required");
      case NumberStatus::NotANumber:
        fail(line, "column '" + std::string(column_name) + "': '" + shown(text) + "' is not a number");
      case NumberStatus::NotFinite:
        break;
    }
    fail(line, "column '" + std::string(column_name) + "': '" + shown(text) + "' is not a finite number");
  }

  long integer(std::size_t col, std::string_view column_name, long line) const {
    const std::string& text = fields_[col];
    if (text.empty()) fail(line, "column '" + std::string(column_name) + "': empty value, an integer is required");
    std::string_view s = text;
    if (s.size() > 1 && s[0] == '+' && s[1] != '-') s.remove_prefix(1);
    long value = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec != std::errc() || end != s.data() + s.size()) {
      fail(line, "column '" + std::string(column_name) + "': '" + shown(text) + "' is not an integer");
    }
    if (value < 0) fail(line, "column '" + std::string(column_name) + "': '" + shown(text) + "' is negative");
    return value;
  }

  void parse_row(std::string_view line, long line_number) {
    if (const std::string error = split_csv(line, fields_); !error.empty()) fail(line_number, error);
    if (fields_.size() != column_count_) {
      fail(line_number,
           "row has " + std::to_string(fields_.size()) + " fields, the header has " + std::to_string(column_count_));
    }
    const std::string& id = fields_[*test_col_];
    if (id.empty()) fail(line_number, "column 'test': empty value, a test id is required");
    std::string_view phase;
    if (phase_col_) {
      phase = fields_[*phase_col_];
      if (phase != "preshear" && phase != "shear") {
        fail(line_number,
             "column 'phase': unknown phase '" + shown(phase) + "' (only 'preshear' and 'shear' are allowed)");
      }
    }

    MeasuredSample sample;
    sample.line = line_number;
    sample.normal_stress_pa = number(*normal_col_, "normal_stress_pa", line_number);
    if (sample.normal_stress_pa < 0.0) {
      fail(line_number, "column 'normal_stress_pa': negative normal stress '" + shown(fields_[*normal_col_]) +
                            "' (compression is positive)");
    }
    sample.shear_stress_pa = number(*shear_col_, "shear_stress_pa", line_number);
    if (time_col_) sample.time_s = number(*time_col_, "time_s", line_number);
    if (displacement_col_) sample.displacement_m = number(*displacement_col_, "displacement_m", line_number);
    if (lid_height_col_) sample.lid_height_m = number(*lid_height_col_, "lid_height_m", line_number);
    if (point_col_) sample.point = integer(*point_col_, "point", line_number);
    // The instrument leaves the gap empty where it did not record it.
    if (gap_col_ && !fields_[*gap_col_].empty()) sample.gap_m = number(*gap_col_, "gap_m", line_number);
    const long interval = interval_col_ ? integer(*interval_col_, "interval", line_number) : -1;

    auto& tests = data_.tests;
    if (tests.empty() || tests.back().id != id || tests.back().phase != phase || tests.back().interval != interval) {
      start_run(id, std::string(phase), interval, line_number);
    } else if (time_col_) {
      const MeasuredSample& previous = tests.back().samples.back();
      if (sample.time_s < previous.time_s) {
        fail(line_number, "column 'time_s': time goes backwards within " + run_label(id, tests.back().phase, interval) +
                              " (" + shown(fields_[*time_col_]) + " after " + format_number(previous.time_s) +
                              " on line " + std::to_string(previous.line) + ")");
      }
    }
    tests.back().samples.push_back(sample);
    for (const auto& [col, values] : extra_cols_) values->push_back(fields_[col]);
  }

  // A run is known by its test and phase, or by its test and interval where intervals are
  // given (a test then holds several preshear and shear runs).
  void start_run(const std::string& id, std::string phase, long interval, long line_number) {
    auto& tests = data_.tests;
    const std::pair<std::string, std::string> key{id, interval < 0 ? phase : std::to_string(interval)};
    if (const auto seen = run_first_line_.find(key); seen != run_first_line_.end()) {
      fail(line_number, run_label(id, phase, interval) +
                            " appears again; the rows of one run must be contiguous (it began on line " +
                            std::to_string(seen->second) + ")");
    }
    if (!tests.empty() && tests.back().id != id) {
      if (const auto seen = test_first_line_.find(id); seen != test_first_line_.end()) {
        fail(line_number, "test '" + id + "' appears again after test '" + tests.back().id +
                              "'; the rows of one test must be contiguous (it began on line " +
                              std::to_string(seen->second) + ")");
      }
    }
    run_first_line_.emplace(key, line_number);
    test_first_line_.emplace(id, line_number);
    tests.push_back(MeasuredTest{id, std::move(phase), interval, {}});
  }

  static std::string format_number(double v) {
    char buf[32];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return ec == std::errc() ? std::string(buf, end) : std::string("?");
  }

  const std::string& path_;
  MeasuredData data_;
  std::map<std::string, long> metadata_line_;
  std::size_t column_count_ = 0;
  std::optional<std::size_t> test_col_, normal_col_, shear_col_, phase_col_, time_col_, displacement_col_, point_col_,
      lid_height_col_, interval_col_, gap_col_;
  std::vector<std::pair<std::size_t, std::vector<std::string>*>> extra_cols_;
  std::vector<std::string> fields_;                                     // reused for every row
  std::map<std::pair<std::string, std::string>, long> run_first_line_;  // (test, phase or interval) -> line
  std::map<std::string, long> test_first_line_;
};

}  // namespace

MeasuredData read_measured_csv(const std::string& path) {
  const std::string bytes = read_input_bytes(path);
  return MeasuredCsvParser(path).parse(bytes);
}

namespace {

// Shortest text that reads back as the same double.
void append_number(std::string& out, double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general);
  out.append(buf, ec == std::errc() ? end : buf);
}

// A field as the reader splits it back: quoted when it holds a comma, a quote or
// surrounding blanks.
void append_field(std::string& out, std::string_view field) {
  const bool quote = field.find_first_of(",\"") != std::string_view::npos ||
                     (!field.empty() &&
                      (field.front() == ' ' || field.back() == ' ' || field.front() == '\t' || field.back() == '\t'));
  if (!quote) {
    out.append(field);
    return;
  }
  out += '"';
  for (const char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
}

void check_single_line(std::string_view what, std::string_view text) {
  if (text.find_first_of("\r\n") != std::string_view::npos) {
    throw std::invalid_argument(std::string(what) + " holds a line break, which the format cannot hold");
  }
}

std::string measured_csv_text(const MeasuredData& data) {
  std::string out = "# cofsweep-measured: 3\n";
  auto put_metadata = [&out](const std::string& key, const std::string& value) {
    check_single_line("metadata '" + key + "'", value);
    out.append("# ").append(key).append(": ").append(value).append("\n");
  };
  std::map<std::string, std::string> rest = data.metadata;
  rest.erase("cofsweep-measured");
  if (data.particle_diameter_m < 0.0 || !std::isfinite(data.particle_diameter_m)) {
    throw std::invalid_argument("particle_diameter_m must be a positive finite number (or 0: not known)");
  }
  rest.erase("particle_diameter_m");
  if (data.particle_diameter_m > 0.0) {  // version 3: absent where it is not known
    std::string diameter;
    append_number(diameter, data.particle_diameter_m);
    rest["particle_diameter_m"] = diameter;
  }
  for (const std::string_view key : kKnownMetadataKeys) {
    if (const auto it = rest.find(std::string(key)); it != rest.end()) {
      put_metadata(it->first, it->second);
      rest.erase(it);
    }
  }
  // The instrument's levels in their natural order (level 2 before level 10).
  std::vector<std::string> levels;
  for (const auto& entry : rest) {
    if (entry.first.starts_with(kInstrumentLevelPrefix)) levels.push_back(entry.first);
  }
  std::sort(levels.begin(), levels.end(), [](const std::string& a, const std::string& b) {
    return a.size() != b.size() ? a.size() < b.size() : a < b;
  });
  for (const std::string& key : levels) {
    put_metadata(key, rest.at(key));
    rest.erase(key);
  }
  for (const std::string& key : data.unknown_metadata_keys) {
    if (const auto it = rest.find(key); it != rest.end()) {
      put_metadata(it->first, it->second);
      rest.erase(it);
    }
  }
  for (const auto& [key, value] : rest) {
    if (key.empty() || key.find(':') != std::string::npos || key.front() == '#') {
      throw std::invalid_argument("metadata key '" + key + "' cannot be written as '# key: value'");
    }
    check_single_line("metadata key", key);
    put_metadata(key, value);
  }

  bool has_phase = false, has_interval = !data.tests.empty();
  bool has_point = true, has_time = true, has_displacement = true, has_lid = true, has_gap = false;
  std::size_t rows = 0;
  std::map<std::string, std::size_t> first_run_of_test;
  for (std::size_t r = 0; r < data.tests.size(); ++r) {
    const MeasuredTest& t = data.tests[r];
    if (t.id.empty()) throw std::invalid_argument("a test has an empty id");
    check_single_line("test id", t.id);
    // The reader wants the rows of a test together.
    if (!first_run_of_test.emplace(t.id, r).second && data.tests[r - 1].id != t.id) {
      throw std::invalid_argument("test '" + t.id + "' is split by another test");
    }
    if (!t.phase.empty() && t.phase != "preshear" && t.phase != "shear") {
      throw std::invalid_argument("unknown phase '" + t.phase + "'");
    }
    has_phase = has_phase || !t.phase.empty();
    has_interval = has_interval && t.interval >= 0;
    for (const MeasuredSample& m : t.samples) {
      if (!std::isfinite(m.normal_stress_pa) || !std::isfinite(m.shear_stress_pa) || m.normal_stress_pa < 0.0) {
        throw std::invalid_argument("test '" + t.id + "': stresses must be finite, the normal stress not negative");
      }
      has_point = has_point && m.point >= 0;
      has_time = has_time && std::isfinite(m.time_s);
      has_displacement = has_displacement && std::isfinite(m.displacement_m);
      has_lid = has_lid && std::isfinite(m.lid_height_m);
      has_gap = has_gap || std::isfinite(m.gap_m);
      ++rows;
    }
  }
  if (rows == 0) throw std::invalid_argument("no samples to write (the format needs at least one data row)");
  for (const std::string& column : data.extra_columns) {
    const auto it = data.extra_values.find(column);
    if (it == data.extra_values.end() || it->second.size() != rows) {
      throw std::invalid_argument("extra column '" + column + "' does not have one value per row");
    }
  }
  if (has_phase) {
    for (const MeasuredTest& t : data.tests) {
      if (t.phase.empty()) throw std::invalid_argument("test '" + t.id + "' has no phase where others have one");
    }
  }

  out += "test";
  if (has_phase) out += ",phase";
  if (has_interval) out += ",interval";
  if (has_point) out += ",point";
  if (has_time) out += ",time_s";
  if (has_displacement) out += ",displacement_m";
  out += ",normal_stress_pa,shear_stress_pa";
  if (has_lid) out += ",lid_height_m";
  if (has_gap) out += ",gap_m";
  for (const std::string& column : data.extra_columns) {
    out += ',';
    append_field(out, column);
  }
  out += '\n';
  std::size_t row = 0;
  for (const MeasuredTest& t : data.tests) {
    for (const MeasuredSample& m : t.samples) {
      append_field(out, t.id);
      if (has_phase) out.append(",").append(t.phase);
      if (has_interval) out.append(",").append(std::to_string(t.interval));
      if (has_point) out.append(",").append(std::to_string(m.point));
      if (has_time) append_number(out += ',', m.time_s);
      if (has_displacement) append_number(out += ',', m.displacement_m);
      append_number(out += ',', m.normal_stress_pa);
      append_number(out += ',', m.shear_stress_pa);
      if (has_lid) append_number(out += ',', m.lid_height_m);
      if (has_gap) {
        out += ',';
        if (std::isfinite(m.gap_m)) append_number(out, m.gap_m);
      }
      for (const std::string& column : data.extra_columns) {
        out += ',';
        append_field(out, data.extra_values.at(column)[row]);
      }
      out += '\n';
      ++row;
    }
  }
  return out;
}

}  // namespace

void write_measured_csv(const std::string& path, const MeasuredData& data) {
  write_text_atomically(path, measured_csv_text(data));
}

}  // namespace cofsweep::measured
