// Sweep configs: axes, ranges, explicit cases, errors with file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/input_error.h"
#include "config/case_config.h"
#include "config/schema.h"
#include "config/sweep_config.h"
#include "test_files.h"

namespace cofsweep::config {
namespace {

class SweepConfigTest : public ::testing::Test {
 protected:
  std::string write(const std::string& text) { return dir_.write("sweep.toml", text); }
  std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
    try {
      load_sweep_config(write(text), overrides);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  test::TempDir dir_;
};

TEST_F(SweepConfigTest, GridIsTheProductOfTheAxesWithSeedsInnermost) {
  const auto spec = load_sweep_config(write("[sweep]\nseeds = 2\n[sweep.axes]\nmu = [0.1, 0.2]\n"
                                            "sigma_pre_pa = { from = 1000.0, to = 3000.0, count = 3 }\n"),
                                      {});
  const auto cases = expand_cases(spec);
  ASSERT_EQ(cases.size(), 12u);
  EXPECT_EQ(cases[0].parameters.particle_particle.sliding_friction, 0.1);
  EXPECT_EQ(cases[0].parameters.sigma_pre_pa, 1000.0);
  EXPECT_EQ(cases[1].parameters.seed, cases[0].parameters.seed + 1);
  EXPECT_EQ(cases[2].parameters.sigma_pre_pa, 2000.0);
  EXPECT_EQ(cases[6].parameters.particle_particle.sliding_friction, 0.2);
  EXPECT_EQ(cases[11].case_id, "000011");
  EXPECT_EQ(swept_columns(spec), (std::vector<std::string>{"mu", "sigma_pre_pa"}));
}

TEST_F(SweepConfigTest, RangesByStepAndCellDiameterInParticleDiameters) {
  const auto spec = load_sweep_config(write("[fill]\nparticle_count = 0\nbed_height_m = 0.003\n[sweep]\n[sweep.axes]\n"
                                            "cell_diameter_dp = [10, 20]\nmu = { from = 0.1, to = 0.3, step = 0.1 }\n"),
                                      {});
  const auto cases = expand_cases(spec);
  ASSERT_EQ(cases.size(), 6u);
  EXPECT_DOUBLE_EQ(cases[0].parameters.cell.cell_diameter_m, 10 * 5e-4);
  EXPECT_DOUBLE_EQ(cases[3].parameters.cell.cell_diameter_m, 20 * 5e-4);
  EXPECT_NEAR(cases[2].parameters.particle_particle.sliding_friction, 0.3, 1e-12);
  EXPECT_GT(cases[3].expected_cost, 3 * cases[0].expected_cost) << "the larger cell costs more";
}

TEST_F(SweepConfigTest, ExplicitCaseList) {
  const auto spec =
      load_sweep_config(write("[sweep]\n[[sweep.case]]\nmu = 0.15\nseed = 7\n[[sweep.case]]\nmu_r = 0.1\n"), {});
  const auto cases = expand_cases(spec);
  ASSERT_EQ(cases.size(), 2u);
  EXPECT_EQ(cases[0].parameters.particle_particle.sliding_friction, 0.15);
  EXPECT_EQ(cases[0].parameters.seed, 7u);
  EXPECT_EQ(dem::get_sub_model_parameter(cases[1].parameters.particle_particle.sub_models, "rolling_friction"), 0.1);
}

TEST_F(SweepConfigTest, ErrorsNameTheLine) {
  EXPECT_NE(error_of("[contact]\nsliding_friction = 0.2\n").find("no [sweep] table"), std::string::npos);
  std::string e = error_of("[sweep]\n[sweep.axes]\nmuu = [0.1]\n");
  EXPECT_NE(e.find(":3: unknown sweep axis 'muu'; did you mean 'mu'?"), std::string::npos) << e;
  e = error_of("[sweep]\n[sweep.axes]\nmu = [0.1, -0.5]\n");
  EXPECT_NE(e.find(":3: 'contact.sliding_friction' = -0.5 must be in [0, 10]"), std::string::npos) << e;
  e = error_of("[sweep]\nseeds = 0\n");
  EXPECT_NE(e.find(":2: sweep.seeds must be an integer"), std::string::npos) << e;
  e = error_of("[sweep]\nfrobnicate = 1\n");
  EXPECT_NE(e.find(":2: unknown key 'sweep.frobnicate'"), std::string::npos) << e;
  e = error_of("[sweep]\n[sweep.axes]\nmu = { from = 0.1, to = 0.3 }\n");
  EXPECT_NE(e.find("a range needs from, to and one of count or step"), std::string::npos) << e;
  e = error_of("[sweep]\n[sweep.axes]\ncell_diameter_dp = [10, 20]\n");
  EXPECT_NE(e.find("fill.particle_count is fixed"), std::string::npos) << e;
  e = error_of("[sweep]\n[sweep.axes]\nmu = [0.1, 0.2]\n", {"mu=0.3"});
  EXPECT_NE(e.find("is a swept axis"), std::string::npos) << e;
  e = error_of("[sweep]\n[sweep.axes]\ndt = [1e-6, 1e-3]\n");
  EXPECT_NE(e.find("case 000001: time step"), std::string::npos) << e;
}

TEST_F(SweepConfigTest, BuiltInQuickDefaultLoads) {
  const auto spec = load_sweep_config("", {});
  EXPECT_EQ(spec.name, "quick-default");
  EXPECT_EQ(expand_cases(spec).size(), 8u);
  EXPECT_NE(spec.config_text.find("[sweep.axes]"), std::string::npos);
}

}  // namespace
}  // namespace cofsweep::config

namespace cofsweep::config {
namespace {

// Every config shipped in configs/ loads and validates (docs and code agree).
TEST(ShippedConfigs, AllLoad) {
  std::size_t n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(COFSWEEP_CONFIG_DIR)) {
    if (entry.path().extension() != ".toml") continue;
    std::ifstream in(entry.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("[sweep]") != std::string::npos) {
      const auto spec = load_sweep_config(entry.path().string(), {});
      EXPECT_GT(expand_cases(spec).size(), 1u) << entry.path();
    } else {
      load_case_config(entry.path().string(), {});
    }
    ++n;
  }
  EXPECT_GE(n, 5u);
}

// The tutorial fits with the default sweep's cell as a case config (docs/tutorial.md): the
// two must stay one cell, value for value.
TEST(ShippedConfigs, TheTutorialCellIsTheQuickDefaultsCell) {
  const auto tutorial = load_case_config(COFSWEEP_CONFIG_DIR "/../examples/tutorial-cell.toml", {});
  const auto quick = load_sweep_config("", {});
  EXPECT_EQ(to_toml(tutorial.parameters), to_toml(quick.base));
}

}  // namespace
}  // namespace cofsweep::config
