// Config reading: every key of the schema, errors with file, line and allowed range,
// --set overrides by full key or short name.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "config/case_config.h"
#include "dem/contact/registry.h"
#include "test_files.h"
#include "common/input_error.h"
#include "config/schema.h"

namespace cofsweep::config {
namespace {

class ConfigTest : public ::testing::Test {
 protected:
  std::string write(const std::string& text) { return dir_.write("case.toml", text); }
  // Loads and returns the error message ("" if it loaded).
  std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
    try {
      load_case_config(write(text), overrides);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  test::TempDir dir_;
};

TEST_F(ConfigTest, ReadsValuesAndKeepsDefaultsElsewhere) {
  const auto c = load_case_config(write("[contact]\nsliding_friction = 0.35\nrolling_model = \"cdt\"\n"
                                        "[servo]\nsigma_pre_pa = 1500\n[fill]\nparticle_count = 1000\n"),
                                  {});
  EXPECT_EQ(c.parameters.particle_particle.sliding_friction, 0.35);
  EXPECT_EQ(c.parameters.rolling_model, "cdt");
  EXPECT_EQ(c.parameters.sigma_pre_pa, 1500.0);  // an integer is accepted for a real key
  EXPECT_EQ(c.parameters.particle_count, 1000u);
  EXPECT_EQ(c.parameters.particle_diameter_m, shear::CaseParameters{}.particle_diameter_m);
  // Walls follow the particle friction unless set.
  EXPECT_EQ(c.parameters.particle_wall().sliding_friction, 0.35);
}

// The cohesion model is chosen by name; a cohesion coefficient without its model would
// be ignored, so it is refused with the key to set (before the choice was explicit,
// k_c > 0 alone switched SJKR on).
TEST_F(ConfigTest, CohesionModelIsChosenByNameAndItsCoefficientsNeedIt) {
  const auto c = load_case_config(write("[contact]\ncohesion_model = \"sjkr\"\ncohesion_energy_density_j_m3 = 2e4\n"
                                        "[wall]\ncohesion_energy_density_j_m3 = 1e4\n"),
                                  {});
  EXPECT_EQ(c.parameters.cohesion_model, "sjkr");
  EXPECT_EQ(dem::get_sub_model_parameter(c.parameters.particle_particle.sub_models, "cohesion_energy_density_j_m3"), 2e4);
  EXPECT_EQ(dem::get_sub_model_parameter(c.parameters.particle_wall().sub_models, "cohesion_energy_density_j_m3"), 1e4);
  const std::string e = error_of("[contact]\ncohesion_energy_density_j_m3 = 2e4\n");
  EXPECT_NE(e.find("contact.cohesion_energy_density_j_m3 = 2e+04 is a coefficient of the cohesion model \"sjkr\""),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("set contact.cohesion_model = \"sjkr\""), std::string::npos) << e;
  EXPECT_NE(error_of("", {"k_c_wall=5"}).find("wall.cohesion_energy_density_j_m3 = 5"), std::string::npos);
  EXPECT_NE(error_of("[contact]\ncohesion_model = \"glue\"\n").find("must be one of \"none\" \"sjkr\" \"capillary\""),
            std::string::npos);
  EXPECT_EQ(error_of("[contact]\ncohesion_model = \"capillary\"\nsurface_tension_n_m = 0.03\n"), "");
}

TEST_F(ConfigTest, UnknownKeyNamesFileLineAndSuggestion) {
  const std::string e = error_of("[contact]\nrestitution = 0.8\nslidng_friction = 0.2\n");
  EXPECT_NE(e.find("case.toml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'contact.slidng_friction'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'contact.sliding_friction'"), std::string::npos) << e;
  EXPECT_NE(error_of("[nonsense]\nx = 1\n").find("case.toml:2:"), std::string::npos);
  EXPECT_NE(error_of("mu = 0.2\n").find("belongs in its table: write it as [contact] sliding_friction"), std::string::npos);
  EXPECT_NE(error_of("frob = 0.2\n").find("keys belong in tables"), std::string::npos);
}

TEST_F(ConfigTest, WrongTypeAndOutOfRangeNameTheAllowedValues) {
  std::string e = error_of("[contact]\nsliding_friction = \"high\"\n");
  EXPECT_NE(e.find("case.toml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("must be number, got a string"), std::string::npos) << e;
  e = error_of("\n[contact]\nrestitution = 1.5\n");
  EXPECT_NE(e.find("case.toml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("must be in (0, 1]"), std::string::npos) << e;
  e = error_of("[fill]\nparticle_count = 12.5\n");
  EXPECT_NE(e.find("must be integer, got a floating-point number"), std::string::npos) << e;
  e = error_of("[contact]\nrolling_model = \"spring\"\n");
  EXPECT_NE(e.find("must be one of \"none\" \"epsd2\" \"cdt\""), std::string::npos) << e;
  e = error_of("[servo]\nsigma_pre_pa = -5\n");
  EXPECT_NE(e.find("Pa"), std::string::npos) << e;
}

TEST_F(ConfigTest, TomlSyntaxErrorHasItsLine) {
  const std::string e = error_of("[contact]\nsliding_friction = 0.2\nrestitution = = 3\n");
  EXPECT_NE(e.find("case.toml:3:"), std::string::npos) << e;
}

TEST_F(ConfigTest, InconsistentCaseIsAnInputError) {
  const std::string e = error_of("[numerics]\ntime_step_s = 1e-4\n");
  EXPECT_NE(e.find("Rayleigh time"), std::string::npos) << e;
  EXPECT_NE(error_of("[cell]\nlid_start_height_m = 0.02\n").find("lid_start_height_m"), std::string::npos);
}

TEST_F(ConfigTest, SetOverridesByKeyOrShortName) {
  const auto c = load_case_config(write("[contact]\nsliding_friction = 0.35\n"),
                                  {"mu=0.1", "servo.sigma_pre_pa=1000", "seed=7", "rolling_model=none"});
  EXPECT_EQ(c.parameters.particle_particle.sliding_friction, 0.1);
  EXPECT_EQ(c.parameters.sigma_pre_pa, 1000.0);
  EXPECT_EQ(c.parameters.seed, 7u);
  EXPECT_EQ(c.parameters.rolling_model, "none");
  EXPECT_NE(error_of("", {"mu=abc"}).find("'abc' is not a number"), std::string::npos);
  EXPECT_NE(error_of("", {"mu"}).find("not of the form key=value"), std::string::npos);
  EXPECT_NE(error_of("", {"muu=0.1"}).find("did you mean 'mu'"), std::string::npos);
  EXPECT_NE(error_of("", {"mu=-1"}).find("--set: 'contact.sliding_friction' = -1.0 must be in [0, 10]"),
            std::string::npos)
      << error_of("", {"mu=-1"});
}

TEST_F(ConfigTest, ResolvedTomlReadsBackToTheSameParameters) {
  shear::CaseParameters p;
  p.particle_particle.sliding_friction = 0.123;
  p.wall.sliding_friction = 0.456;
  p.seed = 99;
  p.cell.segments = 48;
  const auto c = load_case_config(write(to_toml(p)), {});
  for (const auto& spec : case_schema()) {
    EXPECT_EQ(format_value(spec.get(c.parameters)), format_value(spec.get(p))) << spec.key;
  }
}

TEST(Schema, EveryKeyHasUnitHelpAndAValidDefault) {
  const shear::CaseParameters defaults;
  for (const auto& spec : case_schema()) {
    EXPECT_FALSE(spec.help.empty()) << spec.key;
    EXPECT_NE(spec.key.find('.'), std::string::npos) << spec.key;
    EXPECT_EQ(check_value(spec, spec.get(defaults)), "") << spec.key;
    EXPECT_EQ(find_param(spec.key), &spec);
    if (!spec.alias.empty()) {
      EXPECT_EQ(find_param(spec.alias), &spec) << spec.alias;
    }
  }
  for (const char* alias : {"mu", "mu_r", "sigma_pre_pa", "v_ring_m_s", "cell_diameter_m", "seed"}) {
    EXPECT_NE(find_param(alias), nullptr) << alias;
  }
}

}  // namespace
}  // namespace cofsweep::config
