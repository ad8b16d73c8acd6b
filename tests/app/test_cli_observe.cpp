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
  EXPECT_EQ(csv.rfind("# cofsweep-measured: 2\n", 0), 0U);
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

  r = run("import '" + kExport + "' -o out.csv");  // the particle diameter is required
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));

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

TEST_F(CliObserve, HelpExplainsWithAnExample) {
  for (const char* command : {"import", "locus"}) {
    const CommandResult r = run(std::string(command) + " --help");
    EXPECT_EQ(r.exit_code, 0) << command;
    EXPECT_NE(r.out.find("Example: cofsweep " + std::string(command)), std::string::npos) << r.out;
  }
}

}  // namespace
