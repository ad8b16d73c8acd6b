// Reader and writer for measured shear-test data, the `cofsweep-measured` CSV
// (docs/formats.md): version 3 (version 2, the interval and gap columns, with an optional
// particle diameter) is written; versions 1, 2 and 3 are read. Bad input throws InputError with the file, the 1-based
// line and what is wrong; nothing is partially returned.
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

namespace cofsweep::measured {

struct MeasuredSample {
  double normal_stress_pa = 0.0;
  double shear_stress_pa = 0.0;
  double time_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no such column
  double displacement_m = std::numeric_limits<double>::quiet_NaN();
  double lid_height_m = std::numeric_limits<double>::quiet_NaN();
  double gap_m = std::numeric_limits<double>::quiet_NaN();  // version 2; NaN also: an empty cell
  long point = -1;                                          // -1: no such column
  long line = 0;                                            // source line, for messages about this sample
};

// One run: consecutive rows with the same test and phase (and interval, in version 2
// with an interval column). A test is one preshear level: its preshear runs and its
// shear-to-failure runs.
struct MeasuredTest {
  std::string id;      // the `test` column value
  std::string phase;   // "preshear", "shear" or "" (no phase column)
  long interval = -1;  // the instrument's interval number; -1: no interval column
  std::vector<MeasuredSample> samples;
};

struct MeasuredData {
  std::string path;
  int version = 3;                                 // the file's `cofsweep-measured` version
  std::map<std::string, std::string> metadata;     // every key: value, values trimmed but otherwise verbatim
  std::vector<std::string> unknown_metadata_keys;  // in file order; kept and reported, not an error
  std::vector<std::string> extra_columns;          // in header order
  double particle_diameter_m = 0.0;                // 0: not in the file (version 3 only)
  [[nodiscard]] bool has_particle_diameter() const { return particle_diameter_m > 0.0; }
  std::vector<MeasuredTest> tests;                               // one entry per run in file order
  std::map<std::string, std::vector<std::string>> extra_values;  // extra column -> one value per data row
};

// Files larger than this are refused before reading.
inline constexpr unsigned long long kMaxMeasuredCsvBytes = 1ULL << 30;

MeasuredData read_measured_csv(const std::string& path);

// The bytes of an input file, refused (InputError) when it is a directory, cannot be read
// or is larger than kMaxMeasuredCsvBytes.
std::string read_input_bytes(const std::string& path);

// Writes `data` as version 3 (particle_diameter_m only when it is > 0): the metadata
// (version first, then the known keys in the
// order of docs/formats.md, then the others in their order), and the columns the data
// has (`interval` when every run has one, `point`, `time_s`, `displacement_m` and
// `lid_height_m` when every sample has one, `gap_m` when any has one), then the extra
// columns. Written to a temporary file beside `path` and renamed over it, so `path` is
// never half-written. Throws std::runtime_error when the file cannot be written and
// std::invalid_argument for data the format cannot hold (a value with a line break, an
// empty test id, a non-finite stress).
void write_measured_csv(const std::string& path, const MeasuredData& data);

}  // namespace cofsweep::measured
