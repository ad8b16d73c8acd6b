// The ensemble archive: one HDF5 file per sweep, `cofsweep-archive` version 4
// (docs/formats.md, "Ensemble archive"), readable with h5py, pandas and h5dump without project code.
//
//   /                 attrs format, format_version, creator, created_utc, config
//   /cases            compound table, one row per case (parameters, status, scalars);
//                     text (and text parameters: contact.rolling_model, ...) as
//                     variable-length UTF-8, integer parameters as int64
//   /case/<case_id>/  attrs (every parameter, status, scalars); shear-phase datasets,
//                     displacement_m their dimension scale; settle/ and consolidation/
//                     subgroups with the datasets that exist before the shear;
//                     final_packing/ (optional): the particles the case ended with
//
// Version 1 archives (fixed-length strings, every parameter a double, no scale),
// version 2 (no force_ratio_drift_se) and version 3 (text parameters stored as 0 in
// /cases: read back from the /case/<id> attributes) are read as well; only version 4 is
// written, continued and merged.
//
// The writer adds a case completely (group, datasets, attributes), flushes, and only
// then marks its row `done`, so a reader never sees a `done` row without its data.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "shear/protocol.h"

namespace cofsweep::store {

struct WriteLog;

inline constexpr const char* kArchiveFormat = "cofsweep-archive";
inline constexpr int kArchiveFormatVersion = 4;

enum class CaseStatus { Pending, Running, Done, Failed };

const char* status_name(CaseStatus s);
CaseStatus parse_status(const std::string& s);

// The name of shear-to-failure stage k in a case group: failure/000, failure/001, ...
std::string failure_stage_name(std::size_t stage);

// One row of /cases.
struct CaseRow {
  std::string case_id;
  CaseStatus status = CaseStatus::Pending;
  std::vector<double> parameters;  // values of ArchiveLayout::parameter_columns, in order (NaN: a text column)
  std::vector<std::string> texts;  // parallel to it: the value of a text column, empty for a number
  std::int64_t n_particles = 0;
  std::int64_t steps = 0;
  double tau_peak_pa = 0;
  double tau_steady_pa = 0;
  double sigma_steady_pa = 0;
  double force_ratio_steady = 0;
  double wall_s = 0;
  // The steady check (observe::check_steady) and the inertial number (format 2), the
  // drift's standard error (format 3; NaN read from older archives: not known).
  bool steady = false;
  double force_ratio_drift = 0;
  double lid_drift_dp = 0;
  double inertial_number = 0;
  double force_ratio_drift_se = 0;
  std::string message;
};

// The result scalars of a case into its row (particles, steps, tau, sigma, wall time).
void set_result_scalars(CaseRow& row, const shear::CaseResult& r);

struct ArchiveLayout {
  std::vector<std::string> parameter_columns;  // schema aliases or keys ("mu", "cell_diameter_m", ...)
  std::vector<bool> integer_columns;           // parallel to it: stored as int64 (integer and boolean keys, e.g. seed)
  std::vector<bool> text_columns;              // parallel to it: text (choices such as contact.rolling_model, paths)
  [[nodiscard]] bool is_text(std::size_t column) const { return column < text_columns.size() && text_columns[column]; }
};

// The parameter columns every archive has, plus the swept keys not among them.
ArchiveLayout standard_layout(const std::vector<std::string>& extra_keys = {});
// A layout of these columns, each typed by the schema (integer, text or a double).
ArchiveLayout columns_layout(const std::vector<std::string>& columns);
// Values of the layout's columns for one case (NaN for a text column).
std::vector<double> parameter_values(const ArchiveLayout& layout, const shear::CaseParameters& p);
// The row's parameters and texts for one case.
void set_parameters(CaseRow& row, const ArchiveLayout& layout, const shear::CaseParameters& p);
// Column `column` of a row as shown in tables: the text of a text column, else the number
// (%.6g; NaN for a value the row does not have).
std::string parameter_text(const ArchiveLayout& layout, const CaseRow& row, std::size_t column);
// The rows' parameters as numbers for grouping: a text column's values numbered by first
// appearance (0, 1, ...), numbers as they are.
std::vector<std::vector<double>> parameter_keys(const ArchiveLayout& layout, const std::vector<CaseRow>& rows);

class ArchiveWriter {
 public:
  // Creates a new archive at `path` (an existing file is an error unless `overwrite`)
  // with one pending row per entry of `rows`.
  static ArchiveWriter create(const std::string& path, const std::string& config_text, const ArchiveLayout& layout,
                              const std::vector<CaseRow>& rows, bool overwrite = false);
  // Opens an existing archive to continue it (resume, a commit). With a log, every byte
  // range written to the file until close() is recorded there (tracked_file.h).
  static ArchiveWriter open(const std::string& path, WriteLog* log = nullptr);

  ArchiveWriter(ArchiveWriter&&) noexcept;
  ArchiveWriter& operator=(ArchiveWriter&&) noexcept;
  ~ArchiveWriter();

  // Writes /case/<id> for row `index` (parameters, series, scalars), flushes, then
  // stores the row with status done and flushes again. RowWrite::Later writes the case
  // only, for a caller that writes the rows afterwards (write_rows).
  enum class RowWrite { Now, Later };
  void write_case(std::size_t index, const CaseRow& row, const shear::CaseParameters& p,
                  const shear::CaseResult& result, RowWrite row_write = RowWrite::Now);
  // Updates only the row (pending, running or failed with a message), then flushes.
  void write_row(std::size_t index, const CaseRow& row);
  // Writes rows[k] for each k of `indices` (sorted) into the table, which is sized to
  // rows.size(): only what changed, as text is stored out of the table (a rewrite of
  // every row in every commit cost 15 ms per commit of a 2000-case sweep).
  void write_rows(const std::vector<CaseRow>& rows, const std::vector<std::size_t>& indices);
  // Flush after every write_case / write_row (the default). Off for a writer whose file
  // only counts once it is closed and renamed into place (a commit): much faster.
  void set_flush_each_write(bool flush);
  // Copies /case/<id> of another archive file into this one (merge).
  void copy_case_from(const std::string& source_path, const std::string& case_id);
  void close();

  [[nodiscard]] const std::string& path() const;
  [[nodiscard]] const ArchiveLayout& layout() const;

 private:
  struct State;
  explicit ArchiveWriter(std::unique_ptr<State> s);
  std::unique_ptr<State> state_;
};

struct SeriesData {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  [[nodiscard]] const std::vector<double>* find(const std::string& name) const;
};

// A group of results beside the cases (/fit, later /diagnosis): numbers and texts as
// attributes, 1-D or 2-D float64 datasets with a unit, subgroups.
struct ResultGroup {
  std::string name;
  std::vector<std::pair<std::string, double>> numbers;
  std::vector<std::pair<std::string, std::string>> texts;
  struct Dataset {
    std::string name, unit;
    std::vector<double> values;
    std::size_t columns = 0;  // 0: 1-D; else rows x columns, row by row
  };
  std::vector<Dataset> datasets;
  std::vector<ResultGroup> groups;
};

class ArchiveReader {
 public:
  // Opens and checks the format; throws InputError for a file that is not a
  // cofsweep archive, has a format version other than 1 to kArchiveFormatVersion (3),
  // or cannot be read.
  // Rows::Skip reads all but the rows (rows() is then empty).
  enum class Rows { Read, Skip };
  explicit ArchiveReader(const std::string& path, Rows rows = Rows::Read);
  ~ArchiveReader();
  ArchiveReader(const ArchiveReader&) = delete;
  ArchiveReader& operator=(const ArchiveReader&) = delete;

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] int format_version() const { return format_version_; }
  [[nodiscard]] const std::string& config_text() const { return config_text_; }
  [[nodiscard]] const std::string& creator() const { return creator_; }
  [[nodiscard]] const std::string& created_utc() const { return created_utc_; }
  [[nodiscard]] const ArchiveLayout& layout() const { return layout_; }
  [[nodiscard]] const std::vector<CaseRow>& rows() const { return rows_; }
  // Series of a case; `phase` is "shear", "consolidation" or "settle".
  [[nodiscard]] SeriesData read_series(const std::string& case_id, const std::string& phase = "shear") const;
  // The yield points of a case's shear-to-failure stages (empty without stages); the
  // stages' series are read_series(id, "failure/000"), "failure/001", ...
  [[nodiscard]] std::vector<shear::YieldPoint> read_yield_points(const std::string& case_id) const;
  // The particles a case ended with (/case/<id>/final_packing), or nothing for a case
  // stored without them (archives written before it existed, synthetic results).
  [[nodiscard]] std::optional<shear::ParticlePacking> read_final_packing(const std::string& case_id) const;

 private:
  std::string path_;
  long long file_ = -1;
  int format_version_ = 0;
  std::string config_text_, creator_, created_utc_;
  ArchiveLayout layout_;
  std::vector<CaseRow> rows_;
  void read_old_text_parameters(std::int64_t file_id, const std::vector<bool>& stored_as_text);
};

// The parameters a case ran with: the archive's resolved config with the row's values of
// its swept columns (meshes not read: their paths kept). Throws InputError.
shear::CaseParameters case_parameters(const ArchiveReader& reader, const CaseRow& row);

// Throws InputError unless the archive has the format version this cofsweep writes:
// only such an archive is continued (--resume) or merged.
void check_continuable(const ArchiveReader& reader);

// The group `name` at the archive's root as add_result_group wrote it (numbers, texts,
// 1-D and 2-D datasets with their unit, subgroups; names in alphabetical order), or
// nothing when the archive has none. Throws std::runtime_error when it cannot be read.
std::optional<ResultGroup> read_result_group(const std::string& archive_path, const std::string& name);

// Adds `group` at the archive's root (replacing one of that name), crash-safely: the
// archive is copied, the group written into the copy, and the copy renamed over it.
void add_result_group(const std::string& archive_path, const ResultGroup& group);

// Combines the archives of the shards of one sweep (same config) into `output`: every
// row, every case's data. Refuses archives of different sweeps and cases that are done
// in two shards. Written under a temporary name and renamed. Throws InputError.
void merge_archives(const std::string& output, const std::vector<std::string>& inputs, bool overwrite);

}  // namespace cofsweep::store
