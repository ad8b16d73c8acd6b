#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "common/input_error.h"
#include "measured/measured_csv.h"
#include "test_files.h"

#ifndef COFSWEEP_TEST_DATA_DIR
#error "COFSWEEP_TEST_DATA_DIR must be defined as the absolute path of tests/data"
#endif

namespace {

namespace fs = std::filesystem;
using cofsweep::InputError;
using cofsweep::measured::MeasuredData;
using cofsweep::measured::read_measured_csv;

// Valid metadata; a header written after it is on line 3 and the first row on line 4.
const std::string kHead = "# cofsweep-measured: 1\n# particle_diameter_m: 0.0005\n";

class MeasuredCsvTest : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& bytes) const { return dir_.write(name, bytes); }

  // Reads `path` expecting an InputError on `line` whose message starts with
  // "path:line: " and contains every one of `words`.
  static void expect_error(const std::string& path, long line, std::initializer_list<std::string_view> words) {
    try {
      read_measured_csv(path);
      ADD_FAILURE() << path << ": expected an InputError";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_EQ(e.line(), line) << message;
      EXPECT_EQ(e.file(), path);
      const std::string prefix = path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": ";
      EXPECT_EQ(message.rfind(prefix, 0), 0U) << "message does not start with '" << prefix << "': " << message;
      for (const std::string_view w : words) {
        EXPECT_NE(message.find(w), std::string::npos) << "'" << w << "' missing from: " << message;
      }
    }
  }

  // Shorthand: kHead + `body`, error expected on `line`.
  void expect_body_error(const std::string& body, long line, std::initializer_list<std::string_view> words) {
    SCOPED_TRACE(body);
    expect_error(write("case-" + std::to_string(case_counter_++) + ".csv", kHead + body), line, words);
  }

  cofsweep::test::TempDir dir_;
  int case_counter_ = 0;
};

TEST_F(MeasuredCsvTest, ReadsAllColumnsMetadataAndExtras) {
  const std::string path = write("full.csv",
                                 "\xEF\xBB\xBF# cofsweep-measured: 1\r\n"
                                 "# name:   synthetic test  \r\n"
                                 "# particle_diameter_m: 0.0005\r\n"
                                 "# youngs_modulus_pa: 65e9          (optional material metadata)\r\n"
                                 "# operator: J. Doe\r\n"
                                 "\r\n"
                                 "test,phase,time_s,displacement_m,normal_stress_pa,shear_stress_pa,point,lid_height_m,"
                                 "temperature_c,comment\r\n"
                                 "A,preshear,0.0,0.0,2000,0,0,0.0115,21.5,start\r\n"
                                 "A,preshear,1.5,1e-5,2001.5,850.25,1,0.01149,21.5,\r\n"
                                 "\r\n"
                                 "A,shear,0,0,1000,0,2,0.0114,21.6,\"a, quoted \"\"note\"\"\"\r\n"
                                 "A,shear,0,1e-6,1000,+400,3,0.0114,21.6,x\r\n"
                                 "B,shear,0.5,0,3000.0,-1200,4,0.0113,21.7,y\r\n");
  const MeasuredData data = read_measured_csv(path);
  EXPECT_EQ(data.path, path);
  EXPECT_EQ(data.particle_diameter_m, 0.0005);
  EXPECT_EQ(data.metadata.size(), 5U);
  EXPECT_EQ(data.metadata.at("cofsweep-measured"), "1");
  EXPECT_EQ(data.metadata.at("name"), "synthetic test");
  EXPECT_EQ(data.metadata.at("youngs_modulus_pa"), "65e9          (optional material metadata)");
  EXPECT_EQ(data.metadata.at("operator"), "J. Doe");
  EXPECT_EQ(data.unknown_metadata_keys, std::vector<std::string>{"operator"});
  EXPECT_EQ(data.extra_columns, (std::vector<std::string>{"temperature_c", "comment"}));
  EXPECT_EQ(data.extra_values.at("comment"), (std::vector<std::string>{"start", "", "a, quoted \"note\"", "x", "y"}));
  EXPECT_EQ(data.extra_values.at("temperature_c"), (std::vector<std::string>{"21.5", "21.5", "21.6", "21.6", "21.7"}));

  ASSERT_EQ(data.tests.size(), 3U);
  EXPECT_EQ(data.tests[0].id, "A");
  EXPECT_EQ(data.tests[0].phase, "preshear");
  EXPECT_EQ(data.tests[1].id, "A");
  EXPECT_EQ(data.tests[1].phase, "shear");
  EXPECT_EQ(data.tests[2].id, "B");
  EXPECT_EQ(data.tests[2].phase, "shear");
  ASSERT_EQ(data.tests[0].samples.size(), 2U);
  ASSERT_EQ(data.tests[1].samples.size(), 2U);
  ASSERT_EQ(data.tests[2].samples.size(), 1U);

  const auto& s = data.tests[0].samples[1];
  EXPECT_EQ(s.time_s, 1.5);
  EXPECT_EQ(s.displacement_m, 1e-5);
  EXPECT_EQ(s.normal_stress_pa, 2001.5);
  EXPECT_EQ(s.shear_stress_pa, 850.25);
  EXPECT_EQ(s.point, 1);
  EXPECT_EQ(s.lid_height_m, 0.01149);
  EXPECT_EQ(s.line, 9);
  EXPECT_EQ(data.tests[1].samples[0].line, 11);
  EXPECT_EQ(data.tests[1].samples[1].shear_stress_pa, 400.0);
  EXPECT_EQ(data.tests[2].samples[0].shear_stress_pa, -1200.0);  // the sign of shear stress is kept
  EXPECT_EQ(data.tests[2].samples[0].line, 13);
}

TEST_F(MeasuredCsvTest, ReadsMinimalColumnsInAnyOrder) {
  const std::string path = write("minimal.csv", kHead +
                                                    " shear_stress_pa , normal_stress_pa,test\n"
                                                    "10,100,1\n"
                                                    "20,200,1\n"
                                                    "30,300,2");  // no final newline
  const MeasuredData data = read_measured_csv(path);
  EXPECT_TRUE(data.unknown_metadata_keys.empty());
  EXPECT_TRUE(data.extra_columns.empty());
  EXPECT_TRUE(data.extra_values.empty());
  ASSERT_EQ(data.tests.size(), 2U);
  EXPECT_EQ(data.tests[0].id, "1");
  EXPECT_EQ(data.tests[0].phase, "");
  EXPECT_EQ(data.tests[1].id, "2");
  ASSERT_EQ(data.tests[0].samples.size(), 2U);
  const auto& s = data.tests[0].samples[1];
  EXPECT_EQ(s.shear_stress_pa, 20.0);
  EXPECT_EQ(s.normal_stress_pa, 200.0);
  EXPECT_TRUE(std::isnan(s.time_s));
  EXPECT_TRUE(std::isnan(s.displacement_m));
  EXPECT_TRUE(std::isnan(s.lid_height_m));
  EXPECT_EQ(s.point, -1);
  EXPECT_EQ(data.tests[1].samples[0].line, 6);
}

TEST_F(MeasuredCsvTest, TimeMayRepeatAndRestartsWithEachRun) {
  const std::string path = write("time.csv", kHead +
                                                 "test,phase,time_s,normal_stress_pa,shear_stress_pa\n"
                                                 "1,preshear,0,100,1\n"
                                                 "1,preshear,5,100,2\n"
                                                 "1,preshear,5,100,3\n"
                                                 "1,shear,0,50,1\n"
                                                 "2,preshear,0,100,1\n");
  const MeasuredData data = read_measured_csv(path);
  ASSERT_EQ(data.tests.size(), 3U);
  EXPECT_EQ(data.tests[0].samples.size(), 3U);
  EXPECT_EQ(data.tests[1].samples[0].time_s, 0.0);
}

TEST_F(MeasuredCsvTest, ReadsTheGlassBeadFile) {
  const std::string path = std::string(COFSWEEP_TEST_DATA_DIR) + "/glass-beads-0.5mm-mineral-oil.csv";
  const MeasuredData data = read_measured_csv(path);
  EXPECT_EQ(data.particle_diameter_m, 0.0005);
  EXPECT_EQ(data.metadata.at("particle_density_kg_m3"), "2500");
  EXPECT_EQ(data.metadata.size(), 8U);
  EXPECT_TRUE(data.unknown_metadata_keys.empty());
  EXPECT_EQ(data.extra_columns, std::vector<std::string>{"interval"});

  // 7 tests, each a preshear run followed by a shear run.
  const std::vector<std::size_t> samples_per_run = {800, 300, 200, 300, 160, 300, 100,
                                                    300, 20,  300, 110, 300, 800, 300};
  ASSERT_EQ(data.tests.size(), 14U);
  std::size_t rows = 0;
  for (std::size_t r = 0; r < data.tests.size(); ++r) {
    const auto& run = data.tests[r];
    SCOPED_TRACE("run " + std::to_string(r));
    EXPECT_EQ(run.id, std::to_string(r / 2 + 1));
    EXPECT_EQ(run.phase, r % 2 == 0 ? "preshear" : "shear");
    ASSERT_EQ(run.samples.size(), samples_per_run[r]);
    for (std::size_t i = 0; i < run.samples.size(); ++i) {
      EXPECT_EQ(run.samples[i].point, static_cast<long>(i + 1));
      EXPECT_TRUE(std::isnan(run.samples[i].time_s));
      EXPECT_TRUE(std::isnan(run.samples[i].displacement_m));
    }
    rows += run.samples.size();
  }
  EXPECT_EQ(rows, 4290U);

  const auto& first = data.tests.front().samples.front();
  EXPECT_EQ(first.line, 10);
  EXPECT_EQ(first.normal_stress_pa, 8972.4);
  EXPECT_EQ(first.shear_stress_pa, 139.96);
  const auto& last = data.tests.back().samples.back();
  EXPECT_EQ(last.line, 4299);
  EXPECT_EQ(last.point, 300);
  EXPECT_EQ(last.normal_stress_pa, 7283.3);
  EXPECT_EQ(last.shear_stress_pa, 2637.8);

  const auto& interval = data.extra_values.at("interval");
  ASSERT_EQ(interval.size(), 4290U);
  EXPECT_EQ(interval.front(), "2");
  EXPECT_EQ(interval.back(), "28");
}

// Version 2: a test is a preshear level that holds several preshear and shear runs, one
// per instrument interval; the gap may be empty where the instrument did not record it.
TEST_F(MeasuredCsvTest, VersionTwoHasOneRunPerIntervalAndAnOptionalGap) {
  const std::string path = write("v2.csv",
                                 "# cofsweep-measured: 2\n# particle_diameter_m: 0.0005\n# project: PowderShear\n"
                                 "# phase_source: interval pattern\n# instrument_level_1: c_pa=0\n"
                                 "test,phase,interval,point,normal_stress_pa,shear_stress_pa,gap_m\n"
                                 "1,preshear,2,1,9000,100,0.0121\n"
                                 "1,preshear,2,2,9000,2900,\n"
                                 "1,shear,4,1,3700,1700,0.012\n"
                                 "1,preshear,6,1,9000,3000,0.012\n"
                                 "1,shear,8,1,4200,2000,0.012\n"
                                 "2,preshear,10,1,2000,700,0.0125\n");
  const MeasuredData data = read_measured_csv(path);
  EXPECT_EQ(data.version, 2);
  EXPECT_TRUE(data.unknown_metadata_keys.empty());
  EXPECT_TRUE(data.extra_columns.empty());
  ASSERT_EQ(data.tests.size(), 5U);
  const std::vector<long> intervals = {2, 4, 6, 8, 10};
  for (std::size_t r = 0; r < data.tests.size(); ++r) EXPECT_EQ(data.tests[r].interval, intervals[r]);
  EXPECT_EQ(data.tests[3].id, "1");
  EXPECT_EQ(data.tests[3].phase, "shear");
  EXPECT_EQ(data.tests[4].id, "2");
  ASSERT_EQ(data.tests[0].samples.size(), 2U);
  EXPECT_EQ(data.tests[0].samples[0].gap_m, 0.0121);
  EXPECT_TRUE(std::isnan(data.tests[0].samples[1].gap_m));
}

TEST_F(MeasuredCsvTest, VersionOneReadsIntervalAndGapAsExtraColumns) {
  const MeasuredData data = read_measured_csv(write(
      "v1.csv",
      kHead + "test,phase,interval,gap_m,normal_stress_pa,shear_stress_pa\n1,shear,4,,100,5\n1,shear,8,,100,6\n"));
  EXPECT_EQ(data.version, 1);
  EXPECT_EQ(data.extra_columns, (std::vector<std::string>{"interval", "gap_m"}));
  ASSERT_EQ(data.tests.size(), 1U);
  EXPECT_EQ(data.tests[0].interval, -1);
}

TEST_F(MeasuredCsvTest, VersionTwoRejectsBadIntervalsAndGaps) {
  const std::string head = "# cofsweep-measured: 2\n# particle_diameter_m: 0.0005\n";
  const std::string header = "test,phase,interval,normal_stress_pa,shear_stress_pa,gap_m\n";
  int n = 0;
  auto expect = [&](const std::string& body, long line, std::initializer_list<std::string_view> words) {
    SCOPED_TRACE(body);
    expect_error(write("v2-" + std::to_string(n++) + ".csv", head + header + body), line, words);
  };
  expect("1,shear,4.5,100,5,0.01\n", 4, {"column 'interval': '4.5' is not an integer"});
  expect("1,shear,,100,5,0.01\n", 4, {"column 'interval': empty value"});
  expect("1,shear,4,100,5,1 mm\n", 4, {"column 'gap_m': '1 mm' is not a number"});
  expect("1,shear,4,100,5,\n1,shear,8,100,5,\n1,shear,4,100,5,\n", 6,
         {"test '1' interval 4 appears again", "began on line 4"});
  expect("1,preshear,2,100,5,\n1,shear,2,100,5,\n", 5, {"test '1' interval 2 appears again"});
}

TEST_F(MeasuredCsvTest, WriterWritesVersionThreeThatReadsBackTheSame) {
  MeasuredData data;
  data.particle_diameter_m = 0.0005;
  data.metadata = {{"name", "beads, \"wet\""}, {"source", "x.txt"}, {"zeta", "last"}, {"instrument_level_1", "c_pa=1"}};
  data.unknown_metadata_keys = {"zeta"};
  cofsweep::measured::MeasuredSample a;
  a.normal_stress_pa = 8978.123456789;
  a.shear_stress_pa = -0.1;
  a.point = 1;
  a.gap_m = 0.0123;
  cofsweep::measured::MeasuredSample b = a;
  b.point = 2;
  b.gap_m = std::numeric_limits<double>::quiet_NaN();
  data.tests = {{"1", "preshear", 2, {a, b}}, {"1", "shear", 4, {b}}, {"level 2", "shear", 8, {a}}};
  const std::string path = (dir_ / "out.csv").string();
  cofsweep::measured::write_measured_csv(path, data);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_.path()), fs::directory_iterator()), 1)
      << "a temporary file is left";
  const MeasuredData back = read_measured_csv(path);
  EXPECT_EQ(back.version, 3);
  EXPECT_EQ(back.metadata.at("name"), "beads, \"wet\"");
  EXPECT_EQ(back.metadata.at("instrument_level_1"), "c_pa=1");
  EXPECT_EQ(back.unknown_metadata_keys, std::vector<std::string>{"zeta"});
  EXPECT_EQ(back.particle_diameter_m, 0.0005);
  ASSERT_EQ(back.tests.size(), 3U);
  for (std::size_t r = 0; r < 3; ++r) {
    EXPECT_EQ(back.tests[r].id, data.tests[r].id);
    EXPECT_EQ(back.tests[r].phase, data.tests[r].phase);
    EXPECT_EQ(back.tests[r].interval, data.tests[r].interval);
    ASSERT_EQ(back.tests[r].samples.size(), data.tests[r].samples.size());
  }
  EXPECT_EQ(back.tests[0].samples[0].normal_stress_pa, 8978.123456789);  // full precision
  EXPECT_EQ(back.tests[0].samples[0].shear_stress_pa, -0.1);
  EXPECT_EQ(back.tests[0].samples[0].gap_m, 0.0123);
  EXPECT_TRUE(std::isnan(back.tests[0].samples[1].gap_m));
  EXPECT_EQ(back.tests[0].samples[1].point, 2);
  EXPECT_TRUE(std::isnan(back.tests[0].samples[0].time_s));  // no time column written
  const std::string text = [&] {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  EXPECT_EQ(
      text.rfind("# cofsweep-measured: 3\n# name: beads, \"wet\"\n# source: x.txt\n# particle_diameter_m: 0.0005\n", 0),
      0U)
      << text;
  EXPECT_NE(text.find("test,phase,interval,point,normal_stress_pa,shear_stress_pa,gap_m\n"), std::string::npos) << text;
}

TEST_F(MeasuredCsvTest, WriterLeavesNothingWhenItCannotWrite) {
  MeasuredData data;
  data.particle_diameter_m = 0.0005;
  data.tests = {{"1", "shear", 4, {cofsweep::measured::MeasuredSample{}}}};
  const std::string path = (dir_ / "no-such-dir" / "out.csv").string();
  EXPECT_THROW(cofsweep::measured::write_measured_csv(path, data), std::runtime_error);
  EXPECT_FALSE(fs::exists(path));
  data.tests.push_back({"2", "shear", 8, {cofsweep::measured::MeasuredSample{}}});
  data.tests.push_back({"1", "shear", 12, {cofsweep::measured::MeasuredSample{}}});
  EXPECT_THROW(cofsweep::measured::write_measured_csv((dir_ / "split.csv").string(), data), std::invalid_argument);
  data.tests.clear();
  EXPECT_THROW(cofsweep::measured::write_measured_csv((dir_ / "empty.csv").string(), data), std::invalid_argument);
  EXPECT_TRUE(fs::is_empty(dir_.path()));
}

TEST_F(MeasuredCsvTest, RejectsUnreadableFiles) {
  expect_error((dir_ / "no-such.csv").string(), 0, {"cannot open file"});
  expect_error(dir_.string(), 0, {"is a directory"});
}

TEST_F(MeasuredCsvTest, RefusesFilesLargerThanOneGibibyteBeforeReading) {
  const std::string path = write("huge.csv", kHead + "test,normal_stress_pa,shear_stress_pa\n");
  fs::resize_file(path, cofsweep::measured::kMaxMeasuredCsvBytes + 1);  // sparse: costs no disk space
  const auto start = std::chrono::steady_clock::now();
  expect_error(path, 0, {"1073741825 bytes", "larger than 1 GiB", "refused"});
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
}

TEST_F(MeasuredCsvTest, RequiresTheVersionLine) {
  expect_error(write("empty.csv", ""), 1, {"empty file", "'# cofsweep-measured: 2'", "'# cofsweep-measured: 1'"});
  expect_error(write("no-version.csv", "# particle_diameter_m: 0.0005\ntest,normal_stress_pa,shear_stress_pa\n1,1,1\n"),
               1, {"missing", "'# cofsweep-measured: 1'"});
  expect_error(write("no-metadata.csv", "test,normal_stress_pa,shear_stress_pa\n1,1,1\n"), 1,
               {"'# cofsweep-measured: 1'"});
  expect_error(write("v4.csv",
                     "# name: x\n# cofsweep-measured: 4\n# particle_diameter_m: 0.0005\n"
                     "test,normal_stress_pa,shear_stress_pa\n1,1,1\n"),
               2, {"version '4'", "only versions 1, 2 and 3 are supported"});
}

// Version 3: the particle diameter may be absent (a yield locus does not need it); where it
// is given it is checked as before. Versions 1 and 2 still require it.
TEST_F(MeasuredCsvTest, VersionThreeMakesTheParticleDiameterOptional) {
  const std::string rows =
      "test,phase,interval,normal_stress_pa,shear_stress_pa,gap_m\n1,preshear,2,900,300,\n1,shear,4,500,200,0.012\n";
  const MeasuredData d = read_measured_csv(write("v3.csv", "# cofsweep-measured: 3\n# name: x\n" + rows));
  EXPECT_EQ(d.version, 3);
  EXPECT_FALSE(d.has_particle_diameter());
  ASSERT_EQ(d.tests.size(), 2U);
  EXPECT_EQ(d.tests[1].interval, 4);
  EXPECT_EQ(d.tests[1].samples[0].gap_m, 0.012);
  const MeasuredData with =
      read_measured_csv(write("v3d.csv", "# cofsweep-measured: 3\n# particle_diameter_m: 5e-4\n" + rows));
  EXPECT_EQ(with.particle_diameter_m, 5e-4);
  expect_error(write("v3bad.csv", "# cofsweep-measured: 3\n# particle_diameter_m: 0\n" + rows), 2,
               {"'particle_diameter_m' must be a positive finite number"});
  expect_error(write("v2.csv", "# cofsweep-measured: 2\n" + rows), 1,
               {"missing required metadata", "particle_diameter_m", "required in version 2"});
  // Written without it, read back without it.
  const std::string out = (dir_ / "out.csv").string();
  cofsweep::measured::write_measured_csv(out, d);
  std::ifstream in(out);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text.find("particle_diameter_m"), std::string::npos) << text;
  EXPECT_FALSE(read_measured_csv(out).has_particle_diameter());
  // The measured CSV stays strict: NaN, inf and an empty stress are errors in version 3 too.
  for (const std::string bad : {"NaN", "inf", "infinite", "-", ""}) {
    SCOPED_TRACE(bad);
    expect_error(write("v3-" + std::to_string(case_counter_++) + ".csv",
                       "# cofsweep-measured: 3\ntest,normal_stress_pa,shear_stress_pa\n1,900,300\n1," + bad + ",200\n"),
                 4, {"column 'normal_stress_pa'"});
  }
}

TEST_F(MeasuredCsvTest, RequiresAPositiveFiniteParticleDiameter) {
  expect_error(write("no-diameter.csv", "# cofsweep-measured: 1\ntest,normal_stress_pa,shear_stress_pa\n1,1,1\n"), 1,
               {"missing required metadata", "particle_diameter_m"});
  int n = 0;
  for (const std::string value : {"0", "-0.001", "abc", "nan", "inf", "1e999", "0.0005 (nominal)", ""}) {
    SCOPED_TRACE(value);
    const std::string path =
        write("diameter-" + std::to_string(n++) + ".csv", "# cofsweep-measured: 1\n# particle_diameter_m: " + value +
                                                              "\ntest,normal_stress_pa,shear_stress_pa\n1,1,1\n");
    expect_error(path, 2, {"'particle_diameter_m' must be a positive finite number", "got '" + value + "'"});
  }
}

TEST_F(MeasuredCsvTest, RejectsMalformedMetadata) {
  expect_body_error("# just a remark\ntest,normal_stress_pa,shear_stress_pa\n1,1,1\n", 3,
                    {"metadata line must read '# key: value'", "just a remark"});
  expect_body_error("# : value\n", 3, {"empty key"});
  expect_body_error("# name: a\n# name: b\n", 4, {"metadata key 'name' appears twice (first on line 3)"});
}

TEST_F(MeasuredCsvTest, RejectsHeaderProblems) {
  const std::vector<std::string> required = {"test", "normal_stress_pa", "shear_stress_pa"};
  for (const std::string& missing : required) {
    std::string header = "phase";
    for (const std::string& name : required)
      if (name != missing) header += "," + name;
    expect_body_error(header + "\n", 3, {"missing required column '" + missing + "'"});
  }
  expect_body_error("test,time_s\n", 3, {"missing required columns 'normal_stress_pa', 'shear_stress_pa'"});
  expect_body_error("1,preshear,0,100,5\n", 3, {"missing required columns"});  // header forgotten
  expect_body_error("test,time_s,normal_stress_pa,time_s,shear_stress_pa\n", 3,
                    {"duplicate column 'time_s' (columns 2 and 4)"});
  expect_body_error("test,,normal_stress_pa,shear_stress_pa\n", 3, {"header column 2 has no name"});
  expect_body_error("test,\"normal_stress_pa,shear_stress_pa\n", 3, {"unterminated quoted field 2"});
}

TEST_F(MeasuredCsvTest, RejectsRowsWithTheWrongNumberOfFields) {
  const std::string header = "test,normal_stress_pa,shear_stress_pa\n";
  expect_body_error(header + "1,100,5\n1,100\n", 5, {"row has 2 fields, the header has 3"});
  expect_body_error(header + "1,100,5,\n", 4, {"row has 4 fields, the header has 3"});
}

TEST_F(MeasuredCsvTest, RejectsBadNumbers) {
  const std::string header = "test,normal_stress_pa,shear_stress_pa,time_s,displacement_m,lid_height_m\n";
  const std::string good = "1,100,5,0,0,0.01\n";
  expect_body_error(header + good + "1,,5,1,0,0.01\n", 5, {"column 'normal_stress_pa': empty value"});
  expect_body_error(header + "1,100,abc,0,0,0.01\n", 4, {"column 'shear_stress_pa': 'abc' is not a number"});
  expect_body_error(header + "1,100kPa,5,0,0,0.01\n", 4, {"column 'normal_stress_pa': '100kPa' is not a number"});
  expect_body_error(header + "1,100,5,0,0,\n", 4, {"column 'lid_height_m': empty value"});
  expect_body_error(header + "1,100,5,0,1 mm,0.01\n", 4, {"column 'displacement_m': '1 mm' is not a number"});
  int n = 0;
  for (const std::string value : {"nan", "NaN", "inf", "-inf", "1e999"}) {
    SCOPED_TRACE(value);
    expect_body_error(header + good + "1,100," + value + ",1,0,0.01\n", 5,
                      {"column 'shear_stress_pa': '" + value + "' is not a finite number"});
    expect_body_error(header + "1,100,5," + value + ",0,0.01\n", 4,
                      {"column 'time_s': '" + value + "' is not a finite number"});
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST_F(MeasuredCsvTest, RejectsNegativeNormalStress) {
  expect_body_error("test,normal_stress_pa,shear_stress_pa\n1,100,5\n1,-5,5\n", 5,
                    {"column 'normal_stress_pa': negative normal stress '-5'"});
}

TEST_F(MeasuredCsvTest, RejectsBadPointIndex) {
  const std::string header = "test,point,normal_stress_pa,shear_stress_pa\n";
  expect_body_error(header + "1,1.5,100,5\n", 4, {"column 'point': '1.5' is not an integer"});
  expect_body_error(header + "1,-1,100,5\n", 4, {"column 'point': '-1' is negative"});
  expect_body_error(header + "1,,100,5\n", 4, {"column 'point': empty value"});
}

TEST_F(MeasuredCsvTest, RejectsUnknownPhase) {
  const std::string header = "test,phase,normal_stress_pa,shear_stress_pa\n";
  expect_body_error(header + "1,preshear,100,5\n1,consolidation,100,0\n", 5,
                    {"column 'phase': unknown phase 'consolidation'", "'preshear' and 'shear'"});
  expect_body_error(header + "1,,100,5\n", 4, {"unknown phase ''"});
}

TEST_F(MeasuredCsvTest, RejectsTimeGoingBackwardsInsideARun) {
  expect_body_error(
      "test,phase,time_s,normal_stress_pa,shear_stress_pa\n"
      "1,shear,0,100,1\n"
      "1,shear,2,100,2\n"
      "1,shear,1.5,100,3\n",
      6, {"column 'time_s': time goes backwards within test '1' phase 'shear'", "1.5 after 2 on line 5"});
}

TEST_F(MeasuredCsvTest, RejectsRunsThatAreNotContiguous) {
  expect_body_error(
      "test,phase,normal_stress_pa,shear_stress_pa\n"
      "1,preshear,100,1\n"
      "1,shear,100,2\n"
      "1,preshear,100,3\n",
      6, {"test '1' phase 'preshear' appears again", "contiguous", "began on line 4"});
  expect_body_error(
      "test,normal_stress_pa,shear_stress_pa\n"
      "1,100,1\n"
      "2,100,2\n"
      "1,100,3\n",
      6, {"test '1' appears again", "contiguous", "began on line 4"});
  expect_body_error(
      "test,phase,normal_stress_pa,shear_stress_pa\n"
      "1,preshear,100,1\n"
      "2,preshear,100,2\n"
      "1,shear,100,3\n",
      6, {"test '1' appears again after test '2'", "began on line 4"});
}

TEST_F(MeasuredCsvTest, RejectsCommentsAmongTheData) {
  expect_body_error("test,normal_stress_pa,shear_stress_pa\n1,100,1\n# note: late\n1,100,2\n", 5,
                    {"comment lines are only allowed before the header"});
}

TEST_F(MeasuredCsvTest, RejectsFilesWithoutData) {
  expect_body_error("test,normal_stress_pa,shear_stress_pa\n", 3, {"no data rows", "empty test"});
  expect_body_error("test,normal_stress_pa,shear_stress_pa\r\n\r\n  \r\n", 3, {"no data rows", "empty test"});
  expect_body_error("", 2, {"no column header", "empty test"});
}

}  // namespace
