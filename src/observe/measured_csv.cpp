#include "observe/measured_csv.h"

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
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "common/input_error.h"

namespace cofsweep::observe {
namespace {

// Keys the project knows (FORMATS.md section 1 and apparatus/material notes); others are reported as unknown.
constexpr std::array<std::string_view, 15> kKnownMetadataKeys = {
    "cofsweep-measured",
    "name",
    "source",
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

std::string read_whole_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, 0, "is a directory, not a CSV file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxMeasuredCsvBytes) {
    throw InputError(path, 0,
                     "file is " + std::to_string(size) + " bytes; measured-data files larger than 1 GiB (" +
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

std::string run_label(const std::string& id, const std::string& phase) {
  return phase.empty() ? "test '" + id + "'" : "test '" + id + "' phase '" + phase + "'";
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
      if (value != "1") {
        fail(line, "unsupported cofsweep-measured version '" + shown(value) + "': only version 1 is supported");
      }
    } else if (key == "particle_diameter_m") {
      double d = 0.0;
      const NumberStatus status = parse_double(value, d);
      if (status != NumberStatus::Ok || !(d > 0.0)) {
        fail(line,
             "metadata 'particle_diameter_m' must be a positive finite number (metres), got '" + shown(value) + "'");
      }
      data_.particle_diameter_m = d;
    }
    bool known = false;
    for (const std::string_view k : kKnownMetadataKeys) known = known || k == key;
    if (!known) data_.unknown_metadata_keys.push_back(key);
    data_.metadata.emplace(key, value);
  }

  void check_required_metadata(bool empty_file) const {
    if (!metadata_line_.contains("cofsweep-measured")) {
      fail(1, std::string(empty_file ? "empty file: " : "") +
                  "missing the metadata line '# cofsweep-measured: 1' that marks a cofsweep-measured CSV file");
    }
    if (!metadata_line_.contains("particle_diameter_m")) {
      fail(1, "missing required metadata '# particle_diameter_m: <metres>' before the header");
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

    auto& tests = data_.tests;
    if (tests.empty() || tests.back().id != id || tests.back().phase != phase) {
      start_run(id, std::string(phase), line_number);
    } else if (time_col_) {
      const MeasuredSample& previous = tests.back().samples.back();
      if (sample.time_s < previous.time_s) {
        fail(line_number, "column 'time_s': time goes backwards within " + run_label(id, tests.back().phase) + " (" +
                              shown(fields_[*time_col_]) + " after " + format_number(previous.time_s) + " on line " +
                              std::to_string(previous.line) + ")");
      }
    }
    tests.back().samples.push_back(sample);
    for (const auto& [col, values] : extra_cols_) values->push_back(fields_[col]);
  }

  void start_run(const std::string& id, std::string phase, long line_number) {
    auto& tests = data_.tests;
    if (const auto seen = run_first_line_.find({id, phase}); seen != run_first_line_.end()) {
      fail(line_number, run_label(id, phase) +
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
    run_first_line_.emplace(std::pair{id, phase}, line_number);
    test_first_line_.emplace(id, line_number);
    tests.push_back(MeasuredTest{id, std::move(phase), {}});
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
      lid_height_col_;
  std::vector<std::pair<std::size_t, std::vector<std::string>*>> extra_cols_;
  std::vector<std::string> fields_;  // reused for every row
  std::map<std::pair<std::string, std::string>, long> run_first_line_;
  std::map<std::string, long> test_first_line_;
};

}  // namespace

MeasuredData read_measured_csv(const std::string& path) {
  const std::string bytes = read_whole_file(path);
  return MeasuredCsvParser(path).parse(bytes);
}

}  // namespace cofsweep::observe
