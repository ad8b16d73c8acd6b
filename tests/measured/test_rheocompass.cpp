// Reading RheoCompass exports: encodings, the interval blocks and their layouts, the
// "Yield locus function" analysis with its headings, bad input with its line, and the
// instrument's own numbers reproduced level by level.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/input_error.h"
#include "measured/rheocompass.h"
#include "observe/yield_locus.h"
#include "test_files.h"

#ifndef COFSWEEP_TEST_DATA_DIR
#error "COFSWEEP_TEST_DATA_DIR must be defined as the absolute path of tests/data"
#endif

namespace {

namespace fs = std::filesystem;
using cofsweep::InputError;
using namespace cofsweep::measured;
using namespace cofsweep::observe;  // the instrument's yield loci are recomputed by the observables

const std::string kData = COFSWEEP_TEST_DATA_DIR;

// UTF-8 text as UTF-16 code units (the tests' texts are in the BMP).
std::string utf16(std::string_view utf8, bool big_endian, bool bom) {
  std::u32string code_points;
  for (std::size_t i = 0; i < utf8.size();) {
    const auto c = static_cast<unsigned char>(utf8[i]);
    const int n = c < 0x80 ? 1 : c < 0xE0 ? 2 : 3;
    char32_t cp = n == 1 ? c : n == 2 ? (c & 0x1F) : (c & 0x0F);
    for (int k = 1; k < n; ++k) cp = (cp << 6) | (static_cast<unsigned char>(utf8[i + k]) & 0x3F);
    code_points.push_back(cp);
    i += n;
  }
  std::string out = bom ? (big_endian ? "\xFE\xFF" : "\xFF\xFE") : "";
  for (const char32_t cp : code_points) {
    const char hi = static_cast<char>(cp >> 8), lo = static_cast<char>(cp & 0xFF);
    out += big_endian ? hi : lo;
    out += big_endian ? lo : hi;
  }
  return out;
}

// An interval block: heading, unit line, rows (each "point\tcells...").
std::string block(long interval, const std::vector<std::string>& rows,
                  const std::string& columns = "Point No.\tNormal Stress\tShear Stress",
                  const std::string& units = "\t\t[Pa]\t[Pa]") {
  std::string s =
      "Interval and data points:\t" + std::to_string(interval) + "\t" + std::to_string(rows.size()) + "\r\n";
  s += "Interval data:\t" + columns + "\r\n" + units + "\r\n";
  for (const std::string& r : rows) s += "\t" + r + "\r\n";
  return s + "\r\n";
}

// Rows "point\tsigma\ttau" rising from tau0 to tau1 at normal stress sigma.
std::vector<std::string> ramp(double sigma, double tau0, double tau1, int n = 5) {
  std::vector<std::string> rows;
  for (int i = 0; i < n; ++i) {
    const double tau = tau0 + (tau1 - tau0) * i / (n - 1);
    rows.push_back(std::to_string(i + 1) + "\t" + std::to_string(sigma) + "\t" + std::to_string(tau));
  }
  return rows;
}

const std::string kHead = "Project:\tPowderShear\r\nTest:\tbeads\r\nResult:\tbeads 1\r\n\r\n";

class RheoCompass : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& bytes) const { return dir_.write(name, bytes); }
  static MeasuredData import(const std::vector<std::string>& paths) {
    return import_rheocompass(paths, ImportOptions{0.0005, ""});
  }
  // Imports expecting an InputError naming `path` and `line` and containing `words`.
  static void expect_error(const std::vector<std::string>& paths, const std::string& path, long line,
                           std::initializer_list<std::string_view> words) {
    try {
      import(paths);
      ADD_FAILURE() << "expected an InputError";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), path) << e.what();
      EXPECT_EQ(e.line(), line) << e.what();
      for (const std::string_view w : words) {
        EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << "'" << w << "' missing from: " << e.what();
      }
    }
  }
  cofsweep::test::TempDir dir_;
};

TEST_F(RheoCompass, DecodesUtf8AndUtf16WithAndWithoutByteOrderMark) {
  const std::string text = "Project:\tP \xC2\xB0\xCF\x84\nx\n";  // a degree sign and a tau
  EXPECT_EQ(decode_export_text("a", text), text);
  EXPECT_EQ(decode_export_text("a", "\xEF\xBB\xBF" + text), text);
  EXPECT_EQ(decode_export_text("a", utf16(text, false, true)), text);
  EXPECT_EQ(decode_export_text("a", utf16(text, true, true)), text);
  EXPECT_EQ(decode_export_text("a", utf16(text, false, false)), text);
  EXPECT_EQ(decode_export_text("a", utf16(text, true, false)), text);
  EXPECT_EQ(decode_export_text("a",
                               "25 \xB0"
                               "C"),
            "25 \xC2\xB0"
            "C");  // an ANSI degree sign
  try {
    decode_export_text("odd.txt",
                       "\xFF\xFE"
                       "a");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("odd number of bytes"), std::string::npos);
  }
  try {
    decode_export_text("surrogate.txt", utf16("a\nb\n", false, true) + std::string("\x00\xD8", 2));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_NE(std::string(e.what()).find("unpaired surrogate"), std::string::npos);
  }
}

TEST_F(RheoCompass, ParsesBlocksWithEmptyCellsUnitsAndInvalidPoints) {
  const std::string text = kHead + "Date:\t1.1.2024\r\n" +
                           block(1, {"1\t\t2,5\t\t\t0", "2\t\t2,6\t\t\t0"},
                                 "Point No.\tPreshear Normal Stress\tNormal Stress\tShear Stress\tTorque\tGap [mm]",
                                 "\t\t[kPa]\t[kPa]\t[Pa]\t[mN\xC2\xB7m]") +
                           block(2,
                                 {"1\t9,0\t\t100\t5\t12.5", "2\t9.1\t\t2900\t5\t", "3 (invalid)\t\t\t\t\t",
                                  "4\t\t\t\t\t", "5\t9.0\t8.9\t3e3\t5\t12.4"},
                                 "Point No.\tPreshear Normal Stress\tNormal Stress\tShear Stress\tTorque\tGap [mm]",
                                 "\t\t[kPa]\t[kPa]\t[Pa]\t[mN\xC2\xB7m]\t");
  const IntervalExport e = parse_interval_export("x.txt", decode_export_text("x.txt", utf16(text, false, true)));
  EXPECT_EQ(e.project, "PowderShear");
  EXPECT_EQ(e.test, "beads");
  EXPECT_EQ(e.result, "beads 1");
  ASSERT_EQ(e.intervals.size(), 2U);
  EXPECT_EQ(e.intervals[0].number, 1);
  EXPECT_TRUE(e.intervals[0].samples.empty());  // no shear stress recorded
  EXPECT_EQ(e.intervals[0].rows_without_stress, 2);
  const ExportInterval& i = e.intervals[1];
  EXPECT_EQ(i.line, 12);
  ASSERT_EQ(i.samples.size(), 3U);
  EXPECT_EQ(i.invalid_rows, 1);
  EXPECT_EQ(i.rows_without_stress, 1);
  EXPECT_EQ(i.samples[0].normal_stress_pa, 9000.0);  // the preshear column where the normal stress is empty
  EXPECT_EQ(i.samples[0].shear_stress_pa, 100.0);
  EXPECT_DOUBLE_EQ(i.samples[0].gap_m, 0.0125);
  EXPECT_TRUE(std::isnan(i.samples[1].gap_m));
  EXPECT_EQ(i.samples[2].normal_stress_pa, 8900.0);  // the normal stress first
  EXPECT_EQ(i.samples[2].point, 5);
  EXPECT_EQ(i.samples[2].line, 19);
}

TEST_F(RheoCompass, AcceptsAnEmptyLineOfTabsBetweenHeadingAndUnits) {
  const std::string text =
      kHead +
      "Interval and data points:\t4\t2\r\nInterval data:\tPoint No.\tNormal Stress\tShear Stress\r\n"
      "\t\t\t\r\n\t\t[kPa]\t[kPa]\r\n\t1\t3.7\t1.5\r\n\t2\t3.7\t1.7\r\n";
  const IntervalExport e = parse_interval_export("x.txt", text);
  ASSERT_EQ(e.intervals.size(), 1U);
  ASSERT_EQ(e.intervals[0].samples.size(), 2U);
  EXPECT_EQ(e.intervals[0].samples[1].shear_stress_pa, 1700.0);
}

TEST_F(RheoCompass, RejectsExportsItDoesNotUnderstandNamingTheLine) {
  const std::string good = block(2, ramp(9000, 100, 3000));
  auto expect = [&](const std::string& text, long line, std::initializer_list<std::string_view> words) {
    SCOPED_TRACE(text);
    const std::string path = write("bad.txt", utf16(text, false, true));
    expect_error({path}, path, line, words);
  };
  expect(kHead + block(2, ramp(9000, 100, 3000), "Point No.\tNormal Stress\tShear Stress", "\t\t\t[Pa]"), 6,
         {"column 'Normal Stress' has no unit"});
  expect(kHead + block(2, ramp(9000, 100, 3000), "Point No.\tNormal Stress\tShear Stress", "\t\t[psi]\t[Pa]"), 7,
         {"column 'Normal Stress': unknown unit 'psi'"});
  expect(kHead + block(2, {"1\t9000\t100", "2\t9000\tabc"}), 9, {"column 'Shear Stress': 'abc' is not a number"});
  expect(kHead + block(2, {"1\t9000\t100", "x\t9000\t100"}), 9, {"'x' is not a point number"});
  expect(kHead + block(2, ramp(9000, 100, 3000), "Point No.\tNormal Stress\tTorque"), 6, {"without a 'Shear Stress'"});
  expect(kHead + block(2, ramp(9000, 100, 3000), "Point No.\tShear Stress", "\t\t[Pa]"), 6,
         {"without a 'Normal Stress'"});
  expect(kHead + good + good, 14, {"interval 2 appears twice"});
  expect(kHead + "Interval and data points:\t2\t9\r\n" + good.substr(good.find("Interval data:")), 5,
         {"announces 9 data points but has 5"});
  expect(kHead + "\t1\t9000\t100\r\n" + good, 5, {"data outside an interval block"});
  expect(kHead + "Interval and data points:\ttwo\t5\r\n", 5, {"must be followed by the interval number"});
  expect(kHead + "some stray words\r\n" + good, 5, {"not understood: 'some stray words'"});
  expect(kHead + "Result:\tagain\r\n" + good, 5, {"a second 'Result:'"});
  expect("Project:\tP\r\n", 1, {"neither a RheoCompass interval export"});
}

// P S P S at two levels (two tests), and the intervals kept.
TEST_F(RheoCompass, PreshearAndShearAlternatingAtTwoLevels) {
  const std::string text = kHead + block(2, ramp(2000, 100, 800)) + block(4, ramp(1000, 100, 600)) +
                           block(6, ramp(4000, 100, 1500)) + block(8, ramp(2000, 100, 1100)) +
                           block(10, ramp(2050, 100, 810)) + block(12, ramp(1500, 100, 700));
  const MeasuredData d = import({write("levels.txt", utf16(text, false, true))});
  ASSERT_EQ(d.tests.size(), 6U);
  const std::vector<std::string> ids = {"1", "1", "1", "1", "2", "2"};
  const std::vector<long> intervals = {2, 4, 10, 12, 6, 8};
  const std::vector<std::string> phases = {"preshear", "shear", "preshear", "shear", "preshear", "shear"};
  for (std::size_t r = 0; r < d.tests.size(); ++r) {
    SCOPED_TRACE(r);
    EXPECT_EQ(d.tests[r].id, ids[r]);
    EXPECT_EQ(d.tests[r].interval, intervals[r]);
    EXPECT_EQ(d.tests[r].phase, phases[r]);
    EXPECT_EQ(d.tests[r].samples.size(), 5U);
  }
  EXPECT_NE(d.metadata.at("phase_source").find("preshear and shear to failure alternate"), std::string::npos);
  EXPECT_NE(d.metadata.at("source").find("levels.txt (interval export, test 'beads', result 'beads 1')"),
            std::string::npos);
  EXPECT_EQ(d.metadata.at("project"), "PowderShear");
  EXPECT_EQ(d.metadata.at("name"), "beads");
  EXPECT_EQ(d.particle_diameter_m, 0.0005);
  const auto loci = yield_loci(d);
  ASSERT_EQ(loci.size(), 2U);
  EXPECT_NEAR(loci[0].locus.preshear->sigma_pa, 2025.0, 1e-9);  // the mean of two preshear intervals
  EXPECT_EQ(loci[0].locus.points.size(), 2U);
}

TEST_F(RheoCompass, ConsolidationFirstOnlyShearToFailureAndNoPreshearColumn) {
  // A consolidation ramp (no shear stress) first, then shear to failure at rising normal stress.
  const std::string text = kHead + block(1, {"1\t500\t0", "2\t1000\t0.5", "3\t2000\t0"}) +
                           block(2, ramp(1000, 10, 700)) + block(3, ramp(2000, 10, 1100)) +
                           block(4, ramp(3000, 10, 1500));
  const MeasuredData d = import({write("shear-only.txt", text)});  // UTF-8 without BOM this time
  ASSERT_EQ(d.tests.size(), 3U);
  for (const MeasuredTest& t : d.tests) {
    EXPECT_EQ(t.id, "1");
    EXPECT_EQ(t.phase, "shear");
  }
  EXPECT_EQ(d.tests[0].interval, 2);
  EXPECT_NE(d.metadata.at("phase_source").find("shear to failure only"), std::string::npos);
  EXPECT_NE(d.metadata.at("note").find("intervals 1 left out"), std::string::npos);
  const auto loci = yield_loci(d);
  ASSERT_EQ(loci.size(), 1U);
  EXPECT_FALSE(loci[0].locus.preshear.has_value());
  EXPECT_NEAR(*loci[0].locus.cohesion_pa, 300.0, 1e-9);
}

TEST_F(RheoCompass, SeveralFilesOneLevelEach) {
  const std::string a =
      write("2kPa.txt", utf16(kHead + block(2, ramp(2000, 100, 800)) + block(4, ramp(1000, 100, 600)) +
                                  block(6, ramp(2000, 100, 800)) + block(8, ramp(1500, 100, 700)),
                              true, true));
  const std::string b = write("4kPa.txt", kHead + block(2, ramp(4000, 100, 1500)) + block(4, ramp(2000, 100, 1100)) +
                                              block(6, ramp(4000, 100, 1500)) + block(8, ramp(3000, 100, 1300)));
  const MeasuredData d = import({a, b});
  ASSERT_EQ(d.tests.size(), 8U);
  EXPECT_EQ(d.tests[3].id, "1");
  EXPECT_EQ(d.tests[4].id, "2");
  EXPECT_EQ(d.tests[4].interval, 2);
  EXPECT_NE(d.metadata.at("source").find("2kPa.txt"), std::string::npos);
  EXPECT_NE(d.metadata.at("source").find("4kPa.txt"), std::string::npos);
}

TEST_F(RheoCompass, AmbiguousPatternAsksForTheAnalysis) {
  const std::string path = write("odd.txt", kHead + block(2, ramp(2000, 100, 800)) + block(4, ramp(1000, 100, 600)) +
                                                block(6, ramp(1500, 100, 700)) + block(8, ramp(3000, 100, 1500)));
  expect_error(
      {path}, path, 5,
      {"cannot tell preshear from shear-to-failure", "2 (2000 Pa), 4 (1000 Pa)", "'Yield locus function' analysis"});
  // Falling by more than 10 % each time: alternating preshear and shear, or shear only?
  const std::string falling =
      write("falling.txt", kHead + block(2, ramp(4000, 100, 1500)) + block(4, ramp(3000, 100, 1200)) +
                               block(6, ramp(2000, 100, 900)) + block(8, ramp(1000, 100, 600)));
  expect_error({falling}, falling, 5, {"cannot tell preshear from shear-to-failure"});
}

TEST_F(RheoCompass, ReadsTheAnalysisWithItsHeadings) {
  const std::string path = kData + "/measured/glass-beads-0.5mm-water.rheocompass-summary.txt";
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  const YieldLocusReport r = parse_yield_locus_report(path, text);
  EXPECT_EQ(r.project, "PowderShear | 0.5 mm Grains wet");
  EXPECT_EQ(r.input_data, "0.5 mm 0.5% Water, <All measuring results>, From interval 1, Point 1");
  ASSERT_EQ(r.preshear_intervals.size(), 25U);
  EXPECT_EQ(r.preshear_intervals.back(), 98);
  EXPECT_EQ(r.shear_intervals.back(), 100);
  ASSERT_EQ(r.levels.size(), 5U);
  EXPECT_EQ(r.levels[0].line, 16);
  EXPECT_EQ(r.levels[0].preshear.sigma_pa, 1949.0);
  EXPECT_EQ(r.levels[0].preshear.tau_pa, 655.7);
  ASSERT_EQ(r.levels[0].points.size(), 5U);
  EXPECT_EQ(r.levels[0].points[4].sigma_pa, 1659.0);
  EXPECT_EQ(r.levels[0].points[4].tau_pa, 855.3);
  EXPECT_EQ(*r.levels[0].tensile_strength_pa, -1219.0);
  EXPECT_EQ(*r.levels[0].ff_c, 2.3);
  EXPECT_FALSE(r.levels[1].ff_c.has_value());  // "infinite"
  EXPECT_EQ(*r.levels[3].phi_lin_deg, 7.062);

  // Other headings: a "Created by step no." line first, a PARAMETERS section.
  for (const char* other : {"caco3-40-200.rheocompass-summary.txt", "600um-ccgm.rheocompass-summary.txt"}) {
    SCOPED_TRACE(other);
    const std::string p = kData + "/measured/" + other;
    std::ifstream f(p, std::ios::binary);
    const YieldLocusReport o = parse_yield_locus_report(p, std::string((std::istreambuf_iterator<char>(f)), {}));
    EXPECT_EQ(o.levels.size(), 3U);
    EXPECT_EQ(o.levels[2].points.size(), 3U);
  }
}

TEST_F(RheoCompass, RejectsAnalysesItDoesNotUnderstandNamingTheLine) {
  const std::string head = "Yield locus function\n--------------------\nProject:     P\n\n";
  const std::string level =
      "Preshear\n   Preshear normal stress \xCF\x83_p:   900 Pa\n   Preshear stress \xCF\x84_p:   300 Pa\n";
  auto expect = [&](const std::string& text, long line, std::initializer_list<std::string_view> words) {
    SCOPED_TRACE(text);
    const std::string path = write("bad-analysis.txt", text);
    expect_error({path}, path, line, words);
  };
  expect(head + level + "   Angle of repose:   30\xC2\xB0\n", 8,
         {"not understood in a preshear level: 'Angle of repose'"});
  expect(head + level + "   Shear-to-failure normal stress \xCF\x83_S:   500 Pa\n", 8,
         {"without its yield shear stress"});
  expect(head + level +
             "   Shear-to-failure normal stress \xCF\x83_S:   500 Pa\n   Yield shear stress \xCF\x84_y:   1 kN\n",
         9, {"unknown stress unit 'kN'"});
  expect(head + level + "Cohesion \xCF\x84_c:   many Pa\n", 8, {"'many Pa' is not a number"});
  expect(head + "Preshear level 2\n", 5, {"expected 'Preshear level 1'"});
  expect(head + "Found preshear interval nos.:   2;x\n", 5, {"'x' is not an interval number"});
  expect(head, 4, {"no preshear level"});
  expect("Yield locus\n", 1, {"neither a RheoCompass interval export"});
}

// The instrument's numbers within 1 % or 2 Pa, angles within 0.2 degrees, on every level.
void expect_instrument_numbers(const ReportLevel& level, const YieldLocus& l) {
  auto stress = [](const char* what, const std::optional<double>& reported, const std::optional<double>& ours) {
    ASSERT_TRUE(reported.has_value()) << what;
    ASSERT_TRUE(ours.has_value()) << what;
    EXPECT_LE(std::abs(*ours - *reported), std::max(2.0, 0.01 * std::abs(*reported)))
        << what << ": instrument " << *reported << ", cofsweep " << *ours;
  };
  auto angle = [](const char* what, const std::optional<double>& reported, const std::optional<double>& ours) {
    ASSERT_TRUE(reported.has_value()) << what;
    ASSERT_TRUE(ours.has_value()) << what;
    EXPECT_LE(std::abs(*ours - *reported), 0.2) << what << ": instrument " << *reported << ", cofsweep " << *ours;
  };
  angle("phi_lin", level.phi_lin_deg, l.phi_lin_deg);
  stress("c", level.cohesion_pa, l.cohesion_pa);
  stress("sigma_t", level.tensile_strength_pa, l.tensile_strength_pa);
  stress("sigma_c", level.sigma_c_pa, l.sigma_c_pa);
  stress("sigma_1", level.sigma_1_pa, l.sigma_1_pa);
  if (level.ff_c) {
    ASSERT_TRUE(l.ff_c.has_value());
    EXPECT_LE(std::abs(*l.ff_c - *level.ff_c), 0.01 * *level.ff_c)
        << "ff_c: instrument " << *level.ff_c << ", cofsweep " << *l.ff_c;
  } else {
    EXPECT_FALSE(l.ff_c.has_value()) << "the instrument says infinite";
  }
  angle("phi_e", level.phi_e_deg, l.phi_e_deg);
  angle("phi_sf", level.phi_sf_deg, l.phi_sf_deg);
}

YieldLocusReport read_report(const std::string& name) {
  const std::string path = kData + "/measured/" + name;
  std::ifstream in(path, std::ios::binary);
  return parse_yield_locus_report(path, std::string((std::istreambuf_iterator<char>(in)), {}));
}

TEST_F(RheoCompass, ReproducesTheInstrumentOnEveryLevelOfBothReports) {
  for (const char* name :
       {"glass-beads-0.5mm-mineral-oil.rheocompass-summary.txt", "glass-beads-0.5mm-water.rheocompass-summary.txt",
        "caco3-40-200.rheocompass-summary.txt", "600um-ccgm.rheocompass-summary.txt"}) {
    const YieldLocusReport r = read_report(name);
    for (std::size_t k = 0; k < r.levels.size(); ++k) {
      SCOPED_TRACE(std::string(name) + " level " + std::to_string(k + 1));
      const ReportLevel& level = r.levels[k];
      expect_instrument_numbers(level, evaluate_yield_locus(level.preshear, level.points));
    }
  }
  // The water report's level 4 lies above its locus: the fallback circle (and so does CaCO3's level 2).
  EXPECT_TRUE(evaluate_yield_locus(read_report("glass-beads-0.5mm-water.rheocompass-summary.txt").levels[3].preshear,
                                   read_report("glass-beads-0.5mm-water.rheocompass-summary.txt").levels[3].points)
                  .circle_at_preshear_sigma);
}

// The cut interval export with its analysis: one level of 7 preshear and 7 shear-to-failure
// intervals, the failure points the instrument's to its 4 digits, the locus its numbers.
TEST_F(RheoCompass, ImportsTheMeasurementWithItsAnalysisAndReproducesTheInstrument) {
  const std::string analysis = kData + "/measured/glass-beads-0.5mm-mineral-oil.rheocompass-summary.txt";
  const MeasuredData d = import({kData + "/rheocompass/glass-beads-0.5mm-mineral-oil.cut.txt", analysis});
  ASSERT_EQ(d.tests.size(), 14U);
  for (std::size_t r = 0; r < d.tests.size(); ++r) {
    EXPECT_EQ(d.tests[r].id, "1");
    EXPECT_EQ(d.tests[r].interval, static_cast<long>(2 * r + 2));
    EXPECT_EQ(d.tests[r].phase, r % 2 == 0 ? "preshear" : "shear");
  }
  EXPECT_EQ(d.metadata.at("name"), "Mineral Oil 0.5% on 0.5 mm Glass Beads");
  EXPECT_NE(
      d.metadata.at("phase_source").find("from the analysis glass-beads-0.5mm-mineral-oil.rheocompass-summary.txt"),
      std::string::npos);
  EXPECT_EQ(d.metadata.at("instrument_level_1"),
            "sigma_p_pa=8978 tau_p_pa=2921 c_pa=0 sigma_t_pa=0 sigma_c_pa=0 sigma_1_pa=10770 ff_c=infinite "
            "phi_sf_deg=18.02 phi_e_deg=25.9 phi_lin_deg=25.9 rho_b_kg_m3=1489 sample_height_m=0.01232");
  const auto loci = yield_loci(d);
  ASSERT_EQ(loci.size(), 1U);
  const YieldLocus& l = loci[0].locus;
  const YieldLocusReport r = read_report("glass-beads-0.5mm-mineral-oil.rheocompass-summary.txt");
  ASSERT_EQ(l.points.size(), r.levels[0].points.size());
  for (std::size_t k = 0; k < l.points.size(); ++k) {
    EXPECT_NEAR(l.points[k].sigma_pa, r.levels[0].points[k].sigma_pa, 0.5) << k;
    EXPECT_NEAR(l.points[k].tau_pa, r.levels[0].points[k].tau_pa, 0.5) << k;
  }
  // The steady preshear point is within 0.5 % of the instrument's (docs/measured-data.md).
  EXPECT_NEAR(l.preshear->sigma_pa, 8978.0, 0.005 * 8978.0);
  EXPECT_NEAR(l.preshear->tau_pa, 2921.0, 0.005 * 2921.0);
  expect_instrument_numbers(r.levels[0], l);
}

TEST_F(RheoCompass, AnalysisAloneGivesItsPointsAsData) {
  const MeasuredData d = import({kData + "/measured/glass-beads-0.5mm-water.rheocompass-summary.txt"});
  ASSERT_EQ(d.tests.size(), 30U);  // per level one preshear point and five failure points
  EXPECT_EQ(d.tests[0].phase, "preshear");
  EXPECT_EQ(d.tests[0].interval, 2);
  EXPECT_EQ(d.tests[1].interval, 4);
  EXPECT_EQ(d.tests[6].id, "2");
  EXPECT_EQ(d.tests[6].interval, 22);  // the preshear interval before the level's first failure point (24)
  EXPECT_EQ(d.tests[29].interval, 100);
  const YieldLocusReport r = read_report("glass-beads-0.5mm-water.rheocompass-summary.txt");
  const auto loci = yield_loci(d);
  ASSERT_EQ(loci.size(), 5U);
  for (std::size_t k = 0; k < loci.size(); ++k) {
    SCOPED_TRACE("level " + std::to_string(k + 1));
    expect_instrument_numbers(r.levels[k], loci[k].locus);
  }
  EXPECT_NE(d.metadata.at("instrument_level_4").find("phi_lin_deg=7.062"), std::string::npos);
}

TEST_F(RheoCompass, AnalysisMustFitItsExport) {
  const std::string analysis = kData + "/measured/glass-beads-0.5mm-water.rheocompass-summary.txt";
  const std::string e = write("other.txt", kHead + block(2, ramp(2000, 100, 800)) + block(4, ramp(1000, 100, 600)));
  expect_error({e, analysis}, analysis, 13, {"interval 6 is not in the export other.txt"});
  const std::string f = write("f.txt", kHead + block(2, ramp(2000, 100, 800)));
  expect_error({e, f, analysis}, analysis, 0,
               {"cannot tell which export this analysis belongs to", "'0.5 mm 0.5% Water'"});
}

}  // namespace

namespace {

using cofsweep::InputError;
using namespace cofsweep::measured;

class RheoCompassUndefined : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& bytes) const { return dir_.write(name, bytes); }
  cofsweep::test::TempDir dir_;
};

// A "Yield locus function" analysis of one level, as the instrument writes it, with the
// results given as `results` lines (each "Key:   value").
std::string analysis(const std::vector<std::string>& results, const std::string& eol = "\n") {
  std::string s = "Yield locus function" + eol + "--------------------" + eol + "Project:     P" + eol +
                  "Input data:  sample, <All measuring results>, From interval 1, Point 1" + eol + eol + "Preshear" +
                  eol + "   Preshear normal stress \xCF\x83_p:   2000 Pa" + eol +
                  "   Preshear stress \xCF\x84_p:   900 Pa" + eol + eol + "Shear-to-failure points" + eol;
  for (const auto& [sigma, tau] : {std::pair{"500", "400"}, {"1000", "600"}, {"1500", "800"}}) {
    s += std::string("   Shear-to-failure normal stress \xCF\x83_S:   ") + sigma + " Pa" + eol +
         "   Yield shear stress \xCF\x84_y:   " + tau + " Pa" + eol + eol;
  }
  for (const std::string& r : results) s += r + eol;
  return s;
}

// The instrument's NaN (and '-', nothing, "infinite" where a number is due) are "none":
// kept so, while cofsweep computes its own value wherever it is defined.
TEST_F(RheoCompassUndefined, AnAnalysisWithNaNGivesNoneBesideOurValue) {
  const std::string path =
      write("nan-analysis.txt", analysis({"Cohesion \xCF\x84_c:                                200 Pa",
                                          "Tensile strength \xCF\x83_t:   -", "Unconfined yield strength \xCF\x83_c:",
                                          "Major principle stress \xCF\x83_1:                  infinite Pa",
                                          "Coefficient of flowability ff_c:             NaN",
                                          "Angle of internal friction \xCF\x86_sf:             24.23\xC2\xB0",
                                          "Effective angle of internal friction \xCF\x86_e:    NaN\xC2\xB0",
                                          "Slope angle of linearized yield locus \xCF\x86_lin: 21.8\xC2\xB0",
                                          "Sample height for bulk solid density:        12.77 mm",
                                          "Bulk solid density \xCF\x81_b:                      1.541 g/cm\xC2\xB3"}));
  const YieldLocusReport r = parse_yield_locus_report(path, decode_export_text(path, cofsweep::test::slurp(path)));
  ASSERT_EQ(r.levels.size(), 1U);
  const ReportLevel& l = r.levels[0];
  EXPECT_EQ(*l.cohesion_pa, 200.0);
  EXPECT_FALSE(l.tensile_strength_pa || l.sigma_c_pa || l.sigma_1_pa || l.ff_c || l.phi_e_deg);
  EXPECT_FALSE(l.ff_c_infinite);
  EXPECT_EQ(l.given_none, (std::set<std::string>{"sigma_t_pa", "sigma_c_pa", "sigma_1_pa", "ff_c", "phi_e_deg"}));
  EXPECT_DOUBLE_EQ(*l.bulk_density_kg_m3, 1541.0);
  EXPECT_DOUBLE_EQ(*l.sample_height_m, 0.01277);

  const MeasuredData d = import_rheocompass({path}, ImportOptions{});
  EXPECT_FALSE(d.has_particle_diameter());
  EXPECT_EQ(d.metadata.at("instrument_level_1"),
            "sigma_p_pa=2000 tau_p_pa=900 c_pa=200 sigma_t_pa=none sigma_c_pa=none sigma_1_pa=none ff_c=none "
            "phi_sf_deg=24.23 phi_e_deg=none phi_lin_deg=21.8 rho_b_kg_m3=1541 sample_height_m=0.01277");
  // Ours beside: the points lie on tau = 200 + 0.4 sigma (phi_lin 21.80 deg), all defined.
  const auto loci = yield_loci(d);
  ASSERT_EQ(loci.size(), 1U);
  const YieldLocus& ours = loci[0].locus;
  EXPECT_NEAR(*ours.phi_lin_deg, 21.801, 1e-3);
  EXPECT_NEAR(*ours.cohesion_pa, 200.0, 1e-9);
  EXPECT_NEAR(*ours.tensile_strength_pa, -500.0, 1e-9);
  EXPECT_TRUE(ours.sigma_c_pa && ours.sigma_1_pa && ours.ff_c && ours.phi_e_deg);
  EXPECT_NEAR(*ours.phi_sf_deg, 24.228, 1e-3);

  // Written and read back, the level's metadata (bed included) is kept as it is.
  const std::string out = (dir_ / "m.csv").string();
  write_measured_csv(out, d);
  EXPECT_EQ(read_measured_csv(out).metadata.at("instrument_level_1"), d.metadata.at("instrument_level_1"));

  // "infinite" ff_c stays the instrument's "free flowing", not "none".
  const std::string free =
      write("free.txt", analysis({"Coefficient of flowability ff_c:   infinite     free-flowing"}));
  EXPECT_NE(import_rheocompass({free}, ImportOptions{}).metadata.at("instrument_level_1").find("ff_c=infinite"),
            std::string::npos);
}

TEST_F(RheoCompassUndefined, UndefinedMeasuredValuesOfAnAnalysisAreLeftOutOrRefused) {
  // A failure point without its stress: left out and counted.
  std::string text = analysis({});
  text.replace(text.find("600 Pa"), 6, "NaN Pa");
  const MeasuredData d = import_rheocompass({write("point.txt", text)}, ImportOptions{});
  EXPECT_EQ(d.tests.size(), 3U);  // the preshear point and two failure points
  EXPECT_NE(d.metadata.at("note").find("point.txt: 1 shear-to-failure points the instrument gives no stress for"),
            std::string::npos);
  // Without its preshear point a level cannot be read: refused with the line.
  text = analysis({});
  text.replace(text.find("2000 Pa"), 7, "NaN Pa");
  const std::string bad = write("preshear.txt", text);
  try {
    import_rheocompass({bad}, ImportOptions{});
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), bad);
    EXPECT_EQ(e.line(), 7);
    EXPECT_NE(std::string(e.what()).find("the instrument gives no value"), std::string::npos) << e.what();
  }
  // An unknown unit is still an error, NaN or not.
  const std::string unit = write("unit.txt", analysis({"Bulk solid density \xCF\x81_b:   NaN lb/ft3"}));
  EXPECT_THROW(import_rheocompass({unit}, ImportOptions{}), InputError);
}

// Interval blocks as RheoCompass writes them, with the instrument's undefined cells.
std::string nan_block(long interval, const std::vector<std::string>& rows, const std::string& eol) {
  std::string s = "Interval and data points:\t" + std::to_string(interval) + "\t" + std::to_string(rows.size()) + eol;
  s += "Interval data:\tPoint No.\tPreshear Normal Stress\tNormal Stress\tShear Stress\tGap" + eol;
  s += "\t\t[Pa]\t[Pa]\t[Pa]\t[mm]" + eol;
  for (const std::string& r : rows) s += "\t" + r + eol;
  return s + eol;
}

TEST_F(RheoCompassUndefined, NaNInfiniteDashAndEmptyCellsOfAnExportAreLeftOutAndCounted) {
  for (const bool utf16_le : {true, false}) {  // UTF-16 LE with a BOM, and UTF-8 with CRLF
    SCOPED_TRACE(utf16_le ? "UTF-16" : "UTF-8 CRLF");
    const std::string eol = "\r\n";
    const std::string text =
        "Project:\tP" + eol + "Test:\tsample" + eol + "Result:\tMeasurement 1" + eol + eol +
        nan_block(2,
                  {"1\t\t2000\t100\t12", "2\t\t2000\tNaN\t12", "3\t\tNaN\t900\t12", "4\t\t2000\t900\tNaN",
                   "5\t\t2000\t905\t", "6\t\t\t\t"},
                  eol) +
        nan_block(4,
                  {"1\t\t1000\t100\t12", "2\t\tinfinite\t600\t12", "3\t\t1000\t-\t12", "4\t\t1000\t650\t-",
                   "5\t\t1000\t300\t12"},
                  eol) +
        nan_block(6, {"1\t2000\t\t100\t12", "2\tNaN\tNaN\t800\t12", "3\t2000\t\t900\tinfinite"}, eol) +
        nan_block(8, {"1\t\t1500\t100\t12", "2\t\t1500\t700\t12"}, eol);
    const std::string path = write(utf16_le ? "nan16.txt" : "nan8.txt", utf16_le ? utf16(text, false, true) : text);
    const IntervalExport e = parse_interval_export(path, decode_export_text(path, cofsweep::test::slurp(path)));
    ASSERT_EQ(e.intervals.size(), 4U);
    EXPECT_EQ(e.intervals[0].samples.size(), 3U);  // points 1, 4 (no gap), 5 (gap empty)
    EXPECT_EQ(e.intervals[0].rows_undefined, 2);
    EXPECT_EQ(e.intervals[0].rows_without_stress, 1);
    EXPECT_EQ(e.intervals[0].undefined_cells, 1);
    EXPECT_TRUE(std::isnan(e.intervals[0].samples[1].gap_m));
    EXPECT_EQ(e.intervals[1].samples.size(), 3U);
    EXPECT_EQ(e.intervals[1].rows_undefined, 2);
    EXPECT_EQ(e.intervals[2].samples.size(), 2U);
    EXPECT_EQ(e.intervals[2].rows_undefined, 1);
    const MeasuredData d = import_rheocompass({path}, ImportOptions{});
    EXPECT_NE(d.metadata.at("note").find("5 points whose stress the instrument gives as NaN, infinite or '-' left out"),
              std::string::npos)
        << d.metadata.at("note");
    EXPECT_NE(d.metadata.at("note").find("3 other NaN, infinite or '-' cells read as not recorded"), std::string::npos);
    const auto loci = yield_loci(d);
    ASSERT_EQ(loci.size(), 1U);
    EXPECT_EQ(loci[0].locus.points.size(), 2U);
    EXPECT_EQ(loci[0].locus.points[0].tau_pa, 650.0);
  }
  // A word that is not the instrument's "no value" is still an error, with its line.
  const std::string bad = write("bad.txt", "Test:\tT\n" + nan_block(2, {"1\t\t2000\tn/a\t12"}, "\n"));
  try {
    import_rheocompass({bad}, ImportOptions{});
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 5);
    EXPECT_NE(std::string(e.what()).find("'n/a' is not a number"), std::string::npos) << e.what();
  }
}

// Several tests in one export, then the instrument's own result blocks: every test
// imported, its levels named '<Test>/level k', intervals numbered within each test, and
// the instrument's yield points kept beside ours.
std::string two_tests_export(const std::string& eol, bool named_result_test) {
  auto rows = [](double sigma, double tau0, double tau1) {
    std::vector<std::string> r;
    for (int i = 0; i < 5; ++i) {
      r.push_back(std::to_string(i + 1) + "\t\t" + std::to_string(sigma) + "\t" +
                  std::to_string(tau0 + (tau1 - tau0) * i / 4) + "\t12");
    }
    return r;
  };
  std::string s = "Project:\tPowderShear" + eol + eol;
  for (const auto& [test, scale] : {std::pair{"sample", 1.0}, {"sample consolidated", 1.2}}) {
    s += std::string("Test:\t") + test + eol + "Result:\tMeasurement 1" + eol + "Date:\t1.1.2026" + eol + eol;
    s += nan_block(2, rows(2000, 100, 900 * scale), eol) + nan_block(4, rows(1000, 100, 600 * scale), eol) +
         nan_block(6, rows(2000, 100, 900 * scale), eol) + nan_block(8, rows(1500, 100, 750 * scale), eol);
  }
  if (named_result_test) s += "Test:\tsample" + eol;
  s += "Result:\tYield locus function" + eol + "Interval and data points:\t1\t2" + eol +
       "Interval data:\tPoint No.\tShear-to-Failure Normal Stress\tYield Shear Stress" + eol + "\t\t[Pa]\t[Pa]" + eol +
       "\t1\t1000\t600" + eol + "\t2\t1500\tNaN" + eol + "\t3\t1500\t750" + eol + eol;
  s += "Result:\tFlowability" + eol + "Interval and data points:\t1\t1" + eol + "Interval data:\tPoint No.\tff_c" +
       eol + "\t1\tinfinite" + eol + "some words of the instrument" + eol;
  return s;
}

TEST_F(RheoCompassUndefined, SeveralTestsInOneExportEachImportedWithTheInstrumentsPoints) {
  for (const bool utf16_le : {true, false}) {  // UTF-16 LE with a BOM; UTF-8 with CRLF
    SCOPED_TRACE(utf16_le ? "UTF-16" : "UTF-8 CRLF");
    const std::string text = two_tests_export("\r\n", !utf16_le);
    const std::string path = write(utf16_le ? "two16.txt" : "two8.txt", utf16_le ? utf16(text, false, true) : text);
    const std::vector<IntervalExport> tests =
        parse_interval_exports(path, decode_export_text(path, cofsweep::test::slurp(path)));
    ASSERT_EQ(tests.size(), 2U);
    EXPECT_EQ(tests[0].test, "sample");
    EXPECT_EQ(tests[1].test, "sample consolidated");
    EXPECT_EQ(tests[1].project, "PowderShear");
    EXPECT_EQ(tests[1].intervals.front().number, 2);  // numbered within each test
    // The instrument's results follow the last test, or the test named before them.
    const IntervalExport& owner = tests[utf16_le ? 1 : 0];
    EXPECT_EQ(owner.instrument_results, (std::vector<std::string>{"Yield locus function", "Flowability"}));
    ASSERT_EQ(owner.instrument_points.size(), 1U);
    ASSERT_EQ(owner.instrument_points[0].size(), 2U);  // the NaN point left out
    EXPECT_EQ(owner.instrument_points[0][1].tau_pa, 750.0);
    EXPECT_TRUE(tests[utf16_le ? 0 : 1].instrument_points.empty());

    const MeasuredData d = import_rheocompass({path}, ImportOptions{});
    ASSERT_EQ(d.tests.size(), 8U);
    EXPECT_EQ(d.tests[0].id, "sample/level 1");
    EXPECT_EQ(d.tests[4].id, "sample consolidated/level 1");
    EXPECT_EQ(d.tests[4].interval, 2);
    EXPECT_EQ(d.tests[6].phase, "preshear");  // each test's phases from its own blocks
    EXPECT_EQ(d.tests[6].interval, 6);
    const std::string owner_id = utf16_le ? "sample consolidated/level 1" : "sample/level 1";
    EXPECT_EQ(d.metadata.at("instrument_level_" + owner_id), "yield_points_pa=1000:600,1500:750");
    EXPECT_NE(d.metadata.at("phase_source")
                  .find(std::string(utf16_le ? "two16.txt" : "two8.txt") +
                        " test 'sample consolidated': from the interval pattern"),
              std::string::npos)
        << d.metadata.at("phase_source");
    const auto loci = yield_loci(d);
    ASSERT_EQ(loci.size(), 2U);
    EXPECT_EQ(loci[1].test, "sample consolidated/level 1");
    EXPECT_NEAR(loci[1].locus.points[0].tau_pa, 720.0, 1e-9);
    // Written and read back: two tests, intervals repeating across them.
    const std::string out = (dir_ / "two.csv").string();
    write_measured_csv(out, d);
    EXPECT_EQ(yield_loci(read_measured_csv(out)).size(), 2U);
  }
}

TEST_F(RheoCompassUndefined, SeveralTestsRefusedWhereTheyCannotBeTold) {
  auto expect = [&](const std::string& text, long line, const std::string& words) {
    SCOPED_TRACE(words);
    const std::string path = write("bad-two.txt", text);
    try {
      import_rheocompass({path}, ImportOptions{});
      ADD_FAILURE();
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.line(), line) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  const std::string one = nan_block(2, {"1\t\t2000\t100\t12"}, "\n");
  expect("Test:\tA\nResult:\tMeasurement 1\n" + one + "Result:\tMeasurement 2\n" + one, 8,
         "a second 'Result:' in one test ('A')");
  expect("Test:\tA\nResult:\tYield locus function\n" + one, 2, "before any measured interval");
  expect("Test:\tA\n" + one + "Test:\tB\nResult:\tMeasurement 1\n", 7,
         "no 'Interval and data points:' block in test 'B'");
  expect("Test:\tA\n" + one + "Test:\tA\n" + one, 8, "a test measured before");
}
}  // namespace
