// Reader for measured shear-test data, the `cofsweep-measured` CSV version 1
// (docs/FORMATS.md section 1). Bad input throws InputError with the file, the 1-based
// line and what is wrong; nothing is partially returned.
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

namespace cofsweep::observe {

struct MeasuredSample {
  double normal_stress_pa = 0.0;
  double shear_stress_pa = 0.0;
  double time_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no such column
  double displacement_m = std::numeric_limits<double>::quiet_NaN();
  double lid_height_m = std::numeric_limits<double>::quiet_NaN();
  long point = -1;  // -1: no such column
  long line = 0;    // source line, for messages about this sample
};

// One run: consecutive rows with the same test and phase.
struct MeasuredTest {
  std::string id;     // the `test` column value
  std::string phase;  // "preshear", "shear" or "" (no phase column)
  std::vector<MeasuredSample> samples;
};

struct MeasuredData {
  std::string path;
  std::map<std::string, std::string> metadata;     // every key: value, values trimmed but otherwise verbatim
  std::vector<std::string> unknown_metadata_keys;  // in file order; kept and reported, not an error
  std::vector<std::string> extra_columns;          // in header order
  double particle_diameter_m = 0.0;
  std::vector<MeasuredTest> tests;                               // one entry per (test, phase) run in file order
  std::map<std::string, std::vector<std::string>> extra_values;  // extra column -> one value per data row
};

// Files larger than this are refused before reading.
inline constexpr unsigned long long kMaxMeasuredCsvBytes = 1ULL << 30;

MeasuredData read_measured_csv(const std::string& path);

}  // namespace cofsweep::observe
