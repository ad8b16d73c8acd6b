#include "store/archive.h"

#include <hdf5.h>
#include <hdf5_hl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <utility>

#include "common/input_error.h"
#include "config/case_config.h"
#include "config/schema.h"
#include "config/sweep_config.h"
#include "store/output_path.h"
#include "store/tracked_file.h"

#ifndef COFSWEEP_VERSION
#define COFSWEEP_VERSION "unknown"
#endif

namespace cofsweep::store {

using config::case_schema;
using config::find_param;
using config::format_value;
using config::ParamSpec;
using config::ParamValue;

namespace {

// The members of /cases that are not parameters.
const std::vector<std::string>& result_columns() {
  static const std::vector<std::string> names = {"case_id",
                                                 "status",
                                                 "n_particles",
                                                 "steps",
                                                 "tau_peak_pa",
                                                 "tau_steady_pa",
                                                 "sigma_steady_pa",
                                                 "force_ratio_steady",
                                                 "wall_s",
                                                 "message",
                                                 "steady",
                                                 "force_ratio_drift",
                                                 "lid_drift_dp",
                                                 "inertial_number",
                                                 "force_ratio_drift_se"};
  return names;
}

constexpr std::size_t kIdSize = 32;
constexpr std::size_t kStatusSize = 8;
constexpr std::size_t kMessageSize = 256;

// Owns an HDF5 identifier and closes it with the right function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer, const char* what) : id_(id), closer_(closer) {
    if (id < 0) throw std::runtime_error(std::string("HDF5: cannot ") + what);
  }
  Handle(Handle&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      closer_ = o.closer_;
      o.id_ = -1;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }
  // Gives up ownership, for a caller that closes the id itself and checks the result.
  hid_t release() { return std::exchange(id_, -1); }
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = -1;
  }
  [[nodiscard]] hid_t get() const { return id_; }
  operator hid_t() const { return id_; }  // NOLINT: reads naturally in HDF5 calls

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

void check(herr_t status, const char* what) {
  if (status < 0) throw std::runtime_error(std::string("HDF5: cannot ") + what);
}

void silence_hdf5_errors() {
  static const bool done = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)done;
}

Handle utf8_string_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose, "copy string type");
  check(H5Tset_size(t, H5T_VARIABLE), "set string size");
  check(H5Tset_cset(t, H5T_CSET_UTF8), "set string charset");
  return t;
}

// What new objects share, made once per file or case (a case is ~25 objects and ~100
// attributes): one string type, one scalar dataspace, the compact dataset properties.
// Attributes go on objects just created, where none can exist yet: no lookup before
// each create (with the compact attribute storage of the earliest file format, a lookup
// compares the name with every attribute already there).
class NewObjects {
 public:
  NewObjects()
      : string_type_(utf8_string_type()),
        scalar_(H5Screate(H5S_SCALAR), H5Sclose, "create scalar space"),
        compact_(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create dataset properties") {
    check(H5Pset_layout(compact_, H5D_COMPACT), "set compact layout");
  }
  [[nodiscard]] hid_t compact_dataset() const { return compact_; }
  void string(hid_t object, const char* name, const std::string& value) const {
    Handle attr(H5Acreate2(object, name, string_type_, scalar_, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                "create attribute");
    const char* data = value.c_str();
    check(H5Awrite(attr, string_type_, &data), "write attribute");
  }
  template <class T>
  void number(hid_t object, const char* name, T value) const {
    const hid_t type = std::is_same_v<T, double> ? H5T_NATIVE_DOUBLE : H5T_NATIVE_INT64;
    Handle attr(H5Acreate2(object, name, type, scalar_, H5P_DEFAULT, H5P_DEFAULT), H5Aclose, "create attribute");
    check(H5Awrite(attr, type, &value), "write attribute");
  }

 private:
  Handle string_type_, scalar_, compact_;
};

// Frees what HDF5 allocated for the variable-length strings of a read.
void reclaim_strings(hid_t type, hid_t space, void* buffer) {
#if H5_VERSION_GE(1, 12, 0)
  H5Treclaim(type, space, H5P_DEFAULT, buffer);
#else
  H5Dvlen_reclaim(type, space, H5P_DEFAULT, buffer);
#endif
}

std::string read_string_attribute(hid_t object, const char* name) {
  if (H5Aexists(object, name) <= 0) return {};
  Handle attr(H5Aopen(object, name, H5P_DEFAULT), H5Aclose, "open attribute");
  Handle file_type(H5Aget_type(attr), H5Tclose, "get attribute type");
  if (H5Tget_class(file_type) != H5T_STRING) return {};
  if (H5Tis_variable_str(file_type) > 0) {
    Handle type = utf8_string_type();
    char* data = nullptr;
    check(H5Aread(attr, type, &data), "read attribute");
    std::string s = data ? data : "";
    Handle space(H5Aget_space(attr), H5Sclose, "get attribute space");
    reclaim_strings(type, space, &data);
    return s;
  }
  std::string s(H5Tget_size(file_type), '\0');
  check(H5Aread(attr, file_type, s.data()), "read attribute");
  return s.substr(0, s.find('\0'));
}

long long read_integer_attribute(hid_t object, const char* name, long long fallback) {
  if (H5Aexists(object, name) <= 0) return fallback;
  Handle attr(H5Aopen(object, name, H5P_DEFAULT), H5Aclose, "open attribute");
  long long v = fallback;
  if (H5Aread(attr, H5T_NATIVE_LLONG, &v) < 0) return fallback;
  return v;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Byte layout of one /cases row in memory. Version 2 (written): text as
// variable-length UTF-8 strings (char* here), integer and boolean parameters as int64.
// Version 1 (read only): text as fixed-length null-padded strings, every parameter a
// double. The reader asks for every parameter as a double (HDF5 converts by member
// name), so CaseRow is the same for both.
struct RowLayout {
  int version = kArchiveFormatVersion;
  std::size_t n_parameters = 0;
  std::vector<bool> integer;  // per parameter: stored as int64 (version 2 and later, writing)
  std::vector<bool> text;     // per parameter: variable-length UTF-8 (version 4)
  std::size_t off_id = 0, off_status = 0, off_params = 0, off_n = 0, off_steps = 0, off_scalars = 0, off_message = 0;
  std::size_t size = 0;
  // Version 1 has the first five; version 2 adds the steady check and the inertial
  // number, version 3 the drift's standard error.
  static constexpr const char* scalar_names[] = {
      "tau_peak_pa", "tau_steady_pa",     "sigma_steady_pa", "force_ratio_steady", "wall_s",
      "steady",      "force_ratio_drift", "lid_drift_dp",    "inertial_number",    "force_ratio_drift_se"};
  static constexpr std::size_t kMaxScalars = 10;
  static constexpr std::size_t kScalarsOfVersion[] = {0, 5, 9, kMaxScalars, kMaxScalars};  // by format version
  static_assert(std::size(kScalarsOfVersion) == kArchiveFormatVersion + 1, "one entry per format version");
  std::size_t n_scalars = kMaxScalars;

  // A text parameter takes the 8 bytes of a number: a pointer to its string.
  static_assert(sizeof(char*) == 8, "a parameter slot is 8 bytes");
  RowLayout(int format_version, std::size_t n_params, std::vector<bool> integer_columns = {},
            std::vector<bool> text_columns = {})
      : version(format_version),
        n_parameters(n_params),
        integer(std::move(integer_columns)),
        text(std::move(text_columns)) {
    integer.resize(n_parameters, false);
    text.resize(n_parameters, false);
    const bool fixed = version == 1;
    n_scalars = kScalarsOfVersion[version];
    off_id = 0;
    off_status = off_id + (fixed ? kIdSize : sizeof(char*));
    off_params = off_status + (fixed ? kStatusSize : sizeof(char*));
    off_n = off_params + 8 * n_parameters;
    off_steps = off_n + 8;
    off_scalars = off_steps + 8;
    off_message = off_scalars + 8 * n_scalars;
    size = off_message + (fixed ? kMessageSize : sizeof(char*));
  }

  [[nodiscard]] Handle text_type(std::size_t fixed_size) const {
    if (version != 1) return utf8_string_type();
    Handle t(H5Tcopy(H5T_C_S1), H5Tclose, "copy string type");
    check(H5Tset_size(t, fixed_size), "size");
    return t;
  }

  [[nodiscard]] Handle type(const ArchiveLayout& layout) const {
    Handle t(H5Tcreate(H5T_COMPOUND, size), H5Tclose, "create row type");
    check(H5Tinsert(t, "case_id", off_id, text_type(kIdSize)), "insert");
    check(H5Tinsert(t, "status", off_status, text_type(kStatusSize)), "insert");
    for (std::size_t k = 0; k < n_parameters; ++k) {
      if (text[k]) {
        check(H5Tinsert(t, layout.parameter_columns[k].c_str(), off_params + 8 * k, utf8_string_type()), "insert");
        continue;
      }
      check(H5Tinsert(t, layout.parameter_columns[k].c_str(), off_params + 8 * k,
                      integer[k] ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE),
            "insert");
    }
    check(H5Tinsert(t, "n_particles", off_n, H5T_NATIVE_INT64), "insert");
    check(H5Tinsert(t, "steps", off_steps, H5T_NATIVE_INT64), "insert");
    for (std::size_t k = 0; k < n_scalars; ++k) {
      check(H5Tinsert(t, scalar_names[k], off_scalars + 8 * k, H5T_NATIVE_DOUBLE), "insert");
    }
    check(H5Tinsert(t, "message", off_message, text_type(kMessageSize)), "insert");
    return t;
  }

  // Version 2 only: the strings are pointed to, so `row` must outlive the write.
  void pack(const CaseRow& row, unsigned char* out) const {
    std::memset(out, 0, size);
    const char* texts[] = {row.case_id.c_str(), status_name(row.status), row.message.c_str()};
    std::memcpy(out + off_id, &texts[0], sizeof(char*));
    std::memcpy(out + off_status, &texts[1], sizeof(char*));
    std::memcpy(out + off_message, &texts[2], sizeof(char*));
    for (std::size_t k = 0; k < n_parameters; ++k) {
      if (text[k]) {
        static const std::string none;
        const char* t = (k < row.texts.size() ? row.texts[k] : none).c_str();
        std::memcpy(out + off_params + 8 * k, &t, sizeof(char*));
        continue;
      }
      const double v = k < row.parameters.size() ? row.parameters[k] : 0.0;
      if (integer[k]) {
        const auto i = static_cast<std::int64_t>(std::llround(v));
        std::memcpy(out + off_params + 8 * k, &i, 8);
      } else {
        std::memcpy(out + off_params + 8 * k, &v, 8);
      }
    }
    std::memcpy(out + off_n, &row.n_particles, 8);
    std::memcpy(out + off_steps, &row.steps, 8);
    const double scalars[kMaxScalars] = {row.tau_peak_pa,         row.tau_steady_pa, row.sigma_steady_pa,
                                         row.force_ratio_steady,  row.wall_s,        row.steady ? 1.0 : 0.0,
                                         row.force_ratio_drift,   row.lid_drift_dp,  row.inertial_number,
                                         row.force_ratio_drift_se};
    std::memcpy(out + off_scalars, scalars, 8 * n_scalars);
  }

  // Every parameter read as a double (`integer` all false) or, in a text column, as text.
  [[nodiscard]] CaseRow unpack(const unsigned char* in) const {
    CaseRow row;
    auto text_at = [&](std::size_t off) {
      const char* p = nullptr;
      std::memcpy(&p, in + off, sizeof p);
      return std::string(p ? p : "");
    };
    auto string_at = [&](std::size_t off, std::size_t n) {
      if (version != 1) return text_at(off);
      std::string s(reinterpret_cast<const char*>(in + off), n);
      return s.substr(0, s.find('\0'));
    };
    row.case_id = string_at(off_id, kIdSize);
    row.status = parse_status(string_at(off_status, kStatusSize));
    row.parameters.resize(n_parameters);
    row.texts.resize(n_parameters);
    for (std::size_t k = 0; k < n_parameters; ++k) {
      if (text[k]) {
        row.texts[k] = text_at(off_params + 8 * k);
        row.parameters[k] = std::numeric_limits<double>::quiet_NaN();
      } else {
        std::memcpy(&row.parameters[k], in + off_params + 8 * k, 8);
      }
    }
    std::memcpy(&row.n_particles, in + off_n, 8);
    std::memcpy(&row.steps, in + off_steps, 8);
    double scalars[kMaxScalars] = {};
    scalars[9] = std::numeric_limits<double>::quiet_NaN();  // not in a version 1 or 2 archive: not known
    std::memcpy(scalars, in + off_scalars, 8 * n_scalars);
    row.tau_peak_pa = scalars[0];
    row.tau_steady_pa = scalars[1];
    row.sigma_steady_pa = scalars[2];
    row.force_ratio_steady = scalars[3];
    row.wall_s = scalars[4];
    row.steady = scalars[5] != 0;
    row.force_ratio_drift = scalars[6];
    row.lid_drift_dp = scalars[7];
    row.inertial_number = scalars[8];
    row.force_ratio_drift_se = scalars[9];
    row.message = string_at(off_message, kMessageSize);
    return row;
  }
};

// A packed buffer of rows, written with one H5Dwrite; it points into `rows`.
std::vector<unsigned char> packed_rows(const RowLayout& layout, const std::vector<CaseRow>& rows) {
  std::vector<unsigned char> buffer(layout.size * rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) layout.pack(rows[k], buffer.data() + k * layout.size);
  return buffer;
}

struct SeriesColumn {
  const char* name;
  const char* unit;
  const std::vector<double> shear::PhaseSeries::*data;
  bool before_shear;     // also meaningful in the settle and consolidation phases
  bool integer = false;  // stored as int64 (a count)
};

constexpr const char* kDisplacement = "displacement_m";  // the dimension scale of the shear series

constexpr SeriesColumn kSeriesColumns[] = {
    {"time_s", "s", &shear::PhaseSeries::time_s, true},
    {kDisplacement, "m", &shear::PhaseSeries::displacement_m, false},
    {"shear_stress_pa", "Pa", &shear::PhaseSeries::shear_stress_pa, false},
    {"normal_stress_pa", "Pa", &shear::PhaseSeries::normal_stress_pa, true},
    {"shear_force_n", "N", &shear::PhaseSeries::shear_force_n, false},
    {"normal_force_n", "N", &shear::PhaseSeries::normal_force_n, true},
    {"contact_area_m2", "m^2", &shear::PhaseSeries::contact_area_m2, false},
    {"lid_position_m", "m", &shear::PhaseSeries::lid_position_m, true},
    {"kinetic_energy_j", "J", &shear::PhaseSeries::kinetic_energy_j, true},
    {"particle_count", "1", &shear::PhaseSeries::particle_count, true, true},
};

// Series up to this many samples are stored compact (in the dataset's header: nothing
// worth compressing, and many times faster to write and read); longer ones chunked with
// shuffle + gzip.
constexpr hsize_t kCompactSamples = 1024;

Handle write_dataset(hid_t group, const SeriesColumn& column, const std::vector<double>& values,
                     const NewObjects& objects) {
  const hsize_t n = values.size();
  const bool compact = n <= kCompactSamples;
  const hsize_t max_dims = compact ? n : H5S_UNLIMITED;
  Handle space(H5Screate_simple(1, &n, &max_dims), H5Sclose, "create dataspace");
  Handle chunked;
  if (!compact) {
    chunked = Handle(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create dataset properties");
    const hsize_t chunk = std::clamp<hsize_t>(n, 1, 4096);
    check(H5Pset_chunk(chunked, 1, &chunk), "set chunk");
    check(H5Pset_shuffle(chunked), "set shuffle");
    check(H5Pset_deflate(chunked, 4), "set deflate");
  }
  const hid_t props = compact ? objects.compact_dataset() : chunked.get();
  Handle dataset(H5Dcreate2(group, column.name, column.integer ? H5T_STD_I64LE : H5T_IEEE_F64LE, space, H5P_DEFAULT,
                            props, H5P_DEFAULT),
                 H5Dclose, "create dataset");
  if (n > 0 && column.integer) {
    // Counts are whole numbers. Converted here: HDF5's conversion path costs more than
    // the rest of the write of a short series.
    std::vector<std::int64_t> counts(values.size());
    std::transform(values.begin(), values.end(), counts.begin(), [](double v) { return std::llround(v); });
    check(H5Dwrite(dataset, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts.data()), "write dataset");
  } else if (n > 0) {
    check(H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "write dataset");
  }
  objects.string(dataset, "unit", column.unit);
  return dataset;
}

// Makes `scale` the dimension scale of dimension 0 of `datasets`, as H5DSset_scale and
// H5DSattach_scale do (the attributes of the HDF5 Dimension Scale specification, with
// object references, as HDF5's own code writes them for native files), in one pass:
// H5DSattach_scale checks and rewrites the growing REFERENCE_LIST on every call (9
// calls: 0.34 ms per case, a quarter of the master's cost per result; this: 0.08 ms).
void attach_scale(hid_t scale, const std::vector<Handle>& datasets) {
  check(H5DSset_scale(scale, kDisplacement), "make the displacement a dimension scale");
#ifdef H5_NO_DEPRECATED_SYMBOLS  // an HDF5 built without H5Rcreate: the library's way, slower
  for (const auto& d : datasets) check(H5DSattach_scale(d, scale, 0), "attach the displacement scale");
#else
  hobj_ref_t to_scale{};
  check(H5Rcreate(&to_scale, scale, ".", H5R_OBJECT, -1), "reference the scale");
  const hsize_t rank = 1;
  Handle one_dimension(H5Screate_simple(1, &rank, nullptr), H5Sclose, "create attribute space");
  Handle dimension_list(H5Tvlen_create(H5T_STD_REF_OBJ), H5Tclose, "create DIMENSION_LIST type");
  struct Back {  // one REFERENCE_LIST entry, laid out as H5DS's ds_list_t
    hobj_ref_t dataset;
    unsigned dimension;
  };
  std::vector<Back> back(datasets.size());
  for (std::size_t k = 0; k < datasets.size(); ++k) {
    hvl_t entry{1, &to_scale};
    Handle attr(H5Acreate2(datasets[k], "DIMENSION_LIST", dimension_list, one_dimension, H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose, "create DIMENSION_LIST");
    check(H5Awrite(attr, dimension_list, &entry), "write DIMENSION_LIST");
    check(H5Rcreate(&back[k].dataset, datasets[k], ".", H5R_OBJECT, -1), "reference a series");
    back[k].dimension = 0;
  }
  Handle reference_list(H5Tcreate(H5T_COMPOUND, sizeof(Back)), H5Tclose, "create REFERENCE_LIST type");
  check(H5Tinsert(reference_list, "dataset", offsetof(Back, dataset), H5T_STD_REF_OBJ), "insert");
  check(H5Tinsert(reference_list, "dimension", offsetof(Back, dimension), H5T_NATIVE_UINT), "insert");
  const hsize_t n = back.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose, "create attribute space");
  Handle attr(H5Acreate2(scale, "REFERENCE_LIST", reference_list, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
              "create REFERENCE_LIST");
  check(H5Awrite(attr, reference_list, back.data()), "write REFERENCE_LIST");
#endif
}

// The shear phase gets every column, the displacement attached to the others as their
// dimension scale (h5py: dataset.dims[0][0]); settling and consolidation only those
// that mean something before the ring moves (no displacement, shear force or area).
void write_phase(hid_t group, const shear::PhaseSeries& series, bool shear, const NewObjects& objects) {
  std::vector<Handle> datasets;
  Handle displacement;
  for (const auto& c : kSeriesColumns) {
    if (!shear && !c.before_shear) continue;
    Handle d = write_dataset(group, c, series.*(c.data), objects);
    if (std::strcmp(c.name, kDisplacement) == 0)
      displacement = std::move(d);
    else
      datasets.push_back(std::move(d));
  }
  if (!shear) return;
  attach_scale(displacement, datasets);
}

// One array of the final packing: n values or n x 3 (row by row), chunked with shuffle
// + gzip (a few thousand particles: tens of kB).
void write_packing_dataset(hid_t group, const char* name, const char* unit, hid_t file_type, hid_t memory_type,
                           const void* data, hsize_t n, hsize_t columns, const NewObjects& objects) {
  const hsize_t dims[2] = {n, columns};
  const int rank = columns > 1 ? 2 : 1;
  Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose, "create dataspace");
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create dataset properties");
  if (n > 0) {
    const hsize_t chunk[2] = {std::min<hsize_t>(n, 4096), columns};
    check(H5Pset_chunk(props, rank, chunk), "set chunk");
    check(H5Pset_shuffle(props), "set shuffle");
    check(H5Pset_deflate(props, 4), "set deflate");
  }
  Handle dataset(H5Dcreate2(group, name, file_type, space, H5P_DEFAULT, props, H5P_DEFAULT), H5Dclose,
                 "create dataset");
  if (n > 0) check(H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write dataset");
  objects.string(dataset, "unit", unit);
}

void write_final_packing(hid_t case_group, const shear::ParticlePacking& f, const NewObjects& a) {
  Handle group(H5Gcreate2(case_group, "final_packing", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
               "create final_packing group");
  const hsize_t n = f.size();
  a.number(group, "time_s", f.time_s);
  a.number<std::int64_t>(group, "particle_count", static_cast<std::int64_t>(n));
  write_packing_dataset(group, "id", "1", H5T_STD_U32LE, H5T_NATIVE_UINT32, f.id.data(), n, 1, a);
  write_packing_dataset(group, "position_m", "m", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, f.position_m.data(), n, 3, a);
  write_packing_dataset(group, "radius_m", "m", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, f.radius_m.data(), n, 1, a);
  write_packing_dataset(group, "velocity_m_s", "m/s", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, f.velocity_m_s.data(), n, 3,
                        a);
  write_packing_dataset(group, "angular_velocity_rad_s", "rad/s", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                        f.angular_velocity_rad_s.data(), n, 3, a);
}

// Parameters stored as text in /cases (format 4): choices (contact.rolling_model, ...)
// and free text such as paths.
bool is_text_param(const ParamSpec* spec) {
  return spec && (spec->type == config::ParamType::Text || spec->type == config::ParamType::Choice);
}

std::string text_of(const ParamValue& v) {
  if (const auto* t = std::get_if<std::string>(&v)) return *t;
  return format_value(v);
}

void write_parameter_attributes(hid_t group, const shear::CaseParameters& p, const NewObjects& a) {
  for (const auto& spec : case_schema()) {
    const ParamValue v = spec.get(p);
    if (const auto* d = std::get_if<double>(&v))
      a.number(group, spec.key.c_str(), *d);
    else if (const auto* i = std::get_if<std::int64_t>(&v))
      a.number(group, spec.key.c_str(), *i);
    else if (const auto* b = std::get_if<bool>(&v))
      a.number<std::int64_t>(group, spec.key.c_str(), *b);
    else if (std::holds_alternative<std::vector<double>>(v))
      a.string(group, spec.key.c_str(), format_value(v));
    else
      a.string(group, spec.key.c_str(), std::get<std::string>(v));
  }
}

}  // namespace

const char* status_name(CaseStatus s) {
  switch (s) {
    case CaseStatus::Pending:
      return "pending";
    case CaseStatus::Running:
      return "running";
    case CaseStatus::Done:
      return "done";
    case CaseStatus::Failed:
      return "failed";
  }
  return "pending";
}

CaseStatus parse_status(const std::string& s) {
  if (s == "running") return CaseStatus::Running;
  if (s == "done") return CaseStatus::Done;
  if (s == "failed") return CaseStatus::Failed;
  return CaseStatus::Pending;
}

void set_result_scalars(CaseRow& row, const shear::CaseResult& r) {
  row.n_particles = static_cast<std::int64_t>(r.n_particles);
  row.steps = static_cast<std::int64_t>(r.steps);
  row.tau_peak_pa = r.tau_peak_pa;
  row.tau_steady_pa = r.tau_steady_pa;
  row.sigma_steady_pa = r.sigma_steady_pa;
  row.force_ratio_steady = r.force_ratio_steady;
  row.wall_s = r.wall_s;
  row.steady = r.steady;
  row.force_ratio_drift = r.force_ratio_drift;
  row.lid_drift_dp = r.lid_drift_dp;
  row.inertial_number = r.inertial_number;
  row.force_ratio_drift_se = r.force_ratio_drift_se;
}

ArchiveLayout standard_layout(const std::vector<std::string>& extra_keys) {
  ArchiveLayout layout;
  layout.parameter_columns = {"mu",         "mu_r", "mu_wall", "cell_diameter_m",   "sigma_pre_pa",
                              "v_ring_m_s", "seed", "k_c",     "youngs_modulus_pa", "d_p"};
  for (const auto& key : extra_keys) {
    const ParamSpec* spec = find_param(key);
    // The short name, unless it is a result's (fill.particle_count is "n_particles").
    const bool short_name =
        spec && !spec->alias.empty() &&
        std::find(result_columns().begin(), result_columns().end(), spec->alias) == result_columns().end();
    const std::string name = short_name ? spec->alias : spec ? spec->key : key;
    if (std::find(layout.parameter_columns.begin(), layout.parameter_columns.end(), name) ==
        layout.parameter_columns.end()) {
      layout.parameter_columns.push_back(name);
    }
  }
  return columns_layout(layout.parameter_columns);
}

ArchiveLayout columns_layout(const std::vector<std::string>& columns) {
  ArchiveLayout layout;
  layout.parameter_columns = columns;
  for (const auto& column : layout.parameter_columns) {
    const ParamSpec* spec = find_param(column);
    layout.integer_columns.push_back(
        spec && (spec->type == config::ParamType::Integer || spec->type == config::ParamType::Boolean));
    layout.text_columns.push_back(is_text_param(spec));
  }
  return layout;
}

std::vector<double> parameter_values(const ArchiveLayout& layout, const shear::CaseParameters& p) {
  std::vector<double> values;
  for (std::size_t k = 0; k < layout.parameter_columns.size(); ++k) {
    const std::string& column = layout.parameter_columns[k];
    if (layout.is_text(k)) {
      values.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    if (column == "cell_diameter_dp") {  // the swept cell size in particle diameters
      values.push_back(p.cell.cell_diameter_m / p.particle_diameter_m);
      continue;
    }
    const ParamSpec* spec = find_param(column);
    double v = 0;
    if (spec) {
      const ParamValue pv = spec->get(p);
      if (const auto* d = std::get_if<double>(&pv))
        v = *d;
      else if (const auto* i = std::get_if<std::int64_t>(&pv))
        v = static_cast<double>(*i);
      else if (const auto* b = std::get_if<bool>(&pv))
        v = *b ? 1.0 : 0.0;
    }
    values.push_back(v);
  }
  return values;
}

void set_parameters(CaseRow& row, const ArchiveLayout& layout, const shear::CaseParameters& p) {
  row.parameters = parameter_values(layout, p);
  row.texts.assign(layout.parameter_columns.size(), std::string());
  for (std::size_t k = 0; k < layout.parameter_columns.size(); ++k) {
    if (!layout.is_text(k)) continue;
    const ParamSpec* spec = find_param(layout.parameter_columns[k]);
    if (spec) row.texts[k] = text_of(spec->get(p));
  }
}

std::string parameter_text(const ArchiveLayout& layout, const CaseRow& row, std::size_t column) {
  if (layout.is_text(column)) return column < row.texts.size() ? row.texts[column] : std::string();
  const double v = column < row.parameters.size() ? row.parameters[column] : std::numeric_limits<double>::quiet_NaN();
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::vector<std::vector<double>> parameter_keys(const ArchiveLayout& layout, const std::vector<CaseRow>& rows) {
  std::vector<std::vector<double>> keys;
  std::vector<std::vector<std::string>> seen(layout.parameter_columns.size());
  for (const auto& row : rows) {
    std::vector<double> key = row.parameters;
    key.resize(layout.parameter_columns.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < key.size(); ++k) {
      if (!layout.is_text(k)) continue;
      const std::string& t = k < row.texts.size() ? row.texts[k] : std::string();
      auto at = std::find(seen[k].begin(), seen[k].end(), t);
      if (at == seen[k].end()) at = seen[k].insert(seen[k].end(), t);
      key[k] = static_cast<double>(at - seen[k].begin());
    }
    keys.push_back(std::move(key));
  }
  return keys;
}

// File access for writing: metadata allocated in 1 MB blocks (larger or smaller metadata
// caches than the default measured no faster, docs/performance.md), through the
// tracking driver, whose log has the byte ranges written and the first write error.
Handle writer_access(WriteLog* log) {
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "create file access properties");
  check(H5Pset_meta_block_size(fapl, 1u << 20), "set the metadata block size");
  tracked_file_access(fapl, log);
  return fapl;
}

struct ArchiveWriter::State {
  std::string path;
  ArchiveLayout layout;
  WriteLog own_log;          // when the caller gives none
  WriteLog* log = &own_log;  // the driver's: what was written, and whether a write failed
  Handle file;
  Handle cases;
  Handle case_group;
  std::unique_ptr<RowLayout> row_layout;
  Handle row_type;
  bool flush_each_write = true;
  void flush() const {
    if (flush_each_write) check(H5Fflush(file, H5F_SCOPE_GLOBAL), "flush");
    check_written();
  }
  // The driver skips the writes after one failed (tracked_file.h): the error is raised
  // here, after the call that wrote.
  void check_written() const {
    if (log->error != 0) throw std::runtime_error(path + ": cannot write: " + std::strerror(log->error));
  }
};

ArchiveWriter::ArchiveWriter(std::unique_ptr<State> s) : state_(std::move(s)) {}
ArchiveWriter::ArchiveWriter(ArchiveWriter&&) noexcept = default;
ArchiveWriter& ArchiveWriter::operator=(ArchiveWriter&&) noexcept = default;
ArchiveWriter::~ArchiveWriter() {
  try {
    close();
  } catch (const std::exception&) {  // only on the way out of an error, which is what gets reported
  }
}

const std::string& ArchiveWriter::path() const { return state_->path; }
void ArchiveWriter::set_flush_each_write(bool flush) { state_->flush_each_write = flush; }
const ArchiveLayout& ArchiveWriter::layout() const { return state_->layout; }

ArchiveWriter ArchiveWriter::create(const std::string& path, const std::string& config_text,
                                    const ArchiveLayout& layout, const std::vector<CaseRow>& rows, bool overwrite) {
  silence_hdf5_errors();
  if (!overwrite && std::filesystem::exists(path)) {
    throw InputError(path, 0, "the archive exists already; use --resume to continue it or --force to replace it");
  }
  auto s = std::make_unique<State>();
  s->path = path;
  s->layout = layout;
  // The default (earliest) file format, on purpose: it keeps attributes in the object
  // headers, which H5Ocopy (merge) handles; HDF5 1.10's copy of the 1.8 format's dense
  // attribute storage crashes on string attributes. Measured no slower here.
  s->file = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, writer_access(s->log)), H5Fclose,
                   "create the archive file");
  const NewObjects a;  // the file was just created (truncated): no attributes yet
  a.string(s->file, "format", kArchiveFormat);
  a.number<std::int64_t>(s->file, "format_version", kArchiveFormatVersion);
  a.string(s->file, "creator", std::string("cofsweep ") + COFSWEEP_VERSION);
  a.string(s->file, "created_utc", utc_now());
  a.string(s->file, "config", config_text);

  s->row_layout = std::make_unique<RowLayout>(kArchiveFormatVersion, layout.parameter_columns.size(),
                                              layout.integer_columns, layout.text_columns);
  s->row_type = s->row_layout->type(layout);
  const hsize_t n = rows.size();
  const hsize_t max_dims = H5S_UNLIMITED;
  Handle space(H5Screate_simple(1, &n, &max_dims), H5Sclose, "create dataspace");
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create dataset properties");
  const hsize_t chunk = std::clamp<hsize_t>(n, 1, 256);
  check(H5Pset_chunk(props, 1, &chunk), "set chunk");
  s->cases = Handle(H5Dcreate2(s->file, "cases", s->row_type, space, H5P_DEFAULT, props, H5P_DEFAULT), H5Dclose,
                    "create /cases");
  const std::vector<unsigned char> buffer = packed_rows(*s->row_layout, rows);
  if (n > 0) check(H5Dwrite(s->cases, s->row_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()), "write /cases");
  s->case_group = Handle(H5Gcreate2(s->file, "case", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, "create /case");
  check(H5Fflush(s->file, H5F_SCOPE_GLOBAL), "flush");
  s->check_written();
  return ArchiveWriter(std::move(s));
}

ArchiveWriter ArchiveWriter::open(const std::string& path, WriteLog* log) {
  silence_hdf5_errors();
  auto s = std::make_unique<State>();
  {
    // Throws InputError for anything that is not our archive. The rows are not needed
    // (their text is stored apart: reading them in every commit is what cost).
    const ArchiveReader check_format(path, ArchiveReader::Rows::Skip);
    check_continuable(check_format);
    s->layout = check_format.layout();
  }  // closed again: HDF5 does not open a file for writing while it is open for reading
  s->path = path;
  if (log) s->log = log;
  s->file = Handle(H5Fopen(path.c_str(), H5F_ACC_RDWR, writer_access(s->log)), H5Fclose,
                   "open the archive for writing (is another cofsweep process still using it?)");
  s->cases = Handle(H5Dopen2(s->file, "cases", H5P_DEFAULT), H5Dclose, "open /cases");
  s->case_group = Handle(H5Gopen2(s->file, "case", H5P_DEFAULT), H5Gclose, "open /case");
  s->row_layout = std::make_unique<RowLayout>(kArchiveFormatVersion, s->layout.parameter_columns.size(),
                                              s->layout.integer_columns, s->layout.text_columns);
  s->row_type = s->row_layout->type(s->layout);
  return ArchiveWriter(std::move(s));
}

void ArchiveWriter::write_rows(const std::vector<CaseRow>& rows, const std::vector<std::size_t>& indices) {
  State& s = *state_;
  if (indices.empty()) return s.check_written();
  std::vector<CaseRow> changed;
  std::vector<hsize_t> at;
  for (const std::size_t k : indices) {
    changed.push_back(rows.at(k));
    at.push_back(k);
  }
  const hsize_t n = rows.size(), count = at.size();
  check(H5Dset_extent(s.cases, &n), "size /cases");
  Handle file_space(H5Dget_space(s.cases), H5Sclose, "get /cases space");
  check(H5Sselect_elements(file_space, H5S_SELECT_SET, count, at.data()), "select rows");
  Handle memory_space(H5Screate_simple(1, &count, nullptr), H5Sclose, "create rows space");
  const std::vector<unsigned char> buffer = packed_rows(*s.row_layout, changed);
  check(H5Dwrite(s.cases, s.row_type, memory_space, file_space, H5P_DEFAULT, buffer.data()), "write /cases");
  s.flush();
}

void ArchiveWriter::write_row(std::size_t index, const CaseRow& row) {
  State& s = *state_;
  Handle file_space(H5Dget_space(s.cases), H5Sclose, "get /cases space");
  hsize_t size = 0;
  H5Sget_simple_extent_dims(file_space, &size, nullptr);
  if (index >= size) {
    const hsize_t new_size = index + 1;
    check(H5Dset_extent(s.cases, &new_size), "extend /cases");
    file_space = Handle(H5Dget_space(s.cases), H5Sclose, "get /cases space");
  }
  const hsize_t start = index, count = 1;
  check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, &start, nullptr, &count, nullptr), "select row");
  Handle memory_space(H5Screate_simple(1, &count, nullptr), H5Sclose, "create row space");
  std::vector<unsigned char> buffer(s.row_layout->size);
  s.row_layout->pack(row, buffer.data());  // points into `row`, which outlives the write
  check(H5Dwrite(s.cases, s.row_type, memory_space, file_space, H5P_DEFAULT, buffer.data()), "write row");
  s.flush();
}

void ArchiveWriter::write_case(std::size_t index, const CaseRow& row_in, const shear::CaseParameters& p,
                               const shear::CaseResult& result, RowWrite row_write) {
  State& s = *state_;
  CaseRow row = row_in;
  row.status = CaseStatus::Done;
  if (H5Lexists(s.case_group, row.case_id.c_str(), H5P_DEFAULT) > 0) {
    check(H5Ldelete(s.case_group, row.case_id.c_str(), H5P_DEFAULT), "replace case group");
  }
  {
    const NewObjects a;
    Handle group(H5Gcreate2(s.case_group, row.case_id.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                 "create case group");
    write_parameter_attributes(group, p, a);
    a.string(group, "status", status_name(row.status));
    a.string(group, "message", row.message);
    a.number<std::int64_t>(group, "n_particles", row.n_particles);
    a.number<std::int64_t>(group, "steps", row.steps);
    a.number(group, "wall_s", row.wall_s);
    a.number(group, "tau_peak_pa", row.tau_peak_pa);
    a.number(group, "tau_steady_pa", row.tau_steady_pa);
    a.number(group, "sigma_steady_pa", row.sigma_steady_pa);
    a.number(group, "force_ratio_steady", row.force_ratio_steady);
    a.number(group, "time_step_s", result.time_step_s);
    a.number(group, "rayleigh_time_s", result.rayleigh_time_s);
    a.number<std::int64_t>(group, "settled", result.settled);
    a.number<std::int64_t>(group, "consolidated", result.consolidated);
    a.number(group, "lid_rise_m", result.lid_rise_m);
    a.number(group, "lid_force_jitter", result.lid_force_jitter);
    a.number<std::int64_t>(group, "steady", result.steady);
    a.number(group, "force_ratio_drift", result.force_ratio_drift);
    a.number(group, "force_ratio_drift_se", result.force_ratio_drift_se);
    a.number(group, "lid_drift_dp", result.lid_drift_dp);
    a.number<std::int64_t>(group, "peak_at_end", result.peak_at_end);
    a.number(group, "inertial_number", result.inertial_number);
    for (const auto& [name, timing] :
         {std::pair{"settle", &result.settle_timing}, std::pair{"consolidation", &result.consolidation_timing},
          std::pair{"shear", &result.shear_timing}}) {
      a.number(group, (std::string(name) + "_ns_per_particle_step").c_str(), timing->ns_per_particle_step());
    }
    write_phase(group, result.shear, true, a);
    for (const auto& [name, series] :
         {std::pair{"settle", &result.settle}, std::pair{"consolidation", &result.consolidation}}) {
      Handle sub(H5Gcreate2(group, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, "create phase group");
      write_phase(sub, *series, false, a);
    }
    // Shear to failure: failure/<k>/ per stage, its series and its yield point.
    if (!result.failure.empty()) {
      Handle failure(H5Gcreate2(group, "failure", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                     "create failure group");
      a.number(failure, "ns_per_particle_step", result.failure_timing.ns_per_particle_step());
      for (std::size_t k = 0; k < result.failure.size(); ++k) {
        Handle stage(H5Gcreate2(failure, failure_stage_name(k).c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                     H5Gclose, "create failure stage group");
        const shear::YieldPoint& y = result.yield_points[k];
        a.number(stage, "sigma_set_pa", y.sigma_set_pa);
        a.number(stage, "yield_sigma_pa", y.sigma_pa);
        a.number(stage, "yield_tau_pa", y.tau_pa);
        a.number(stage, "yield_force_ratio", y.force_ratio);
        a.number(stage, "yield_displacement_m", y.displacement_m);
        a.number<std::int64_t>(stage, "peak_passed", y.peak_passed);
        write_phase(stage, result.failure[k], true, a);
      }
    }
    // The final packing: optional (results from before it existed, synthetic ones).
    if (result.final_packing.size() > 0) write_final_packing(group, result.final_packing, a);
  }
  if (row_write == RowWrite::Later) return s.check_written();
  s.flush();
  write_row(index, row);
}

void ArchiveWriter::copy_case_from(const std::string& source_path, const std::string& id) {
  State& s = *state_;
  Handle source(H5Fopen(source_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open a shard archive");
  if (H5Lexists(s.case_group, id.c_str(), H5P_DEFAULT) > 0)
    check(H5Ldelete(s.case_group, id.c_str(), H5P_DEFAULT), "replace case");
  check(H5Ocopy(source, ("/case/" + id).c_str(), s.case_group, id.c_str(), H5P_DEFAULT, H5P_DEFAULT), "copy a case");
  // The dimension-scale attributes hold object references, which a copy into another
  // file zeroes (HDF5 1.10's H5O_COPY_EXPAND_REFERENCE_FLAG garbles the ones inside
  // DIMENSION_LIST's variable-length type): attach the scale again.
  Handle group(H5Gopen2(s.case_group, id.c_str(), H5P_DEFAULT), H5Gclose, "open the copied case");
  Handle displacement(H5Dopen2(group, kDisplacement, H5P_DEFAULT), H5Dclose, "open the displacement");
  if (H5Aexists(displacement, "REFERENCE_LIST") > 0)
    check(H5Adelete(displacement, "REFERENCE_LIST"), "reset the scale");
  for (const auto& c : kSeriesColumns) {
    if (std::strcmp(c.name, kDisplacement) == 0 || H5Lexists(group, c.name, H5P_DEFAULT) <= 0) continue;
    Handle d(H5Dopen2(group, c.name, H5P_DEFAULT), H5Dclose, "open a copied series");
    if (H5Aexists(d, "DIMENSION_LIST") > 0) check(H5Adelete(d, "DIMENSION_LIST"), "reset the scale");
    check(H5DSattach_scale(d, displacement, 0), "attach the displacement scale");
  }
  s.check_written();
}

void check_continuable(const ArchiveReader& reader) {
  if (reader.format_version() == kArchiveFormatVersion) return;
  throw InputError(reader.path(), 0,
                   "is an archive of format version " + std::to_string(reader.format_version()) + " (" +
                       reader.creator() + "): summary and plot read it, but only version " +
                       std::to_string(kArchiveFormatVersion) +
                       " archives are continued (--resume) or merged; run the sweep into a new archive");
}

void merge_archives(const std::string& output, const std::vector<std::string>& inputs, bool overwrite) {
  if (inputs.empty()) throw InputError("merge", 0, "no input archives");
  if (std::filesystem::exists(output) && !overwrite) {
    throw InputError(output, 0, "exists already; use --force to replace it");
  }
  check_output_path(output);
  std::string config;
  ArchiveLayout layout;
  std::map<std::string, std::pair<CaseRow, std::string>> rows;  // case id -> row, file holding its data
  for (const auto& path : inputs) {
    const ArchiveReader reader(path);
    check_continuable(reader);
    if (&path == &inputs.front()) {
      config = reader.config_text();
      layout = reader.layout();
    } else if (const auto d = config::first_config_difference(config, reader.config_text())) {
      throw InputError(path, 0,
                       "is not a shard of the same sweep as " + inputs.front() + ": " + d->key + " is " + d->first +
                           " there, " + d->second + " here");
    } else if (reader.layout().parameter_columns != layout.parameter_columns) {
      throw InputError(path, 0,
                       "is not a shard of the same sweep as " + inputs.front() + " (its table has other columns)");
    }
    for (const auto& row : reader.rows()) {
      auto [it, inserted] = rows.try_emplace(row.case_id, row, path);
      if (inserted) continue;
      if (row.status == CaseStatus::Done && it->second.first.status == CaseStatus::Done) {
        throw InputError(path, 0, "case " + row.case_id + " is done in " + it->second.second + " too: shards overlap");
      }
      if (row.status == CaseStatus::Done ||
          (row.status == CaseStatus::Failed && it->second.first.status != CaseStatus::Done)) {
        it->second = {row, path};
      }
    }
  }
  std::vector<CaseRow> merged;
  for (const auto& [id, entry] : rows) merged.push_back(entry.first);  // std::map: in case-id order
  const std::string partial = output + ".partial";
  try {
    auto writer = ArchiveWriter::create(partial, config, layout, merged, true);
    for (std::size_t k = 0; k < merged.size(); ++k) {
      if (merged[k].status == CaseStatus::Done)
        writer.copy_case_from(rows.at(merged[k].case_id).second, merged[k].case_id);
    }
    writer.close();
    std::filesystem::rename(partial, output);
  } catch (...) {
    std::filesystem::remove(partial);
    throw;
  }
}

void ArchiveWriter::close() {
  if (!state_) return;
  const std::unique_ptr<State> s = std::move(state_);  // closed, whatever happens below
  s->row_type.reset();
  s->case_group.reset();
  s->cases.reset();
  if (s->file.get() < 0) return;
  const bool flushed = H5Fflush(s->file, H5F_SCOPE_GLOBAL) >= 0;
  const bool closed = H5Fclose(s->file.release()) >= 0;
  s->check_written();
  if (!flushed || !closed) throw std::runtime_error(s->path + ": cannot write: HDF5 could not close the file");
}

const std::vector<double>* SeriesData::find(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (names[k] == name) return &columns[k];
  }
  return nullptr;
}

ArchiveReader::ArchiveReader(const std::string& path, Rows rows) : path_(path) {
  silence_hdf5_errors();
  if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "no such archive file");
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw InputError(path, 0, "not an HDF5 file, or a truncated one");
  }
  file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file_ < 0) throw InputError(path, 0, "cannot open the HDF5 file (truncated or damaged?)");
  const auto file = static_cast<hid_t>(file_);
  const std::string format = read_string_attribute(file, "format");
  if (format != kArchiveFormat) {
    H5Fclose(file);
    file_ = -1;
    throw InputError(path, 0, "not a cofsweep archive (root attribute format is '" + format + "')");
  }
  const long long version = read_integer_attribute(file, "format_version", -1);
  if (version < 1 || version > kArchiveFormatVersion) {
    H5Fclose(file);
    file_ = -1;
    throw InputError(path, 0,
                     "archive format version " + std::to_string(version) +
                         " is not supported (this cofsweep reads versions 1 to " +
                         std::to_string(kArchiveFormatVersion) + ")");
  }
  format_version_ = static_cast<int>(version);
  config_text_ = read_string_attribute(file, "config");
  creator_ = read_string_attribute(file, "creator");
  created_utc_ = read_string_attribute(file, "created_utc");
  try {
    Handle cases(H5Dopen2(file, "cases", H5P_DEFAULT), H5Dclose, "open /cases");
    Handle type(H5Dget_type(cases), H5Tclose, "get /cases type");
    const int n_members = H5Tget_nmembers(type);
    std::vector<bool> stored_as_text;
    for (int m = 0; m < n_members; ++m) {
      char* name = H5Tget_member_name(type, static_cast<unsigned>(m));
      const std::string member = name;
      H5free_memory(name);
      if (std::find(result_columns().begin(), result_columns().end(), member) != result_columns().end()) continue;
      const H5T_class_t member_class = H5Tget_member_class(type, static_cast<unsigned>(m));
      layout_.parameter_columns.push_back(member);
      layout_.integer_columns.push_back(member_class == H5T_INTEGER);
      stored_as_text.push_back(member_class == H5T_STRING);
      // Before format 4 a text parameter was stored as 0: it is still a text column,
      // read from the cases' attributes below.
      layout_.text_columns.push_back(member_class == H5T_STRING ||
                                     (format_version_ < 4 && is_text_param(find_param(member))));
    }
    if (rows == Rows::Skip) return;
    // Every number read as a double, text as text.
    const RowLayout row_layout(format_version_, layout_.parameter_columns.size(), {}, stored_as_text);
    Handle memory_type = row_layout.type(layout_);
    Handle space(H5Dget_space(cases), H5Sclose, "get /cases space");
    hsize_t n = 0;
    H5Sget_simple_extent_dims(space, &n, nullptr);
    std::vector<unsigned char> buffer(row_layout.size * n);
    if (n > 0) check(H5Dread(cases, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()), "read /cases");
    for (hsize_t k = 0; k < n; ++k) rows_.push_back(row_layout.unpack(buffer.data() + k * row_layout.size));
    if (n > 0 && format_version_ != 1) reclaim_strings(memory_type, space, buffer.data());
    read_old_text_parameters(file, stored_as_text);
  } catch (const std::runtime_error& e) {
    H5Fclose(file);
    file_ = -1;
    throw InputError(path, 0, std::string("damaged archive: ") + e.what());
  }
}

// A text column of an archive before format 4 holds 0: its values are the /case/<id>
// attribute of the parameter's key, where the case has a group (a pending case of such an
// archive shows an empty text).
void ArchiveReader::read_old_text_parameters(std::int64_t file_id, const std::vector<bool>& stored_as_text) {
  const auto file = static_cast<hid_t>(file_id);
  for (std::size_t k = 0; k < layout_.parameter_columns.size(); ++k) {
    if (!layout_.is_text(k) || stored_as_text[k]) continue;
    const ParamSpec* spec = find_param(layout_.parameter_columns[k]);
    for (CaseRow& row : rows_) {
      row.parameters[k] = std::numeric_limits<double>::quiet_NaN();
      const std::string group = "/case/" + row.case_id;
      if (H5Lexists(file, "/case", H5P_DEFAULT) <= 0 || H5Lexists(file, group.c_str(), H5P_DEFAULT) <= 0) continue;
      Handle g(H5Gopen2(file, group.c_str(), H5P_DEFAULT), H5Gclose, "open a case group");
      if (H5Aexists(g, spec->key.c_str()) > 0) row.texts[k] = read_string_attribute(g, spec->key.c_str());
    }
  }
}

ArchiveReader::~ArchiveReader() {
  if (file_ >= 0) H5Fclose(static_cast<hid_t>(file_));
}

std::string failure_stage_name(std::size_t stage) {
  std::string digits = std::to_string(stage);
  return digits.size() < 3 ? std::string(3 - digits.size(), '0') + digits : digits;
}

std::vector<shear::YieldPoint> ArchiveReader::read_yield_points(const std::string& case_id) const {
  const auto file = static_cast<hid_t>(file_);
  const std::string path = "/case/" + case_id + "/failure";
  std::vector<shear::YieldPoint> points;
  if (H5Lexists(file, ("/case/" + case_id).c_str(), H5P_DEFAULT) <= 0) {
    throw InputError(path_, 0, "no case '" + case_id + "' in the archive");
  }
  if (H5Lexists(file, path.c_str(), H5P_DEFAULT) <= 0) return points;
  Handle failure(H5Gopen2(file, path.c_str(), H5P_DEFAULT), H5Gclose, "open failure group");
  for (std::size_t k = 0;; ++k) {
    const std::string name = failure_stage_name(k);
    if (H5Lexists(failure, name.c_str(), H5P_DEFAULT) <= 0) break;
    Handle stage(H5Gopen2(failure, name.c_str(), H5P_DEFAULT), H5Gclose, "open failure stage");
    auto number = [&](const char* attribute) {
      double v = 0;
      Handle a(H5Aopen(stage, attribute, H5P_DEFAULT), H5Aclose, "open a yield attribute");
      check(H5Aread(a, H5T_NATIVE_DOUBLE, &v), "read a yield attribute");
      return v;
    };
    points.push_back({.sigma_set_pa = number("sigma_set_pa"),
                      .sigma_pa = number("yield_sigma_pa"),
                      .tau_pa = number("yield_tau_pa"),
                      .force_ratio = number("yield_force_ratio"),
                      .displacement_m = number("yield_displacement_m"),
                      .peak_passed = number("peak_passed") != 0});
  }
  return points;
}

std::optional<shear::ParticlePacking> ArchiveReader::read_final_packing(const std::string& case_id) const {
  const auto file = static_cast<hid_t>(file_);
  if (H5Lexists(file, "/case", H5P_DEFAULT) <= 0 || H5Lexists(file, ("/case/" + case_id).c_str(), H5P_DEFAULT) <= 0) {
    throw InputError(path_, 0, "no case '" + case_id + "' in the archive");
  }
  const std::string path = "/case/" + case_id + "/final_packing";
  if (H5Lexists(file, path.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
  Handle group(H5Gopen2(file, path.c_str(), H5P_DEFAULT), H5Gclose, "open final_packing");
  shear::ParticlePacking f;
  {
    Handle a(H5Aopen(group, "time_s", H5P_DEFAULT), H5Aclose, "open time_s");
    check(H5Aread(a, H5T_NATIVE_DOUBLE, &f.time_s), "read time_s");
  }
  std::size_t n = 0;
  auto read = [&](const char* name, hid_t memory_type, auto& values, std::size_t columns) {
    Handle dataset(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose, "open a final_packing dataset");
    Handle space(H5Dget_space(dataset), H5Sclose, "get dataset space");
    hsize_t dims[2] = {0, 1};
    const int rank = H5Sget_simple_extent_ndims(space);
    if (rank < 1 || rank > 2) throw InputError(path_, 0, path + "/" + name + " is not a 1-D or 2-D dataset");
    H5Sget_simple_extent_dims(space, dims, nullptr);
    const std::size_t cols = rank == 2 ? dims[1] : 1;
    if (cols != columns || (n > 0 && dims[0] != n)) {
      throw InputError(path_, 0, path + "/" + name + " does not have the shape of the other final_packing datasets");
    }
    n = dims[0];
    values.resize(n * columns);
    if (n > 0) check(H5Dread(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "read dataset");
  };
  read("radius_m", H5T_NATIVE_DOUBLE, f.radius_m, 1);
  read("id", H5T_NATIVE_UINT32, f.id, 1);
  read("position_m", H5T_NATIVE_DOUBLE, f.position_m, 3);
  read("velocity_m_s", H5T_NATIVE_DOUBLE, f.velocity_m_s, 3);
  read("angular_velocity_rad_s", H5T_NATIVE_DOUBLE, f.angular_velocity_rad_s, 3);
  return f;
}

SeriesData ArchiveReader::read_series(const std::string& case_id, const std::string& phase) const {
  const auto file = static_cast<hid_t>(file_);
  const std::string group_path = "/case/" + case_id + (phase == "shear" ? "" : "/" + phase);
  SeriesData out;
  if (H5Lexists(file, "/case", H5P_DEFAULT) <= 0 || H5Lexists(file, ("/case/" + case_id).c_str(), H5P_DEFAULT) <= 0) {
    throw InputError(path_, 0, "no case '" + case_id + "' in the archive");
  }
  Handle group(H5Gopen2(file, group_path.c_str(), H5P_DEFAULT), H5Gclose, "open case group");
  for (const auto& c : kSeriesColumns) {
    if (H5Lexists(group, c.name, H5P_DEFAULT) <= 0) continue;
    Handle dataset(H5Dopen2(group, c.name, H5P_DEFAULT), H5Dclose, "open dataset");
    Handle space(H5Dget_space(dataset), H5Sclose, "get dataset space");
    hsize_t n = 0;
    H5Sget_simple_extent_dims(space, &n, nullptr);
    std::vector<double> values(n);
    if (n > 0) check(H5Dread(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "read dataset");
    out.names.emplace_back(c.name);
    out.columns.push_back(std::move(values));
  }
  return out;
}

namespace {

void write_result_group(hid_t parent, const ResultGroup& g, const NewObjects& a) {
  if (H5Lexists(parent, g.name.c_str(), H5P_DEFAULT) > 0)
    check(H5Ldelete(parent, g.name.c_str(), H5P_DEFAULT), "replace group");
  Handle group(H5Gcreate2(parent, g.name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, "create group");
  for (const auto& [name, value] : g.numbers) a.number(group, name.c_str(), value);
  for (const auto& [name, value] : g.texts) a.string(group, name.c_str(), value);
  for (const auto& d : g.datasets) {
    const hsize_t rows = d.columns ? d.values.size() / d.columns : d.values.size();
    const hsize_t dims[2] = {rows, d.columns};
    Handle space(H5Screate_simple(d.columns ? 2 : 1, dims, nullptr), H5Sclose, "create dataspace");
    Handle dataset(H5Dcreate2(group, d.name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Dclose, "create dataset");
    if (!d.values.empty()) {
      check(H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.values.data()), "write dataset");
    }
    a.string(dataset, "unit", d.unit);
  }
  for (const auto& sub : g.groups) write_result_group(group, sub, a);
}

herr_t collect_attribute_name(hid_t, const char* name, const H5A_info_t*, void* names) {
  static_cast<std::vector<std::string>*>(names)->push_back(name);
  return 0;
}

ResultGroup read_group(hid_t group, const std::string& name) {
  ResultGroup g{.name = name};
  std::vector<std::string> attributes;
  hsize_t at = 0;
  check(H5Aiterate2(group, H5_INDEX_NAME, H5_ITER_INC, &at, collect_attribute_name, &attributes), "list attributes");
  for (const auto& a : attributes) {
    Handle attr(H5Aopen(group, a.c_str(), H5P_DEFAULT), H5Aclose, "open attribute");
    Handle type(H5Aget_type(attr), H5Tclose, "get attribute type");
    const H5T_class_t cls = H5Tget_class(type);
    if (cls == H5T_STRING) {
      g.texts.emplace_back(a, read_string_attribute(group, a.c_str()));
    } else if (cls == H5T_FLOAT || cls == H5T_INTEGER) {
      double v = 0;
      check(H5Aread(attr, H5T_NATIVE_DOUBLE, &v), "read attribute");
      g.numbers.emplace_back(a, v);
    }
  }
  H5G_info_t info;
  check(H5Gget_info(group, &info), "read group info");
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t length = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (length < 0) throw std::runtime_error("HDF5: cannot read a link name");
    std::string child(static_cast<std::size_t>(length) + 1, '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, child.data(), child.size(), H5P_DEFAULT);
    child.resize(static_cast<std::size_t>(length));
    Handle object(H5Oopen(group, child.c_str(), H5P_DEFAULT), H5Oclose, "open object");
    if (H5Iget_type(object) == H5I_GROUP) {
      g.groups.push_back(read_group(object, child));
    } else if (H5Iget_type(object) == H5I_DATASET) {
      Handle space(H5Dget_space(object), H5Sclose, "get dataspace");
      const int rank = H5Sget_simple_extent_ndims(space);
      if (rank < 1 || rank > 2) continue;
      hsize_t dims[2] = {0, 0};
      H5Sget_simple_extent_dims(space, dims, nullptr);
      ResultGroup::Dataset d{.name = child, .unit = read_string_attribute(object, "unit")};
      d.columns = rank == 2 ? dims[1] : 0;
      d.values.resize(rank == 2 ? dims[0] * dims[1] : dims[0]);
      if (!d.values.empty()) {
        check(H5Dread(object, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.values.data()), "read dataset");
      }
      g.datasets.push_back(std::move(d));
    }
  }
  return g;
}

}  // namespace

std::optional<ResultGroup> read_result_group(const std::string& archive_path, const std::string& name) {
  silence_hdf5_errors();
  Handle file(H5Fopen(archive_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open the archive");
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
  Handle group(H5Gopen2(file, name.c_str(), H5P_DEFAULT), H5Gclose, "open a result group");
  return read_group(group, name);
}

void add_result_group(const std::string& archive_path, const ResultGroup& group) {
  const std::string partial = archive_path + ".partial-" + std::to_string(::getpid());
  std::filesystem::copy_file(archive_path, partial, std::filesystem::copy_options::overwrite_existing);
  try {
    {
      Handle file(H5Fopen(partial.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, "open the archive copy");
      const NewObjects a;
      write_result_group(file, group, a);
      check(H5Fflush(file, H5F_SCOPE_GLOBAL), "flush the archive copy");
    }
    std::filesystem::rename(partial, archive_path);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(partial, ignored);
    throw;
  }
}

shear::CaseParameters case_parameters(const ArchiveReader& reader, const CaseRow& row) {
  shear::CaseParameters p = config::base_case_of_config_text(reader.config_text(), reader.path());
  const auto& columns = reader.layout().parameter_columns;
  for (std::size_t c = 0; c < columns.size() && c < row.parameters.size(); ++c) {
    const config::ParamSpec* spec = config::find_param(columns[c]);
    if (!spec) continue;  // a column of another version's schema
    const bool text = c < row.texts.size() && !row.texts[c].empty();
    const double v = row.parameters[c];
    const std::string value = text                                      ? row.texts[c]
                              : spec->type == config::ParamType::Integer ? std::to_string(static_cast<long long>(v))
                              : spec->type == config::ParamType::Boolean ? std::string(v != 0 ? "true" : "false")
                                                                         : config::format_value(v);
    spec->set(p, config::parse_value_text(*spec, value, reader.path() + ", case " + row.case_id));
  }
  return p;
}

}  // namespace cofsweep::store
