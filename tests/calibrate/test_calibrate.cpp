// The fit's domain logic without the DEM: the fitted parameters and their priors, the
// measured levels of a real file, the fit as a case source driven by a synthetic model of
// the features, and the /fit record written and read back.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "calibrate/candidates.h"
#include "calibrate/fit_record.h"
#include "calibrate/fit_source.h"
#include "calibrate/measured_levels.h"
#include "calibrate/objective.h"
#include "common/input_error.h"
#include "fit/random.h"
#include "store/archive.h"
#include "support/synthetic_result.h"
#include "test_files.h"

namespace cofsweep::calibrate {
namespace {

TEST(FittedParameters, DefaultsRangesAndRefusals) {
  const auto p = parse_fitted_parameters({"mu", "mu_r=0.01:0.2"});
  ASSERT_EQ(p.size(), 2U);
  EXPECT_EQ(p[0].column, "mu");
  EXPECT_EQ(p[0].spec->key, "contact.sliding_friction");
  EXPECT_DOUBLE_EQ(p[0].prior.lo, 0.02);
  EXPECT_DOUBLE_EQ(p[0].prior.hi, 0.8);
  EXPECT_DOUBLE_EQ(p[1].prior.lo, 0.01);
  EXPECT_DOUBLE_EQ(p[1].prior.hi, 0.2);
  ASSERT_TRUE(default_prior("wall.sliding_friction"));
  EXPECT_FALSE(default_prior("particles.diameter_m"));
  EXPECT_THROW(parse_fitted_parameters({"mu", "mu"}), InputError);
  EXPECT_THROW(parse_fitted_parameters({"mu=0.5:0.2"}), InputError);
  EXPECT_THROW(parse_fitted_parameters({"mu=0.1"}), InputError);
  EXPECT_THROW(parse_fitted_parameters({"particles.diameter_m"}), InputError);  // no default range
  EXPECT_THROW(parse_fitted_parameters({"no.such.key"}), InputError);
  EXPECT_THROW(parse_fitted_parameters({}), InputError);
  EXPECT_EQ(parse_objective("yield-locus"), FitObjective::YieldLocus);
  EXPECT_THROW(parse_objective("locus"), InputError);
}

// The catalogue: five material causes, each with its parameter, a prior that holds its
// base value, the sub-model and protocol it needs; k_c and diameter_spread at 0 lie on
// their prior's boundary, mu_r and mu_wall at their base values do not.
TEST(Candidates, EachFreesItsParameterWithAPriorThatHoldsItsBaseValue) {
  shear::CaseParameters base;
  dem::set_sub_model_parameter(base.particle_particle.sub_models, "rolling_friction", 0.05);
  const auto all = parse_candidates("all");
  ASSERT_EQ(all.size(), 5U);
  for (const Candidate* c : all) {
    const CandidateModel m = candidate_model(*c, base);
    EXPECT_LT(m.parameter.prior.lo, m.parameter.prior.hi) << c->name;
    EXPECT_GE(m.base_value, m.parameter.prior.lo) << c->name;
    EXPECT_LE(m.base_value, m.parameter.prior.hi) << c->name;
    EXPECT_FALSE(c->meaning.empty());
    EXPECT_FALSE(c->separating_measurement.empty());
  }
  const CandidateModel kc = candidate_model(*all[0], base);
  EXPECT_EQ(kc.parameter.column, "k_c");
  EXPECT_EQ(kc.base.cohesion_model, "sjkr");
  EXPECT_EQ(kc.base.settle_cohesion, "off");
  EXPECT_TRUE(kc.base_on_boundary);
  // k_c's range scales with the reduced modulus: 0.1 Y*, Y* = Y / (2 (1 - nu^2)).
  EXPECT_NEAR(kc.parameter.prior.hi, 0.1 * 5e6 / (2 * (1 - 0.45 * 0.45)), 1e-6);
  const CandidateModel mu_r = candidate_model(*parse_candidates("rolling_resistance")[0], base);
  EXPECT_EQ(mu_r.base_value, 0.05);
  EXPECT_FALSE(mu_r.base_on_boundary);
  const CandidateModel wall = candidate_model(*parse_candidates("wall_friction")[0], base);
  EXPECT_EQ(wall.base_value, base.particle_particle.sliding_friction);  // the wall inherits mu
  EXPECT_FALSE(wall.base_on_boundary);
  EXPECT_TRUE(candidate_model(*parse_candidates("polydispersity")[0], base).base_on_boundary);
  EXPECT_EQ(parse_candidates("cohesion,wall_friction").size(), 2U);
  try {
    parse_candidates("cohesoin");
    ADD_FAILURE() << "a misspelt candidate must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'cohesion'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_candidates("cohesion,cohesion"), InputError);
  EXPECT_THROW(parse_candidates(""), InputError);
  shear::CaseParameters sticky = base;
  sticky.cohesion_model = "sjkr";
  EXPECT_THROW(candidate_model(*parse_candidates("capillary_cohesion")[0], sticky), InputError);
}

TEST(MeasuredLevels, ARealExportGivesItsLevelAndItsYieldPoints) {
  const std::string file = std::string(COFSWEEP_TEST_DATA_DIR) + "/glass-beads-0.5mm-mineral-oil.csv";
  shear::CaseParameters base;
  base.particle_diameter_m = 0.5e-3;
  std::vector<std::string> notes;
  const auto levels = measured_levels({.files = {file}}, base, FitObjective::YieldLocus, notes);
  ASSERT_FALSE(levels.empty());
  for (const auto& l : levels) {
    EXPECT_GT(l.sigma_pre_pa, 0);
    EXPECT_GT(l.preshear_ratio_variance, 0);
    EXPECT_FALSE(l.failure_ratio.empty());
  }
  ASSERT_FALSE(notes.empty());
  EXPECT_NE(notes.back().find("fitted to"), std::string::npos);
  // A test name that is not in the file is refused with the file's tests.
  std::vector<std::string> more;
  EXPECT_THROW(measured_levels({.files = {file}, .tests = {"no such test"}}, base, FitObjective::Steady, more),
               InputError);
  EXPECT_TRUE(level_chosen("Sample/level 2", {"Sample"}));
  EXPECT_FALSE(level_chosen("Sample 2/level 1", {"Sample"}));
}

// Three levels with a known truth: the steady ratio of the synthetic "DEM" is
// 0.15 + 0.7 mu - 2e-6 sigma, with a seed scatter of sd 0.004.
observe::LevelTarget level(const std::string& name, double sigma, double truth) {
  observe::LevelTarget t;
  t.test = name;
  t.sigma_pre_pa = sigma;
  t.preshear_ratio = 0.15 + 0.7 * truth - 2e-6 * sigma;
  t.preshear_ratio_variance = 0.003 * 0.003;
  return t;
}

struct Driven {
  FitSource source;
  std::size_t cases = 0;
};

Driven drive(double truth) {
  Driven d{FitSource(shear::CaseParameters{}, parse_fitted_parameters({"mu"}),
                     {level("a", 1000, truth), level("b", 2000, truth), level("c", 4000, truth)}, FitObjective::Steady,
                     fit::Options{}),
           0};
  for (int round = 0; round < 200 && !d.source.finished(); ++round) {
    const auto cases = d.source.more_cases(d.cases, 2);
    for (const auto& c : cases) {
      const double mu = c.parameters.particle_particle.sliding_friction;
      fit::Random noise(1000 + c.index);
      shear::CaseResult r;
      r.force_ratio_steady = 0.15 + 0.7 * mu - 2e-6 * c.parameters.sigma_pre_pa + 0.004 * std::sqrt(-2 * std::log(1 - noise.uniform())) * std::cos(6.283185307179586 * noise.uniform());
      d.source.on_done(c, r);
    }
    d.cases += cases.size();
  }
  return d;
}

TEST(FitSource, FindsAKnownTruthFromASyntheticModelOfTheFeatures) {
  const double truth = 0.31;
  const Driven d = drive(truth);
  ASSERT_TRUE(d.source.finished());
  const fit::Result r = d.source.calibration().result();
  ASSERT_EQ(r.parameters.size(), 1U);
  // One case per point and level; the sigma of each case is its level's.
  EXPECT_EQ(d.cases, 3 * r.n_simulations);
  EXPECT_EQ(d.source.feature_names().size(), 3U);
  EXPECT_EQ(d.source.feature_names()[1], "test b preshear");
  // The interval holds the truth (widened 2x: the chance of a miss is then far below 1e-3).
  const auto& p = r.parameters[0];
  const double half = 0.5 * (p.ci_high - p.ci_low);
  EXPECT_LT(std::abs(p.estimate - truth), 2 * half + 1e-3) << p.estimate << " [" << p.ci_low << ", " << p.ci_high << "]";
  EXPECT_TRUE(p.identifiable);
}

TEST(FitRecord, WrittenAndReadBackFieldByField) {
  const Driven d = drive(0.4);
  const fit::Result r = d.source.calibration().result();
  const FitRecord rec = make_fit_record(d.source, r, {"a note"});
  EXPECT_NE(rec.text.find("note: a note"), std::string::npos);
  ASSERT_EQ(rec.parameters.size(), 1U);
  ASSERT_TRUE(rec.surrogate);
  EXPECT_EQ(rec.feature_normal_stress_pa, (std::vector<double>{1000, 2000, 4000}));
  EXPECT_EQ(rec.simulated.size(), rec.n_simulations * 4);
  const FitRecord back = from_result_group(to_result_group(rec));
  EXPECT_EQ(back.objective, "steady");
  EXPECT_EQ(back.stop_reason, rec.stop_reason);
  EXPECT_EQ(back.feature_names, rec.feature_names);
  EXPECT_EQ(back.measured_features, rec.measured_features);
  EXPECT_EQ(back.best_fit_mean, rec.best_fit_mean);
  EXPECT_EQ(back.simulated, rec.simulated);
  EXPECT_EQ(back.simulated_columns, 4U);
  ASSERT_EQ(back.parameters.size(), 1U);
  EXPECT_EQ(back.parameters[0].name, "mu");
  EXPECT_EQ(back.parameters[0].estimate, rec.parameters[0].estimate);
  EXPECT_EQ(back.parameters[0].ci_high, rec.parameters[0].ci_high);
  EXPECT_EQ(back.parameters[0].posterior_probability, rec.parameters[0].posterior_probability);
  ASSERT_TRUE(back.surrogate);
  EXPECT_EQ(back.surrogate->mean, rec.surrogate->mean);
  // The fit's parameter order survives the alphabetical order of the stored subgroups.
  FitRecord two = rec;
  two.parameters.insert(two.parameters.begin(), FitRecord::Parameter{.name = "zeta", .estimate = 1});
  const FitRecord two_back = from_result_group(to_result_group(two));
  ASSERT_EQ(two_back.parameters.size(), 2U);
  EXPECT_EQ(two_back.parameters[0].name, "zeta");
  EXPECT_EQ(two_back.parameters[1].name, "mu");
  // A group without its confidence is refused, naming the group.
  store::ResultGroup broken = to_result_group(rec, "diagnosis");
  broken.numbers.erase(broken.numbers.begin());
  EXPECT_THROW(from_result_group(broken), std::runtime_error);
}

// Two candidate models' fits in one archive, told apart by their model (the case label),
// not by their seeds (both start at the base seed): each resumed source tells exactly its
// own cases again and comes to the same result; the other model's rows are left alone.
TEST(FitSource, TwoModelsShareOneArchiveAndEachResumesItsOwnCases) {
  const std::vector<observe::LevelTarget> levels{level("a", 1000, 0.3), level("b", 4000, 0.3)};
  auto model_ratio = [](const shear::CaseParameters& p, std::size_t index) {
    fit::Random noise(500 + index);
    const double e = std::sqrt(-2 * std::log(1 - noise.uniform())) * std::cos(6.283185307179586 * noise.uniform());
    return 0.15 + 0.7 * p.particle_particle.sliding_friction - 2e-6 * p.sigma_pre_pa +
           0.5 * dem::get_sub_model_parameter(p.particle_particle.sub_models, "rolling_friction") + 0.004 * e;
  };
  const std::vector<std::pair<std::string, std::vector<std::string>>> models{{"base", {"mu"}},
                                                                           {"rolling_resistance", {"mu", "mu_r"}}};
  const store::ArchiveLayout layout = store::columns_layout({"mu", "mu_r", "seed", "sigma_pre_pa", "label"});
  std::vector<store::CaseRow> rows;
  std::vector<shear::CaseParameters> params;
  std::vector<shear::CaseResult> results;
  std::vector<fit::Result> first;
  shear::CaseParameters base;
  dem::set_sub_model_parameter(base.particle_particle.sub_models, "rolling_friction", 0.0);
  for (const auto& [model, names] : models) {
    FitSource source(base, parse_fitted_parameters(names), levels, FitObjective::Steady,
                     fit::Options{.max_simulations = names.size() == 1 ? 12u : 24u}, model);
    for (int round = 0; round < 200 && !source.finished(); ++round) {
      for (auto& c : source.more_cases(rows.size(), 2)) {
        shear::CaseResult r = test::synthetic_result(c.parameters);
        r.force_ratio_steady = model_ratio(c.parameters, rows.size());
        source.on_done(c, r);
        store::CaseRow row{.case_id = c.case_id, .status = store::CaseStatus::Done};
        store::set_parameters(row, layout, c.parameters);
        store::set_result_scalars(row, r);
        row.force_ratio_steady = r.force_ratio_steady;
        rows.push_back(row);
        params.push_back(c.parameters);
        results.push_back(r);
      }
    }
    ASSERT_TRUE(source.finished()) << model;
    first.push_back(source.calibration().result());
  }
  test::TempDir dir("two-models");
  const std::string path = (dir / "diagnosis.h5").string();
  {
    store::ArchiveWriter writer = store::ArchiveWriter::create(path, "# two models\n", layout, rows, true);
    for (std::size_t k = 0; k < rows.size(); ++k) writer.write_case(k, rows[k], params[k], results[k]);
    writer.close();
  }
  const store::ArchiveReader archive(path);
  for (std::size_t m = 0; m < models.size(); ++m) {
    FitSource again(base, parse_fitted_parameters(models[m].second), levels, FitObjective::Steady,
                    fit::Options{.max_simulations = models[m].second.size() == 1 ? 12u : 24u}, models[m].first);
    again.replay(archive);
    const fit::Result r = again.calibration().result();
    EXPECT_EQ(r.n_simulations, first[m].n_simulations) << models[m].first;
    ASSERT_EQ(r.parameters.size(), first[m].parameters.size());
    for (std::size_t j = 0; j < r.parameters.size(); ++j)
      EXPECT_EQ(r.parameters[j].estimate, first[m].parameters[j].estimate) << models[m].first;
  }
  // A plain fit (no model) finds none of them: every row carries a model.
  FitSource plain(base, parse_fitted_parameters({"mu"}), levels, FitObjective::Steady, fit::Options{});
  plain.replay(archive);
  EXPECT_EQ(plain.calibration().result().n_simulations, 0U);
}

}  // namespace
}  // namespace cofsweep::calibrate
