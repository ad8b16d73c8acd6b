// Anton Paar RheoCompass exports of a powder shear cell, read into the measured-data
// model (docs/measured-data.md): the interval export (tab-separated blocks that start
// `Interval and data points:`) and the "Yield locus function" analysis text. Anything
// not understood throws InputError naming the file and line.
#pragma once

#include <limits>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "measured/measured_csv.h"
#include "measured/stress_point.h"

namespace cofsweep::measured {

// The text of an export as UTF-8: UTF-8 (with or without a BOM), UTF-16 LE or BE (with a
// BOM, or without one when every other byte of the start is NUL). Bytes that are not
// UTF-8 are read as Latin-1 (RheoCompass writes "°" that way in ANSI exports).
std::string decode_export_text(const std::string& path, const std::string& bytes);

struct ExportSample {
  long line = 0;
  long point = -1;
  double normal_stress_pa = std::numeric_limits<double>::quiet_NaN();  // NaN: empty cell
  double shear_stress_pa = std::numeric_limits<double>::quiet_NaN();
  double time_s = std::numeric_limits<double>::quiet_NaN();
  double gap_m = std::numeric_limits<double>::quiet_NaN();
};

struct ExportInterval {
  long number = 0;
  long line = 0;                      // of its `Interval and data points:` line
  std::vector<ExportSample> samples;  // the rows with both a normal and a shear stress
  long rows_without_stress = 0;       // rows with an empty normal or shear stress, left out
  long invalid_rows = 0;              // rows whose point number the instrument marked "(invalid)"
  long rows_undefined = 0;            // rows left out because a stress was NaN, infinite or '-'
  long undefined_cells = 0;           // other NaN / infinite / '-' cells, read as not recorded
};

// One test of an export: its `Test:` line, its measurement (`Result:`), its intervals, and
// the instrument's own result blocks that evaluated it.
struct IntervalExport {
  std::string path, project, test, result;
  long line = 0;                                // of its `Test:` line (1 without one)
  std::vector<ExportInterval> intervals;        // in file order
  std::vector<std::string> instrument_results;  // "Yield locus function", "Flowability", ...
  // The yield points of each table of its "Yield locus function" result (per preshear level).
  std::vector<std::vector<StressPoint>> instrument_points;
};

// Every test of an export, in file order: `Test:` ... `Result:` ... interval blocks, one
// test after the other, then (optionally) the instrument's result blocks (`Result:` with
// "Yield locus" or "Flowability" in its name), which belong to the test named by the
// `Test:` line before them, or else to the last test.
std::vector<IntervalExport> parse_interval_exports(const std::string& path, std::string_view text);
// The first test of an export.
IntervalExport parse_interval_export(const std::string& path, std::string_view text);

// One level of the analysis as the instrument reports it.
struct ReportLevel {
  long line = 0;  // of its `Preshear` heading
  StressPoint preshear;
  std::vector<StressPoint> points;
  std::optional<double> cohesion_pa, tensile_strength_pa, sigma_c_pa, sigma_1_pa, ff_c, phi_sf_deg, phi_e_deg,
      phi_lin_deg;             // empty: not in the report, or the instrument gives none (then in `given_none`)
  bool ff_c_infinite = false;  // "infinite     free-flowing"
  // The bed the level was measured on: "Bulk solid density rho_b" and "Sample height for bulk solid density".
  std::optional<double> bulk_density_kg_m3, sample_height_m;
  // The metadata keys (c_pa, phi_e_deg, rho_b_kg_m3, ...) whose value the instrument left undefined
  // (NaN, infinite, '-' or nothing after the colon).
  std::set<std::string> given_none;
  long points_undefined = 0;  // shear-to-failure points with an undefined stress, left out
};

struct YieldLocusReport {
  std::string path, project, input_data;
  std::vector<long> preshear_intervals, shear_intervals;  // the "Found ... interval nos."
  long preshear_list_line = 0, shear_list_line = 0;
  std::vector<ReportLevel> levels;
};

YieldLocusReport parse_yield_locus_report(const std::string& path, std::string_view text);

// NaN, infinite, '-' (and an empty text): where the instrument writes that it has no value.
bool is_undefined_instrument_value(std::string_view text);

struct ImportOptions {
  double particle_diameter_m = 0.0;  // the export does not hold it; 0: not known (format version 3)
  std::string name;                  // empty: the export's test name
};

// Reads interval exports and analysis texts into one measured data set, one test per
// preshear level (docs/measured-data.md says how levels and phases are found). An
// analysis goes with the export whose test it names (or the only export); without any
// export its own points are the data.
MeasuredData import_rheocompass(const std::vector<std::string>& paths, const ImportOptions& options);

}  // namespace cofsweep::measured
