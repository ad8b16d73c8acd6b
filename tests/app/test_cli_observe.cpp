// `cofsweep import` and `cofsweep locus` as a user meets them: the real measurement in,
// the instrument's numbers out, exit code 2 with file and line and nothing written on
// bad input, a failed JSON write an error.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using cofsweep::test::slurp;

const std::string kData = COFSWEEP_TEST_DATA_DIR;
const std::string kExport = kData + "/rheocompass/glass-beads-0.5mm-mineral-oil.cut.txt";
const std::string kOilAnalysis = kData + "/measured/glass-beads-0.5mm-mineral-oil.rheocompass-summary.txt";
const std::string kWaterAnalysis = kData + "/measured/glass-beads-0.5mm-water.rheocompass-summary.txt";

using cofsweep::test::CommandResult;
class CliObserve : public cofsweep::test::CommandTest {};

TEST_F(CliObserve, ImportsTheMeasurementAndTheLocusReproducesTheInstrument) {
  CommandResult r = run("import '" + kExport + "' '" + kOilAnalysis + "' --particle-diameter 0.0005 -o m.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("1 preshear level(s), 7 preshear and 7 shear-to-failure intervals"), std::string::npos) << r.out;
  const std::string csv = slurp(dir_ / "m.csv");
  EXPECT_EQ(csv.rfind("# cofsweep-measured: 3\n", 0), 0U);
  EXPECT_NE(csv.find("# particle_diameter_m: 0.0005\n"), std::string::npos);
  EXPECT_NE(csv.find("test,phase,interval,point,normal_stress_pa,shear_stress_pa\n1,preshear,2,776,8961.6,2602.7\n"),
            std::string::npos);
  r = run("measured m.csv");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("test 1 shear interval 28: 9 samples"), std::string::npos) << r.out;

  r = run("locus m.csv --json locus.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("phi_lin (deg)                   25.90            25.9"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(3706.1, 1704.0)"), std::string::npos) << r.out;
  const std::string json = slurp(dir_ / "locus.json");
  EXPECT_EQ(json.rfind("{\"levels\": [\n  {\"test\": \"1\", \"sigma_pre_pa\": ", 0), 0U) << json;
  EXPECT_NE(json.find("\"points\": [[3706.1, 1704], [4266.6, 2004.1], "), std::string::npos) << json;
  EXPECT_NE(json.find("\"ff_c\": null"), std::string::npos) << json;
  EXPECT_NE(json.find("\"cohesion_pa\": 0,"), std::string::npos) << json;
  for (const auto& entry : fs::directory_iterator(dir_.path())) {
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
  }
}

TEST_F(CliObserve, TheWaterAnalysisAloneGivesFiveLevelsWithNullsWhereUndefined) {
  CommandResult r = run("import '" + kWaterAnalysis + "' --particle-diameter 5e-4 -o w.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run("locus w.csv --json w.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("5 preshear levels"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sigma_1 (Pa, tangent)"), std::string::npos) << r.out;  // level 4's fallback circle
  const std::string json = slurp(dir_ / "w.json");
  std::size_t levels = 0;
  for (std::size_t pos = json.find("{\"test\""); pos != std::string::npos; pos = json.find("{\"test\"", pos + 1)) ++levels;
  EXPECT_EQ(levels, 5U);
  EXPECT_NE(json.find("\"circle_at_preshear_sigma\": true"), std::string::npos);

  // A measured file without a preshear: nulls for what needs it.
  write("shear-only.csv",
        "# cofsweep-measured: 2\n# particle_diameter_m: 0.0005\ntest,phase,interval,normal_stress_pa,shear_stress_pa\n"
        "1,shear,2,1000,700\n1,shear,4,2000,1100\n");
  r = run("locus shear-only.csv --json s.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string s = slurp(dir_ / "s.json");
  EXPECT_NE(s.find("\"sigma_pre_pa\": null, \"tau_pre_pa\": null"), std::string::npos) << s;
  EXPECT_NE(s.find("\"sigma_1_pa\": null, \"ff_c\": null, \"phi_e_deg\": null, \"phi_sf_deg\": null"), std::string::npos)
      << s;
  EXPECT_NE(r.out.find("no preshear"), std::string::npos) << r.out;
}

TEST_F(CliObserve, BadInputExitsWithTwoNamesFileAndLineAndWritesNothing) {
  write("bad.txt",
                                "Project:\tP\nTest:\tT\n\nInterval and data points:\t2\t1\n"
                                "Interval data:\tPoint No.\tNormal Stress\tShear Stress\n\t\t[Pa]\t[Pa]\n\t1\t9000\tx\n");
  CommandResult r = run("import bad.txt --particle-diameter 0.0005 -o out.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.txt:7: column 'Shear Stress': 'x' is not a number"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));

  r = run("import '" + kExport + "' '" + kWaterAnalysis + "' --particle-diameter 0.0005 -o out.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(kWaterAnalysis + ":13: interval 30 is not in the export"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));


  // Two measurements in one test of an export: refused with its line, nothing written.
  write("two-results.txt",
        "Test:\tA\nResult:\tMeasurement 1\nInterval and data points:\t2\t1\n"
        "Interval data:\tPoint No.\tNormal Stress\tShear Stress\n\t\t[Pa]\t[Pa]\n\t1\t9000\t100\n"
        "Result:\tMeasurement 2\n");
  r = run("import two-results.txt -o out.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("two-results.txt:7: a second 'Result:' in one test ('A')"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));
  r = run("locus two-results.txt --json out.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir_ / "out.json"));

  write("exists.csv", "keep");
  r = run("import '" + kOilAnalysis + "' --particle-diameter 0.0005 -o exists.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--force"), std::string::npos);
  EXPECT_EQ(slurp(dir_ / "exists.csv"), "keep");

  write("bad.csv", "# cofsweep-measured: 2\n# particle_diameter_m: 0.0005\ntest,normal_stress_pa,shear_stress_pa\n1,-5,1\n");
  r = run("locus bad.csv --json out.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.csv:4: column 'normal_stress_pa': negative normal stress"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.json"));
}

TEST_F(CliObserve, AFailedJsonWriteIsAnError) {
  ASSERT_EQ(run("import '" + kOilAnalysis + "' --particle-diameter 0.0005 -o m.csv").exit_code, 0);
  const CommandResult r = run("locus m.csv --json no-such-dir/locus.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("no-such-dir/locus.json: cannot write"), std::string::npos) << r.err;
}

// A yield locus needs no particle diameter: import runs without one (format version 3) and
// locus reads the instrument's files directly, told from a measured CSV by their content.
TEST_F(CliObserve, NoDiameterNeededAndLocusReadsTheInstrumentFilesDirectly) {
  CommandResult r = run("import '" + kExport + "' '" + kOilAnalysis + "' -o m.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = slurp(dir_ / "m.csv");
  EXPECT_EQ(csv.rfind("# cofsweep-measured: 3\n", 0), 0U);
  EXPECT_EQ(csv.find("particle_diameter_m"), std::string::npos);
  const CommandResult via_csv = run("locus m.csv --json a.json");
  ASSERT_EQ(via_csv.exit_code, 0) << via_csv.err;
  // The export under a .csv name and the measured CSV under a .txt name: content decides.
  fs::copy_file(kExport, dir_ / "export.csv");
  fs::copy_file(dir_ / "m.csv", dir_ / "measured.txt");
  const CommandResult direct = run("locus export.csv '" + kOilAnalysis + "' --json b.json");
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  EXPECT_NE(direct.out.find("phi_lin (deg)                   25.90            25.9"), std::string::npos) << direct.out;
  EXPECT_NE(direct.out.find("read directly from the instrument's files"), std::string::npos) << direct.out;
  EXPECT_EQ(slurp(dir_ / "a.json"), slurp(dir_ / "b.json"));
  const CommandResult renamed = run("locus measured.txt");
  ASSERT_EQ(renamed.exit_code, 0) << renamed.err;
  EXPECT_NE(renamed.out.find("phi_lin (deg)                   25.90            25.9"), std::string::npos);
  // The instrument's bed and its numbers in the JSON beside ours.
  const std::string json = slurp(dir_ / "a.json");
  EXPECT_NE(json.find("\"instrument\": {\"c_pa\": 0, \"ff_c\": null, "), std::string::npos) << json;
  EXPECT_NE(json.find("\"rho_b_kg_m3\": 1489, \"sample_height_m\": 0.01232"), std::string::npos) << json;
  EXPECT_NE(via_csv.out.find("rho_b (kg/m3)"), std::string::npos) << via_csv.out;
  // A measured CSV is read alone.
  r = run("locus m.csv '" + kOilAnalysis + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("a second input after a measured CSV"), std::string::npos) << r.err;
}

// Where the instrument gives no value (NaN), its column says none and the JSON null; ours is
// computed where it is defined.
TEST_F(CliObserve, TheInstrumentsNaNIsNoneBesideOurValue) {
  write("nan.txt",
        "Yield locus function\n--------------------\nProject:   P\nInput data:   s, <All measuring results>\n\n"
        "Preshear\n   Preshear normal stress \xCF\x83_p:   2000 Pa\n   Preshear stress \xCF\x84_p:   900 Pa\n\n"
        "Shear-to-failure points\n"
        "   Shear-to-failure normal stress \xCF\x83_S:   500 Pa\n   Yield shear stress \xCF\x84_y:   400 Pa\n"
        "   Shear-to-failure normal stress \xCF\x83_S:   1500 Pa\n   Yield shear stress \xCF\x84_y:   800 Pa\n\n"
        "Cohesion \xCF\x84_c:   200 Pa\nEffective angle of internal friction \xCF\x86_e:    NaN\xC2\xB0\n"
        "Coefficient of flowability ff_c:   -\nBulk solid density \xCF\x81_b:   1.6 g/cm\xC2\xB3\n");
  CommandResult r = run("locus nan.txt --json nan.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("phi_e (deg)"), std::string::npos);
  const std::string phi_e = r.out.substr(r.out.find("phi_e (deg)"), r.out.find('\n', r.out.find("phi_e (deg)")) - r.out.find("phi_e (deg)"));
  EXPECT_NE(phi_e.find("none"), std::string::npos) << phi_e;
  EXPECT_EQ(phi_e.find(" - "), std::string::npos) << phi_e;  // ours is defined
  EXPECT_NE(r.out.find("1600"), std::string::npos) << r.out;
  const std::string json = slurp(dir_ / "nan.json");
  EXPECT_NE(json.find("\"instrument\": {\"c_pa\": 200, \"ff_c\": null, \"phi_e_deg\": null, \"rho_b_kg_m3\": 1600"),
            std::string::npos)
      << json;
  EXPECT_EQ(json.find("\"phi_e_deg\": null, \"phi_sf"), std::string::npos) << json;  // ours is a number
  // The same through import: kept as none in the measured file.
  ASSERT_EQ(run("import nan.txt -o nan.csv").exit_code, 0);
  EXPECT_NE(slurp(dir_ / "nan.csv").find("phi_e_deg=none"), std::string::npos);
  // A NaN in the measured CSV itself stays an error.
  write("nan.csv2", "# cofsweep-measured: 3\ntest,normal_stress_pa,shear_stress_pa\n1,NaN,1\n");
  r = run("locus nan.csv2 --json x.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("nan.csv2:3: column 'normal_stress_pa': 'NaN' is not a finite number"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.json"));
}

// An export of two tests imported as '<Test>/level k'; `fit --test` names what it takes and
// refuses (exit 2, nothing written) a name that is no test of the data. (A fit that runs
// needs the DEM: checked by hand, its stderr says "fitted to 1 of 2 measured tests: 'A/level 1'
// (chosen by --test)" and that the config's particle diameter was taken.)
TEST_F(CliObserve, TwoTestsInOneExportAndFitChoosesByTestName) {
  std::string text = "Project:\tP\r\n";
  for (const char* test : {"A", "B"}) {
    text += std::string("Test:\t") + test + "\r\nResult:\tMeasurement 1\r\n";
    for (const auto& [interval, sigma] : {std::pair{2, 2000}, {4, 1000}, {6, 2000}, {8, 1500}}) {
      text += "Interval and data points:\t" + std::to_string(interval) + "\t12\r\nInterval data:\tPoint No.\tNormal Stress\tShear Stress\r\n\t\t[Pa]\t[Pa]\r\n";
      for (int i = 1; i <= 12; ++i) {
        text += "\t" + std::to_string(i) + "\t" + std::to_string(sigma) + "\t" + std::to_string(sigma * 0.4 + i) + "\r\n";
      }
      text += "\r\n";
    }
  }
  text += "Result:\tYield locus function\r\nInterval and data points:\t1\t1\r\nInterval data:\tPoint No.\tNormal Stress\tShear Stress\r\n"
          "\t\t[Pa]\t[Pa]\r\n\t1\t1000\t412\r\n\t2\t1500\t612\r\n";
  write("two.txt", text);
  CommandResult r = run("import two.txt -o two.csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("2 preshear level(s)"), std::string::npos) << r.out;
  r = run("locus two.txt");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("level 1 (test A/level 1)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("level 2 (test B/level 1)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the instrument's own yield points (sigma:tau in Pa): 1000:412 1500:612"), std::string::npos) << r.out;
  const std::string config = kData + "/../../configs/glass-beads-seed.toml";
  r = run("fit --measured two.csv --config '" + config + "' --test C -o fit.h5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--test: 'C' names no test of the measured data (its tests: 'A/level 1', 'B/level 1')"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "fit.h5"));
}

TEST_F(CliObserve, HelpExplainsWithAnExample) {
  for (const char* command : {"import", "locus"}) {
    const CommandResult r = run(std::string(command) + " --help");
    EXPECT_EQ(r.exit_code, 0) << command;
    EXPECT_NE(r.out.find("Example: cofsweep " + std::string(command)), std::string::npos) << r.out;
  }
}

}  // namespace
