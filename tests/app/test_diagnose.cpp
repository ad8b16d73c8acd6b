// cofsweep diagnose end to end, as users run it, on blind measurements made by the
// project's own DEM (cofsweep case with a hidden effect, then export-measured with noise)
// in the small soft cell, whose seed scatter hides small effects: so the CI panel's
// strengths are large (docs/diagnosis.md, "CI panel"). The draws' seeds are fixed, so each
// outcome is fixed for each of the two code paths of the contact loop; both were checked.
#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>

#include "store/archive.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using cofsweep::test::CommandResult;

const std::string kSmallCase = std::string(COFSWEEP_TEST_DATA_DIR) + "/small-case.toml";

class Diagnose : public cofsweep::test::CommandTest {
 protected:
  // The truth: the small case at mu with an effect (--set arguments), three
  // shear-to-failure points, exported blind with 1 % noise per stress.
  void make_measurement(const std::string& effect, int seed, const std::string& csv) {
    const CommandResult c = run("case '" + kSmallCase + "' --set mu=0.25 --set seed=" + std::to_string(seed) + " " +
                                effect + " --set 'failure_sigma_pa=[600, 1000, 1400]' -q --force -o truth.h5");
    ASSERT_EQ(c.exit_code, 0) << c.err;
    const CommandResult e =
        run("export-measured truth.h5 --noise 0.01 --noise-seed " + std::to_string(seed) + " --force -o " + csv);
    ASSERT_EQ(e.exit_code, 0) << e.err;
  }
  // `interrupt_after_s` > 0: SIGINT to mpirun after that many seconds (timeout(1)).
  CommandResult diagnose(const std::string& args, int interrupt_after_s = 0) {
    return cofsweep::test::run_in(
        dir_.path(), interrupt_after_s > 0 ? "timeout" : "env",
        (interrupt_after_s > 0 ? "-s INT " + std::to_string(interrupt_after_s) + " env " : std::string()) +
            "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun -n 3 --oversubscribe '" +
            std::string(COFSWEEP_BINARY) + "' diagnose --config '" + kSmallCase + "' --set seed=50000 -q " + args);
  }
  static double number_after(const std::string& text, const std::string& key) {
    const auto at = text.find("\"" + key + "\": ");
    return at == std::string::npos ? std::nan("") : std::stod(text.substr(at + key.size() + 4));
  }
};

// A hidden SJKR cohesion (k_c = 2e5 J/m^3, F_s/F_n at the preshear 1.98 against 0.78
// without): the cause is named, its k_c interval holds the truth, the held-out error
// falls by far more than 30 %; /diagnosis and the report hold the same answer. (At
// 1.5e5 the cross-validation gain of a resumed run, 2.4 nats, fell once below the 2.7
// nats' threshold: with one level the folds are its three yield points. At 2e5 two runs
// gave 7.6 and 8.3 nats.)
TEST_F(Diagnose, AHiddenCohesionIsNamedWithItsStrength) {
  make_measurement("--set cohesion_model=sjkr --set k_c=2e5 --set settle_cohesion=off", 311, "m.csv");
  const CommandResult r = diagnose("--measured m.csv --candidates cohesion,rolling_resistance -o d.h5 --report rep");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  const std::regex line(R"(cause: cohesion \(k_c = ([0-9.e+-]+) \[([0-9.e+-]+), ([0-9.e+-]+)\]\); held-out error ([0-9]+) Pa -> ([0-9]+) Pa; ([0-9]+) simulations\n$)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, line)) << r.out;
  EXPECT_LE(std::stod(m[2]), 2e5);
  EXPECT_GE(std::stod(m[3]), 2e5);
  EXPECT_LE(std::stod(m[5]), 0.7 * std::stod(m[4]));  // the held-out error falls by 30 % or more
  const std::string json = cofsweep::test::slurp(dir_ / "rep" / "diagnosis.json");
  EXPECT_NE(json.find("\"cause\": \"cohesion\""), std::string::npos) << json;
  EXPECT_GE(number_after(json, "gain"), 1 / 0.7);
  EXPECT_TRUE(fs::exists(dir_ / "rep" / "diagnosis.md"));
  // The figures: in the report, and from the archive by plot (residuals, stresses, the
  // candidates' steps against the misfit).
  const std::string svg = cofsweep::test::slurp(dir_ / "rep" / "diagnosis.svg");
  EXPECT_NE(svg.find("standardized residuals per feature"), std::string::npos);
  EXPECT_NE(svg.find("step against the base model"), std::string::npos);
  const CommandResult plotted = run("plot d.h5 -o d.svg");
  ASSERT_EQ(plotted.exit_code, 0) << plotted.err;
  EXPECT_NE(cofsweep::test::slurp(dir_ / "d.svg").find("diagnosis (cohesion): standardized residuals"), std::string::npos);
  // The set-up's corrections are stated, with the simulated cell in particle diameters.
  EXPECT_NE(json.find("\"cell_size\": {\"applied\": false, \"simulated_cell_dp\": "), std::string::npos) << json;
  EXPECT_NE(json.find("\"rate\": {\"applied\": false"), std::string::npos) << json;
  const auto group = cofsweep::store::read_result_group((dir_ / "d.h5").string(), "diagnosis");
  ASSERT_TRUE(group.has_value());
  std::string cause;
  for (const auto& [k, v] : group->texts) {
    if (k == "cause") cause = v;
  }
  EXPECT_EQ(cause, "cohesion");
  // Every model's fit is stored as a /fit-shaped group; the archive's rows carry the model.
  // (rolling resistance's only when its screening let it be fitted).
  std::vector<std::string> names;
  for (const auto& g : group->groups) names.push_back(g.name);
  ASSERT_GE(names.size(), 2U);
  EXPECT_EQ(names[0], "base");
  EXPECT_EQ(names[1], "candidate_cohesion");
  // The screening: both candidates stepped, cohesion fitted.
  EXPECT_NE(json.find("{\"cause\": \"cohesion\", \"step\": "), std::string::npos) << json;
  EXPECT_NE(json.find("{\"cause\": \"rolling_resistance\", \"step\": "), std::string::npos) << json;
  EXPECT_NE(json.find("\"z_base\": "), std::string::npos) << json;
  const cofsweep::store::ArchiveReader archive((dir_ / "d.h5").string());
  std::size_t done = 0;
  for (const auto& row : archive.rows()) done += row.status == cofsweep::store::CaseStatus::Done;
  EXPECT_EQ(std::to_string(done), m[6].str());
  // Interrupted while the candidates run (the base fit takes about a third of the time)
  // and resumed: the done cases count, the rest is chosen anew (as a fit's resume: the
  // simulations in flight at the interrupt are proposed again from the state the done
  // ones give, so the figures can differ a little), and the answer holds.
  // One cause at most here (--max-causes 1): the forward step's pair would double this
  // run's cost; it is tested on the synthetic model (test_calibrate) and by the first run.
  const CommandResult killed =
      diagnose("--measured m.csv --candidates cohesion,rolling_resistance --max-causes 1 -o k.h5", 25);
  EXPECT_NE(killed.exit_code, 0) << "finished within 25 s: the resume below starts from a done archive";
  const CommandResult resumed =
      diagnose("--measured m.csv --candidates cohesion,rolling_resistance --max-causes 1 -o k.h5 --resume");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  std::printf("resumed: %s", resumed.out.c_str());
  std::smatch again;
  ASSERT_TRUE(std::regex_search(resumed.out, again, line)) << resumed.out;
  EXPECT_LE(std::stod(again[2]), 2e5);
  EXPECT_GE(std::stod(again[3]), 2e5);
  EXPECT_LE(std::stod(again[5]), 0.7 * std::stod(again[4]));
}

// Without an effect the answer is none, and the base model's misfit is within its noise.
TEST_F(Diagnose, WithoutAnEffectTheAnswerIsNone) {
  make_measurement("--set mu_r=0.06", 312, "m.csv");
  const CommandResult r = diagnose("--measured m.csv --candidates cohesion,rolling_resistance -o d.h5 --report rep");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.out.c_str());
  EXPECT_NE(r.out.find("cause: none;"), std::string::npos) << r.out;
  const std::string json = cofsweep::test::slurp(dir_ / "rep" / "diagnosis.json");
  EXPECT_NE(json.find("\"cause\": \"none\""), std::string::npos) << json;
}

// Bad input: exit 2, a message, nothing written.
TEST_F(Diagnose, BadInputIsExitTwoAndWritesNothing) {
  make_measurement("", 313, "locus.csv");
  std::string csv = cofsweep::test::slurp(dir_ / "locus.csv");
  // The preshear interval alone: one feature, fewer than two per fitted parameter.
  write("steady.csv", csv.substr(0, csv.find("\n1,shear") + 1));
  struct Bad {
    std::string args, message;
  };
  for (const Bad& b : {Bad{"--measured steady.csv", "at least two features per fitted parameter"},
                       Bad{"--measured locus.csv --candidates cohesoin", "did you mean 'cohesion'"},
                       Bad{"--measured locus.csv --candidates cohesion,cohesion", "is given twice"},
                       Bad{"--measured locus.csv --set cohesion_model=sjkr --candidates capillary_cohesion",
                           "one cohesion model at a time"}}) {
    const CommandResult r = diagnose(b.args + " -o bad.h5 --report bad");
    EXPECT_EQ(r.exit_code, 2) << b.args << "\n" << r.err;
    EXPECT_NE(r.err.find(b.message), std::string::npos) << b.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "bad.h5")) << b.args;
    EXPECT_FALSE(fs::exists(dir_ / "bad")) << b.args;
  }
}

}  // namespace
