// The archive contract of docs/formats.md ("Ensemble archive"): written, read back, refused when it is
// not ours, another version or truncated; the sweep archive's spare kept a byte-for-byte
// copy of the archive by the ranges each commit wrote.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <hdf5_hl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <thread>

#include "common/input_error.h"
#include "config/sweep_config.h"
#include "store/archive.h"
#include "store/sweep_archive.h"
#include "test_files.h"

namespace cofsweep::store {
namespace {

// One folder for the archives of this test program, removed when it ends.
std::filesystem::path temp_path(const std::string& name) {
  static const test::TempDir folder("archive-tests");
  return folder / (name + ".h5");
}

shear::CaseResult fake_result(int n) {
  shear::CaseResult r;
  for (shear::PhaseSeries* s : {&r.settle, &r.consolidation, &r.shear}) {
    for (int k = 0; k < n; ++k) {
      s->time_s.push_back(1e-3 * k);
      s->displacement_m.push_back(1e-5 * k);
      s->shear_force_n.push_back(0.1 + k);
      s->shear_stress_pa.push_back(1000.0 + k);
      s->contact_area_m2.push_back(7.8e-5);
      s->normal_force_n.push_back(0.15);
      s->normal_stress_pa.push_back(2000.0);
      s->lid_position_m.push_back(0.005);
      s->kinetic_energy_j.push_back(1e-7);
      s->particle_count.push_back(3342);
    }
  }
  r.n_particles = 3342;
  r.steps = 1234;
  return r;
}

std::string string_attribute(hid_t object, const char* name) {
  hid_t attr = H5Aopen(object, name, H5P_DEFAULT);
  hid_t type = H5Aget_type(attr);
  char* value = nullptr;
  H5Aread(attr, type, &value);
  std::string s = value;
  H5free_memory(value);
  H5Tclose(type);
  H5Aclose(attr);
  return s;
}

TEST(Archive, WrittenCaseReadsBackWithUnitsAndAttributes) {
  const auto path = temp_path("roundtrip");
  std::filesystem::remove(path);
  const ArchiveLayout layout = standard_layout({"contact.restitution"});
  ASSERT_EQ(layout.parameter_columns.back(), "e");
  shear::CaseParameters p;
  p.particle_particle.sliding_friction = 0.25;
  std::vector<CaseRow> rows(2);
  rows[0].case_id = "000000";
  rows[1].case_id = "000001";
  for (auto& r : rows) r.parameters = parameter_values(layout, p);
  {
    auto writer = ArchiveWriter::create(path.string(), "[contact]\nsliding_friction = 0.25\n", layout, rows);
    CaseRow done = rows[1];
    done.n_particles = 3342;
    done.tau_steady_pa = 1234.5;
    writer.write_case(1, done, p, fake_result(50));
    CaseRow failed = rows[0];
    failed.status = CaseStatus::Failed;
    failed.message = "diverged";
    writer.write_row(0, failed);
  }
  const ArchiveReader reader(path.string());
  EXPECT_EQ(reader.config_text(), "[contact]\nsliding_friction = 0.25\n");
  ASSERT_EQ(reader.rows().size(), 2u);
  EXPECT_EQ(reader.rows()[0].status, CaseStatus::Failed);
  EXPECT_EQ(reader.rows()[0].message, "diverged");
  EXPECT_EQ(reader.rows()[1].status, CaseStatus::Done);
  EXPECT_EQ(reader.rows()[1].tau_steady_pa, 1234.5);
  EXPECT_EQ(reader.rows()[1].parameters[0], 0.25);  // mu is the first column
  EXPECT_EQ(reader.layout().parameter_columns, layout.parameter_columns);
  const SeriesData shear = reader.read_series("000001");
  ASSERT_NE(shear.find("shear_stress_pa"), nullptr);
  EXPECT_EQ(shear.find("shear_stress_pa")->size(), 50u);
  EXPECT_EQ((*shear.find("shear_stress_pa"))[3], 1003.0);
  EXPECT_EQ(reader.read_series("000001", "consolidation").find("time_s")->size(), 50u);
  EXPECT_THROW(reader.read_series("000000"), InputError) << "a failed case has no data";

  // Plain HDF5 view: units on every dataset, parameters as attributes.
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  EXPECT_EQ(string_attribute(file, "format"), "cofsweep-archive");
  hid_t dataset = H5Dopen2(file, "/case/000001/normal_stress_pa", H5P_DEFAULT);
  EXPECT_EQ(string_attribute(dataset, "unit"), "Pa");
  H5Dclose(dataset);
  hid_t group = H5Gopen2(file, "/case/000001", H5P_DEFAULT);
  double mu = 0;
  hid_t attr = H5Aopen(group, "contact.sliding_friction", H5P_DEFAULT);
  H5Aread(attr, H5T_NATIVE_DOUBLE, &mu);
  EXPECT_EQ(mu, 0.25);
  H5Aclose(attr);
  H5Gclose(group);
  H5Fclose(file);
  std::filesystem::remove(path);
}

// The final packing goes through the journal (Boost.Serialization, as it crosses MPI)
// into /case/<id>/final_packing; a case without one has no group and reads as none.
TEST(Archive, FinalPackingGoesThroughTheJournalAndIsOptional) {
  const auto path = temp_path("final-packing");
  std::filesystem::remove(path);
  const ArchiveLayout layout = standard_layout();
  shear::CaseParameters p;
  std::vector<CaseRow> rows(2);
  rows[0].case_id = "000000";
  rows[1].case_id = "000001";
  for (auto& r : rows) r.parameters = parameter_values(layout, p);
  shear::CaseResult with = fake_result(5);
  shear::ParticlePacking& f = with.final_packing;
  f.time_s = 0.125;
  for (std::uint32_t i = 0; i < 7; ++i) {
    const double x = 0.1 * i;
    f.id.push_back(10 + i);
    f.radius_m.push_back(2.5e-4 + 1e-6 * i);
    f.position_m.insert(f.position_m.end(), {x, -x, 1e-3 * i});
    f.velocity_m_s.insert(f.velocity_m_s.end(), {1e-3, 2e-3 * i, -3e-3});
    f.angular_velocity_rad_s.insert(f.angular_velocity_rad_s.end(), {i + 0.5, 0.0, -1.0 * i});
  }
  {
    auto archive = SweepArchive::create(path.string(), "", layout, rows, false, 1e9);
    CaseRow done = rows[0];
    set_result_scalars(done, with);
    archive.record_done(0, done, p, with);
    done = rows[1];
    archive.record_done(1, done, p, fake_result(5));
  }
  const ArchiveReader reader(path.string());
  const std::optional<shear::ParticlePacking> back = reader.read_final_packing("000000");
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->time_s, f.time_s);
  EXPECT_EQ(back->id, f.id);
  EXPECT_EQ(back->radius_m, f.radius_m);
  EXPECT_EQ(back->position_m, f.position_m);
  EXPECT_EQ(back->velocity_m_s, f.velocity_m_s);
  EXPECT_EQ(back->angular_velocity_rad_s, f.angular_velocity_rad_s);
  EXPECT_FALSE(reader.read_final_packing("000001").has_value());
  EXPECT_THROW((void)reader.read_final_packing("000007"), InputError);

  // Plain HDF5: n x 3 positions with a unit.
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t dataset = H5Dopen2(file, "/case/000000/final_packing/position_m", H5P_DEFAULT);
  ASSERT_GE(dataset, 0);
  hid_t space = H5Dget_space(dataset);
  hsize_t dims[2] = {0, 0};
  ASSERT_EQ(H5Sget_simple_extent_ndims(space), 2);
  H5Sget_simple_extent_dims(space, dims, nullptr);
  EXPECT_EQ(dims[0], 7u);
  EXPECT_EQ(dims[1], 3u);
  EXPECT_EQ(string_attribute(dataset, "unit"), "m");
  H5Sclose(space);
  H5Dclose(dataset);
  H5Fclose(file);
  std::filesystem::remove(path);
}

// What add_result_group writes (the fit's /fit), read_result_group reads back: numbers,
// texts, 1-D and 2-D datasets with their units, subgroups; nothing for a missing group.
TEST(Archive, ResultGroupReadsBackAsWritten) {
  const auto path = temp_path("result-group");
  { auto w = ArchiveWriter::create(path.string(), "", standard_layout(), {}, true); }
  EXPECT_FALSE(read_result_group(path.string(), "fit").has_value());
  ResultGroup g{.name = "fit"};
  g.numbers = {{"mu", 0.24}, {"n_points", 7}};
  g.texts = {{"features", "a; b"}};
  g.datasets.push_back({.name = "simulated", .unit = "1", .values = {1, 2, 3, 4, 5, 6}, .columns = 3});
  g.groups.push_back({.name = "posterior_mu"});
  g.groups.back().datasets.push_back({.name = "theta", .unit = "1", .values = {0.1, 0.2}});
  add_result_group(path.string(), g);
  const std::optional<ResultGroup> r = read_result_group(path.string(), "fit");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->numbers, (std::vector<std::pair<std::string, double>>{{"mu", 0.24}, {"n_points", 7}}));
  EXPECT_EQ(r->texts, g.texts);
  ASSERT_EQ(r->datasets.size(), 1u);
  EXPECT_EQ(r->datasets[0].values, g.datasets[0].values);
  EXPECT_EQ(r->datasets[0].columns, 3u);
  EXPECT_EQ(r->datasets[0].unit, "1");
  ASSERT_EQ(r->groups.size(), 1u);
  EXPECT_EQ(r->groups[0].name, "posterior_mu");
  EXPECT_EQ(r->groups[0].datasets[0].values, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(r->groups[0].datasets[0].columns, 0u);
}

TEST(Archive, ExistingFileIsNotOverwrittenWithoutForce) {
  const auto path = temp_path("exists");
  std::ofstream(path) << "precious";
  EXPECT_THROW(ArchiveWriter::create(path.string(), "", standard_layout(), {}), InputError);
  std::ifstream in(path);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
  std::filesystem::remove(path);
}

TEST(Archive, ReaderRefusesForeignVersionedAndTruncatedFiles) {
  const auto text = temp_path("text");
  std::ofstream(text) << "not hdf5 at all\n";
  EXPECT_THROW(ArchiveReader r(text.string()), InputError);

  const auto foreign = temp_path("foreign");
  hid_t f = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Fclose(f);
  try {
    ArchiveReader r(foreign.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a cofsweep archive"), std::string::npos);
  }

  const auto versioned = temp_path("versioned");
  { auto w = ArchiveWriter::create(versioned.string(), "", standard_layout(), {}, true); }
  f = H5Fopen(versioned.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t attr = H5Aopen(f, "format_version", H5P_DEFAULT);
  const long long unknown = 99;
  H5Awrite(attr, H5T_NATIVE_LLONG, &unknown);
  H5Aclose(attr);
  H5Fclose(f);
  try {
    ArchiveReader r(versioned.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version 99 is not supported (this cofsweep reads versions 1 to 4)"),
              std::string::npos)
        << e.what();
  }

  const auto truncated = temp_path("truncated");
  {
    CaseRow row;
    row.case_id = "000000";
    auto w = ArchiveWriter::create(truncated.string(), "", standard_layout(), {row}, true);
    w.write_case(0, row, shear::CaseParameters{}, fake_result(2000));
  }
  std::filesystem::resize_file(truncated, std::filesystem::file_size(truncated) / 2);
  EXPECT_THROW(ArchiveReader r(truncated.string()), InputError);
  for (const auto& p : {text, foreign, versioned, truncated}) std::filesystem::remove(p);
}

// What pandas, h5py and h5dump see without cofsweep (docs/formats.md, versions 2 and 3):
// text as variable-length UTF-8 (no length limit, no padding), integer parameters and
// counts as int64, the shear series with the displacement as their dimension scale.
TEST(Archive, Version4HasUtf8TextIntegerCountsAndTheDisplacementAsScale) {
  const auto path = temp_path("v2");
  const ArchiveLayout layout = standard_layout({"fill.particle_count"});
  std::vector<CaseRow> rows(1);
  rows[0].case_id = "000000";
  rows[0].parameters = parameter_values(layout, shear::CaseParameters{});
  const std::string long_message(400, 'x');
  {
    auto writer = ArchiveWriter::create(path.string(), "", layout, rows, true);
    CaseRow row = rows[0];
    row.message = "µ = 0.2: " + long_message;  // UTF-8, and longer than version 1's 255 bytes
    row.force_ratio_drift = 0.07;
    row.force_ratio_drift_se = 0.031;  // version 3's column
    writer.write_case(0, row, shear::CaseParameters{}, fake_result(60));
    writer.close();
  }
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  long long version = 0;
  const hid_t version_attr = H5Aopen(file, "format_version", H5P_DEFAULT);
  H5Aread(version_attr, H5T_NATIVE_LLONG, &version);
  H5Aclose(version_attr);
  EXPECT_EQ(version, 4);
  const hid_t cases = H5Dopen2(file, "cases", H5P_DEFAULT);
  const hid_t type = H5Dget_type(cases);
  auto member = [&](const char* name) {
    return H5Tget_member_type(type, static_cast<unsigned>(H5Tget_member_index(type, name)));
  };
  for (const char* text : {"case_id", "status", "message"}) {
    const hid_t t = member(text);
    EXPECT_GT(H5Tis_variable_str(t), 0) << text;
    EXPECT_EQ(H5Tget_cset(t), H5T_CSET_UTF8) << text;
    H5Tclose(t);
  }
  for (const char* integer : {"seed", "fill.particle_count", "n_particles", "steps"}) {
    const hid_t t = member(integer);
    EXPECT_EQ(H5Tget_class(t), H5T_INTEGER) << integer;
    EXPECT_EQ(H5Tget_size(t), 8u) << integer;
    H5Tclose(t);
  }
  const hid_t mu = member("mu");
  EXPECT_EQ(H5Tget_class(mu), H5T_FLOAT);
  H5Tclose(mu);
  H5Tclose(type);
  H5Dclose(cases);
  const hid_t scale = H5Dopen2(file, "/case/000000/displacement_m", H5P_DEFAULT);
  EXPECT_GT(H5DSis_scale(scale), 0);
  for (const char* series : {"shear_stress_pa", "normal_stress_pa", "time_s", "particle_count"}) {
    const hid_t d = H5Dopen2(file, ("/case/000000/" + std::string(series)).c_str(), H5P_DEFAULT);
    EXPECT_GT(H5DSis_attached(d, scale, 0), 0) << series;
    H5Dclose(d);
  }
  H5Dclose(scale);
  for (const char* counts : {"/case/000000/particle_count", "/case/000000/settle/particle_count"}) {
    const hid_t d = H5Dopen2(file, counts, H5P_DEFAULT);
    const hid_t t = H5Dget_type(d);
    EXPECT_EQ(H5Tget_class(t), H5T_INTEGER) << counts;
    H5Tclose(t);
    H5Dclose(d);
  }
  H5Fclose(file);
  // And cofsweep reads it back as it wrote it.
  const ArchiveReader reader(path.string());
  EXPECT_EQ(reader.format_version(), 4);
  EXPECT_EQ(reader.rows()[0].message, "µ = 0.2: " + long_message);
  EXPECT_EQ(reader.rows()[0].force_ratio_drift, 0.07);
  EXPECT_EQ(reader.rows()[0].force_ratio_drift_se, 0.031);
  EXPECT_EQ(reader.rows()[0].parameters[6], 1.0) << "seed";
  EXPECT_EQ(reader.layout().integer_columns, layout.integer_columns);
  EXPECT_EQ(reader.read_series("000000").find("particle_count")->front(), 3342.0);
  std::filesystem::remove(path);
}

// Format 4: a text parameter (a sub-model's name) is a text column of /cases, read back
// by name, through a resume's journal too; and grouped by name.
TEST(Archive, Version4StoresTextParametersByName) {
  const auto path = temp_path("text-columns");
  const ArchiveLayout layout = standard_layout({"contact.rolling_model", "contact.cohesion_model"});
  ASSERT_EQ(layout.parameter_columns.back(), "cohesion_model");
  const std::size_t rolling = layout.parameter_columns.size() - 2, cohesion = rolling + 1;
  EXPECT_TRUE(layout.is_text(rolling));
  EXPECT_TRUE(layout.is_text(cohesion));
  EXPECT_FALSE(layout.is_text(0)) << "mu";
  std::vector<shear::CaseParameters> cases(3);
  cases[0].rolling_model = "none";
  cases[1].rolling_model = "epsd2";
  cases[2].rolling_model = "epsd2";
  cases[2].cohesion_model = "sjkr";
  std::vector<CaseRow> rows(3);
  for (std::size_t k = 0; k < 3; ++k) {
    rows[k].case_id = config::case_id(k);
    set_parameters(rows[k], layout, cases[k]);
  }
  EXPECT_EQ(rows[1].texts[rolling], "epsd2");
  EXPECT_TRUE(std::isnan(rows[1].parameters[rolling]));
  EXPECT_EQ(parameter_text(layout, rows[2], cohesion), "sjkr");
  EXPECT_EQ(parameter_text(layout, rows[2], 0), "0.2") << "a number as %g";
  {
    SweepArchive a = SweepArchive::create(path.string(), "[sweep]\n", layout, rows, true, 1e9);
    CaseRow done = rows[2];
    done.status = CaseStatus::Done;
    a.record_done(2, done, cases[2], fake_result(20));  // into the journal, then committed
  }
  const ArchiveReader reader(path.string());
  ASSERT_EQ(reader.rows().size(), 3u);
  EXPECT_EQ(reader.layout().text_columns, layout.text_columns);
  EXPECT_EQ(reader.rows()[0].texts[rolling], "none");
  EXPECT_EQ(reader.rows()[1].texts[rolling], "epsd2");
  EXPECT_EQ(reader.rows()[2].texts[rolling], "epsd2");
  EXPECT_EQ(reader.rows()[2].texts[cohesion], "sjkr");
  EXPECT_EQ(reader.rows()[2].status, CaseStatus::Done);
  const std::vector<std::vector<double>> keys = parameter_keys(reader.layout(), reader.rows());
  EXPECT_EQ(keys[0][rolling], 0.0);
  EXPECT_EQ(keys[1][rolling], 1.0);
  EXPECT_EQ(keys[2][rolling], 1.0) << "the same name, the same group key";
  EXPECT_EQ(keys[2][cohesion], 1.0);
  // h5py and h5dump see a variable-length UTF-8 string.
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t table = H5Dopen2(file, "cases", H5P_DEFAULT);
  const hid_t type = H5Dget_type(table);
  const hid_t t = H5Tget_member_type(type, static_cast<unsigned>(H5Tget_member_index(type, "rolling_model")));
  EXPECT_GT(H5Tis_variable_str(t), 0);
  EXPECT_EQ(H5Tget_cset(t), H5T_CSET_UTF8);
  H5Tclose(t);
  H5Tclose(type);
  H5Dclose(table);
  H5Fclose(file);
}

// A version 3 archive of a sweep over contact.rolling_model (tests/corpus/archive-v3-rolling.h5,
// the tiny sweep's cell with rolling_model none and epsd2, one seed, written by cofsweep at
// 933222b and compacted with h5repack) stored the model as 0 in /cases: its names come back
// from the cases' attributes; it is not continued.
TEST(Archive, Version3TextAxesComeBackFromTheCaseAttributes) {
  const std::string v3 = std::string(COFSWEEP_TEST_DATA_DIR) + "/../corpus/archive-v3-rolling.h5";
  const ArchiveReader reader(v3);
  EXPECT_EQ(reader.format_version(), 3);
  const auto& columns = reader.layout().parameter_columns;
  const std::size_t rolling = std::find(columns.begin(), columns.end(), "rolling_model") - columns.begin();
  ASSERT_LT(rolling, columns.size());
  EXPECT_TRUE(reader.layout().is_text(rolling));
  ASSERT_EQ(reader.rows().size(), 2u);
  EXPECT_EQ(reader.rows()[0].texts[rolling], "none");
  EXPECT_EQ(reader.rows()[1].texts[rolling], "epsd2");
  EXPECT_NEAR(reader.rows()[1].force_ratio_steady, 0.8181, 1e-4);  // as `summary` printed it then
  EXPECT_TRUE(std::isfinite(reader.rows()[1].force_ratio_drift_se));
  const auto copy = temp_path("v3-copy");
  std::filesystem::copy_file(v3, copy, std::filesystem::copy_options::overwrite_existing);
  try {
    SweepArchive::resume(copy.string(), reader.config_text(), 1e9);
    ADD_FAILURE() << "resumed a version 3 archive";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is an archive of format version 3"), std::string::npos) << e.what();
  }
  std::filesystem::remove(copy);
}

// A journal without its archive (the archive never completed: a disk that filled
// before it, in a run of an older cofsweep, or a file removed by hand): --resume makes the
// archive anew from the config and applies the journal, but only the journal of this
// sweep (each record the case the fresh row of its number describes).
TEST(SweepArchive, ResumeFromTheJournalAloneMakesTheArchiveAnew) {
  const std::string path = temp_path("journal-only").string();
  const ArchiveLayout layout = standard_layout({"contact.sliding_friction"});
  std::vector<CaseRow> rows(3);
  std::vector<shear::CaseParameters> cases(3);
  for (std::size_t k = 0; k < 3; ++k) {
    cases[k].particle_particle.sliding_friction = 0.1 * static_cast<double>(k + 1);
    rows[k].case_id = config::case_id(k);
    set_parameters(rows[k], layout, cases[k]);
  }
  const pid_t child = ::fork();
  if (child == 0) {  // two results journaled, then the process ends without a commit
    SweepArchive a = SweepArchive::create(path, "[sweep]\n", layout, rows, true, 1e9);
    for (const std::size_t k : {0u, 2u}) {
      CaseRow done = rows[k];
      done.status = CaseStatus::Done;
      set_result_scalars(done, fake_result(10));
      a.record_done(k, done, cases[k], fake_result(10));
    }
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(std::filesystem::exists(path + ".journal"));
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".spare");
  EXPECT_THROW(SweepArchive::resume(path, "[sweep]\n", 1e9), InputError) << "without the fresh rows: no archive";
  // Another sweep's rows: refused, and nothing written.
  SweepArchive::FreshArchive other{layout, rows};
  other.rows[2].parameters[0] = 0.5;
  try {
    SweepArchive::resume(path, "[sweep]\n", 1e9, &other);
    ADD_FAILURE() << "applied another sweep's journal";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("written by another sweep config"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  const SweepArchive::FreshArchive fresh{layout, rows};
  { SweepArchive a = SweepArchive::resume(path, "[sweep]\n", 1e9, &fresh); }
  const ArchiveReader reader(path);
  ASSERT_EQ(reader.rows().size(), 3u);
  EXPECT_EQ(reader.rows()[0].status, CaseStatus::Done);
  EXPECT_EQ(reader.rows()[1].status, CaseStatus::Pending);
  EXPECT_EQ(reader.rows()[2].status, CaseStatus::Done);
  EXPECT_EQ(reader.rows()[2].parameters[0], 0.1 * 3.0);
  EXPECT_EQ(reader.read_series("000002").find("shear_stress_pa")->size(), 10u);
  EXPECT_FALSE(std::filesystem::exists(path + ".journal"));
}

// A version 1 archive of cofsweep 0.1.0 (tests/corpus/archive-v1.h5, the tiny sweep's
// first case) reads as before; it is not continued or merged.
TEST(Archive, Version1IsReadButNotContinuedOrMerged) {
  const std::string v1 = std::string(COFSWEEP_TEST_DATA_DIR) + "/../corpus/archive-v1.h5";
  const ArchiveReader reader(v1);
  EXPECT_EQ(reader.format_version(), 1);
  EXPECT_EQ(reader.creator(), "cofsweep 0.1.0");
  ASSERT_EQ(reader.rows().size(), 1u);
  EXPECT_EQ(reader.rows()[0].case_id, "000000");
  EXPECT_EQ(reader.rows()[0].status, CaseStatus::Done);
  EXPECT_EQ(reader.layout().parameter_columns[0], "mu");
  EXPECT_EQ(reader.rows()[0].parameters[0], 0.1);
  EXPECT_GT(reader.rows()[0].tau_steady_pa, 0.0);
  EXPECT_GT(reader.read_series("000000").find("shear_stress_pa")->size(), 10u);
  EXPECT_NE(reader.config_text().find("[sweep]"), std::string::npos);

  const auto copy = temp_path("v1-copy");
  std::filesystem::copy_file(v1, copy, std::filesystem::copy_options::overwrite_existing);
  const std::string refusal = "is an archive of format version 1 (cofsweep 0.1.0): summary and plot read it";
  try {
    SweepArchive::resume(copy.string(), reader.config_text(), 1e9);
    ADD_FAILURE() << "resumed a version 1 archive";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(refusal), std::string::npos) << e.what();
  }
  try {
    merge_archives(temp_path("v1-merged").string(), {copy.string()}, true);
    ADD_FAILURE() << "merged a version 1 archive";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(refusal), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(temp_path("v1-merged")));
  std::filesystem::remove(copy);
}

// A version 2 archive (tests/corpus/archive-v2.h5: the tiny sweep's first case, written
// by cofsweep at a568427) reads with every column it has and the drift's standard error
// not known (NaN); it is not continued or merged.
TEST(Archive, Version2IsReadWithoutTheDriftErrorButNotContinued) {
  const std::string v2 = std::string(COFSWEEP_TEST_DATA_DIR) + "/../corpus/archive-v2.h5";
  const ArchiveReader reader(v2);
  EXPECT_EQ(reader.format_version(), 2);
  ASSERT_EQ(reader.rows().size(), 1u);
  const CaseRow& row = reader.rows()[0];
  EXPECT_EQ(row.case_id, "000000");
  EXPECT_EQ(row.status, CaseStatus::Done);
  EXPECT_EQ(row.parameters[0], 0.1);
  EXPECT_EQ(row.n_particles, 350);
  // The values h5py reads from that file's table.
  EXPECT_NEAR(row.force_ratio_steady, 0.60689472, 1e-8);
  EXPECT_NEAR(row.force_ratio_drift, 0.11502496, 1e-8);
  EXPECT_NEAR(row.lid_drift_dp, 0.1019479, 1e-7);
  EXPECT_NEAR(row.inertial_number, 0.01117782, 1e-8);
  EXPECT_FALSE(row.steady);
  EXPECT_TRUE(std::isnan(row.force_ratio_drift_se));
  EXPECT_GT(reader.read_series("000000").find("shear_stress_pa")->size(), 10u);

  const auto copy = temp_path("v2-copy");
  std::filesystem::copy_file(v2, copy, std::filesystem::copy_options::overwrite_existing);
  try {
    SweepArchive::resume(copy.string(), reader.config_text(), 1e9);
    ADD_FAILURE() << "resumed a version 2 archive";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is an archive of format version 2"), std::string::npos) << e.what();
  }
  std::filesystem::remove(copy);
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A commit writes the journal into the spare through HDF5 once, swaps, and brings the
// new spare (the archive as it was) up to date by copying the byte ranges it wrote.
// That is only right if the two files are the same bytes after every commit; a reader
// holding the old archive keeps it untouched (the spare is then made anew by a copy).
TEST(SweepArchive, AfterEveryCommitTheSpareIsTheArchiveByteForByte) {
  const auto path = temp_path("spare").string();
  const std::string spare = path + ".spare", journal = path + ".journal";
  const ArchiveLayout layout = standard_layout({"contact.sliding_friction"});
  shear::CaseParameters p;
  std::vector<CaseRow> rows(15);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    rows[k].case_id = config::case_id(k);
    rows[k].parameters = parameter_values(layout, p);
  }
  auto finish = [&](SweepArchive& a, std::size_t k) {
    a.mark_running(k);
    CaseRow row = a.rows()[k];
    row.tau_steady_pa = 1000.0 + static_cast<double>(k);
    a.record_done(k, row, p, fake_result(40 + static_cast<int>(k)));
  };
  {
    SweepArchive a = SweepArchive::create(path, "[sweep]\n", layout, rows, true, 1e9);
    ASSERT_EQ(file_bytes(path), file_bytes(spare));
    std::size_t next = 0;
    for (int commit = 0; commit < 3; ++commit) {
      for (int k = 0; k < 3; ++k) finish(a, next++);
      a.commit();
      ASSERT_TRUE(std::filesystem::exists(spare));
      EXPECT_EQ(std::filesystem::file_size(journal), 0u) << "the archive and the spare have every result";
      const std::string archive_bytes = file_bytes(path);
      EXPECT_GT(archive_bytes.size(), 10000u);
      EXPECT_TRUE(archive_bytes == file_bytes(spare)) << "commit " << commit;
    }
    // A reader holding the archive across a commit: the old file becomes the spare,
    // which must not change under the reader; it is unlinked instead (a second name
    // for the file shows that its bytes stayed), and the archive has the new commit.
    const hid_t reader = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(reader, 0);
    const std::string held = path + ".held", before = file_bytes(path);
    std::filesystem::remove(held);
    std::filesystem::create_hard_link(path, held);
    for (int k = 0; k < 3; ++k) finish(a, next++);
    a.commit();
    EXPECT_FALSE(std::filesystem::exists(spare)) << "the spare was held by the reader";
    EXPECT_TRUE(file_bytes(held) == before) << "the reader's file changed under it";
    {
      const ArchiveReader now(path);
      EXPECT_EQ(std::count_if(now.rows().begin(), now.rows().end(),
                              [](const CaseRow& r) { return r.status == CaseStatus::Done; }),
                12);
    }
    H5Fclose(reader);
    std::filesystem::remove(held);
    for (int k = 0; k < 3; ++k) finish(a, next++);
    a.commit();  // copies a new spare from the archive, then keeps it up to date again
    EXPECT_TRUE(file_bytes(path) == file_bytes(spare));
    EXPECT_NE(before, file_bytes(path));
  }
  EXPECT_FALSE(std::filesystem::exists(spare));
  EXPECT_FALSE(std::filesystem::exists(journal));
  const ArchiveReader done(path);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    ASSERT_EQ(done.rows()[k].status, CaseStatus::Done) << k;
    EXPECT_EQ(done.rows()[k].tau_steady_pa, 1000.0 + static_cast<double>(k));
    EXPECT_EQ(done.read_series(config::case_id(k)).find("time_s")->size(), 40u + k);
  }
  std::filesystem::remove(path);
}

// The resolved config (the archive's root `config`) is compared by its values: the
// built-in default and configs/quick-default.toml are one sweep although their texts
// name different sources; a changed value is named with both values, a key that only
// one of them sets (an inheriting key, set explicitly) too.
TEST(ResolvedConfig, IsComparedByItsValuesNotItsText) {
  const config::SweepSpec builtin = config::load_sweep_config("", {});
  const config::SweepSpec file = config::load_sweep_config(COFSWEEP_CONFIG_DIR "/quick-default.toml", {});
  EXPECT_NE(builtin.config_text, file.config_text) << "the first line names the source";
  EXPECT_FALSE(config::first_config_difference(builtin.config_text, file.config_text));

  const auto rolling = config::first_config_difference(
      builtin.config_text, config::load_sweep_config("", {"mu_r=0.1", "sweep.seeds=3"}).config_text);
  ASSERT_TRUE(rolling);
  EXPECT_EQ(rolling->key, "contact.rolling_friction") << "the first in the file's order";
  EXPECT_EQ(rolling->first, "0.06");
  EXPECT_EQ(rolling->second, "0.1");
  const auto wall =
      config::first_config_difference(builtin.config_text, config::load_sweep_config("", {"mu_wall=0.2"}).config_text);
  ASSERT_TRUE(wall);
  EXPECT_EQ(wall->key, "wall.sliding_friction");
  EXPECT_EQ(wall->first, "(not set)") << "in the default it follows contact.sliding_friction";
  EXPECT_EQ(wall->second, "0.2");
  const auto seeds = config::first_config_difference(builtin.config_text,
                                                     config::load_sweep_config("", {"sweep.seeds=3"}).config_text);
  ASSERT_TRUE(seeds);
  EXPECT_EQ(seeds->key, "sweep.seeds");
}

TEST(SweepArchive, ResumeRefusesAnotherConfigNamingTheFirstKeyThatDiffers) {
  const auto path = temp_path("other-config").string();
  const ArchiveLayout layout = standard_layout();
  std::vector<CaseRow> rows(1);
  rows[0].case_id = "000000";
  const std::string written = "# from a.toml\n[servo]\nsigma_pre_pa = 2000.0\n\n[sweep]\nname = \"a\"\n";
  { SweepArchive a = SweepArchive::create(path, written, layout, rows, true, 1e9); }
  EXPECT_NO_THROW(SweepArchive::resume(path, "# from ./a.toml\n" + written.substr(written.find('\n') + 1), 1e9));
  try {
    SweepArchive::resume(path, "[servo]\nsigma_pre_pa = 1500.0\n\n[sweep]\nname = \"a\"\n", 1e9);
    FAIL() << "resumed with another sigma_pre_pa";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("servo.sigma_pre_pa is 2000.0 in the archive, 1500.0 now"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

// The lock holder of a killed mpirun: a process whose parent (the launcher) is gone.
// The holder takes the archive (SweepArchive::resume) and keeps it for `hold`; its
// parent tells the test (through `ready_fd`) once it does, then exits at once when
// `orphan`, else waits for the holder. Returns the parent.
pid_t start_holder(const std::string& path, bool orphan, std::chrono::milliseconds hold, int& ready_fd) {
  int locked[2], ready[2];
  if (::pipe(locked) != 0 || ::pipe(ready) != 0) return -1;
  const pid_t parent = ::fork();
  if (parent == 0) {
    ::close(ready[0]);
    const pid_t holder = ::fork();
    if (holder == 0) {
      try {
        SweepArchive a = SweepArchive::resume(path, "[sweep]\n", 1e9);
        if (::write(locked[1], "x", 1) != 1) ::_exit(3);
        std::this_thread::sleep_for(hold);
      } catch (...) {
        ::_exit(2);
      }
      ::_exit(0);  // the lock goes with the process; no HDF5 or test clean-up in a copy of the test
    }
    ::close(locked[1]);
    char byte = 0;
    const bool holds = ::read(locked[0], &byte, 1) == 1;
    if (holds && ::write(ready[1], "x", 1) != 1) ::_exit(3);
    if (!orphan) ::waitpid(holder, nullptr, 0);
    ::_exit(0);
  }
  ::close(locked[0]);
  ::close(locked[1]);
  ::close(ready[1]);
  ready_fd = ready[0];
  return parent;
}

TEST(SweepArchive, ResumeWaitsForAHolderWhoseLauncherIsGoneAndRefusesALiveOne) {
  const auto path = temp_path("held").string();
  std::vector<CaseRow> rows(1);
  rows[0].case_id = "000000";
  { SweepArchive a = SweepArchive::create(path, "[sweep]\n", standard_layout(), rows, true, 1e9); }

  // Orphaned: its parent is gone, so it is ending; resume waits for it and goes on.
  int ready = -1;
  const pid_t parent = start_holder(path, true, std::chrono::milliseconds(1500), ready);
  char byte = 0;
  ASSERT_EQ(::read(ready, &byte, 1), 1) << "the holder did not take the archive";
  ::close(ready);
  ::waitpid(parent, nullptr, 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_NO_THROW(SweepArchive::resume(path, "[sweep]\n", 1e9));
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(waited_s, 0.8) << "resumed while the holder still held the lock";
  EXPECT_LT(waited_s, 8.0);

  // Its parent alive: another run is at work; refused at once.
  const pid_t live = start_holder(path, false, std::chrono::milliseconds(3000), ready);
  ASSERT_EQ(::read(ready, &byte, 1), 1);
  ::close(ready);
  const auto t1 = std::chrono::steady_clock::now();
  try {
    SweepArchive::resume(path, "[sweep]\n", 1e9);
    ADD_FAILURE() << "resumed an archive that a live run holds";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another cofsweep run is writing this archive (pid "), std::string::npos)
        << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 1.0);
  ::waitpid(live, nullptr, 0);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace cofsweep::store
