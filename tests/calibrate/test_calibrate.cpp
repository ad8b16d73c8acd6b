// The fit's domain logic without the DEM: the fitted parameters and their priors, the
// measured levels of a real file, the fit as a case source driven by a synthetic model of
// the features, and the /fit record written and read back.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "calibrate/candidates.h"
#include "calibrate/diagnosis.h"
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


// The screening step of a diagnosis, driven by a synthetic model of three levels' steady
// ratios: 0.15 + 0.7 mu + 0.7 (mu_r - 0.05) - 2e-6 sigma + 600 Pa / sigma x k_c / k_c_max,
// seed scatter sd 0.004, measurement sd 0.003. Rolling resistance moves every level
// alike, as mu does; cohesion lifts the low stresses most. With a hidden cohesion the
// base model misfits, cohesion is fitted and rolling resistance is not (mu absorbs its
// shift, which is then noise); without an effect neither is fitted. Fixed noise draws
// (seeds 1..6), so the outcome is fixed. Their figures: cohesion's chi^2 drop 270..500;
// rolling resistance's shift has p 0.016..0.36 of being noise (the gate is p < 0.01):
// its direction is noise, and against this large misfit its chance alignment alone gives
// drops of up to 318, which is why the shift must first exceed its own noise. Without an
// effect every drop is below 0.3.
double synthetic_ratio(const shear::CaseParameters& p, const CandidateModel& kc, const CandidateModel& mu_r,
                       std::uint64_t draw) {
  const double k = std::get<double>(kc.parameter.spec->get(p));
  const double r = std::get<double>(mu_r.parameter.spec->get(p));
  fit::Random noise(draw);
  const double e = std::sqrt(-2 * std::log(1 - noise.uniform())) * std::cos(6.283185307179586 * noise.uniform());
  return 0.15 + 0.7 * p.particle_particle.sliding_friction + 0.7 * (r - 0.05) - 2e-6 * p.sigma_pre_pa +
         600 / p.sigma_pre_pa * k / kc.parameter.prior.hi + 0.004 * e;
}

struct Screened {
  std::vector<Screening> screening;
  std::size_t cases = 0;
  bool finished = false;
};

// `fail_above`: cases with k_c above this fraction of its range fail (as the DEM diverges).
Screened screen(double k_c_fraction, std::uint64_t noise_seed, double fail_above = 2) {
  shear::CaseParameters base;
  dem::set_sub_model_parameter(base.particle_particle.sub_models, "rolling_friction", 0.05);
  std::vector<CandidateModel> models;
  for (const Candidate* c : parse_candidates("cohesion,rolling_resistance")) models.push_back(candidate_model(*c, base));
  const CandidateModel kc = models[0], mu_r = models[1];
  std::vector<observe::LevelTarget> levels{level("a", 1000, 0.3), level("b", 2000, 0.3), level("c", 4000, 0.3)};
  for (auto& l : levels) l.preshear_ratio += 600 / l.sigma_pre_pa * k_c_fraction;
  DiagnosisSource source(base, models, levels, FitObjective::Steady, fit::Options{.max_simulations = 12}, 6);
  Screened out;
  for (int round = 0; round < 400 && !source.finished(); ++round) {
    const auto cases = source.more_cases(out.cases, 2);
    for (const auto& c : cases) {
      if (std::get<double>(kc.parameter.spec->get(c.parameters)) > fail_above * kc.parameter.prior.hi) {
        source.on_failed(c, "diverged");
        continue;
      }
      shear::CaseResult r;
      r.force_ratio_steady = synthetic_ratio(c.parameters, kc, mu_r, 7000 + 1000 * noise_seed + c.index);
      source.on_done(c, r);
    }
    out.cases += cases.size();
  }
  out.finished = source.finished();
  out.screening = source.screening();
  return out;
}

TEST(DiagnosisSource, ScreeningFitsTheCandidateThatExplainsTheMisfitOnly) {
  EXPECT_NEAR(screen_improvement({3, 0}, {1, 0}, {0, 1}, true), 9, 1e-12);
  EXPECT_NEAR(screen_improvement({3, 4}, {1, 0}, {0, 1}, true), 9, 1e-12);  // g's component removed
  EXPECT_EQ(screen_improvement({-3, 0}, {1, 0}, {0, 1}, true), 0);          // one-sided: the wrong way
  EXPECT_NEAR(screen_improvement({-3, 0}, {1, 0}, {0, 1}, false), 9, 1e-12);
  EXPECT_NEAR(screen_improvement({3, 0}, {0, 2}, {0, 1}, false), 0, 1e-12);  // the step moves only what mu moves
  // ... unless mu is at its prior's bound: there a shift along mu's direction helps.
  EXPECT_NEAR(screen_improvement({0, 3}, {0, 2}, {0, 1}, true), 0, 1e-12);
  EXPECT_NEAR(screen_improvement({0, 3}, {0, 2}, {0, 1}, true, -1, 1), 4, 1e-12);  // 3^2 - (3 - 1)^2
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const Screened with = screen(0.3, seed);
    ASSERT_TRUE(with.finished);
    ASSERT_EQ(with.screening.size(), 2U);
    const Screening& kc = with.screening[0];
    const Screening& mu_r = with.screening[1];
    EXPECT_EQ(kc.replicas, 2U);
    EXPECT_TRUE(kc.fitted) << seed << ": chi^2 drop " << kc.improvement << ", shift p " << kc.shift_p_value;
    EXPECT_GT(kc.improvement, 20);
    EXPECT_NEAR(kc.step_value, candidate_model(*parse_candidates("cohesion")[0], shear::CaseParameters{}).parameter.prior.hi, 1e-6);
    EXPECT_FALSE(mu_r.fitted) << seed << ": chi^2 drop " << mu_r.improvement << ", shift p " << mu_r.shift_p_value;
    const Screened without = screen(0, seed);
    ASSERT_TRUE(without.finished);
    EXPECT_FALSE(without.screening[0].fitted) << seed << ": " << without.screening[0].improvement;
    EXPECT_FALSE(without.screening[1].fitted) << seed << ": " << without.screening[1].improvement;
    // Without a fitted candidate the diagnosis costs the base fit and the steps only.
    EXPECT_LT(without.cases, with.cases);
  }
  // A step whose runs fail (the DEM diverges above 0.75 of k_c's range) is halved toward
  // the base value, and the halved step still finds the cause.
  const Screened failing = screen(0.3, 1, 0.75);
  ASSERT_TRUE(failing.finished);
  EXPECT_EQ(failing.screening[0].halvings, 1);
  EXPECT_EQ(failing.screening[0].first_point, 2U);
  const double kc_hi = candidate_model(*parse_candidates("cohesion")[0], shear::CaseParameters{}).parameter.prior.hi;
  EXPECT_NEAR(failing.screening[0].step_value, 0.5 * kc_hi, 1e-6);
  EXPECT_EQ(failing.screening[0].replicas, 2U);
  EXPECT_TRUE(failing.screening[0].fitted);
  EXPECT_EQ(failing.screening[1].halvings, 0);
}


// The forward selection of a second cause, on a synthetic model of three levels' steady
// ratio and bulk density: cohesion lifts the ratio at low stress as above, the diameter
// spread packs the bed denser (density 1500 (1 + 0.3 spread) kg/m^3, seed scatter 2,
// measurement sd 3). With both hidden (k_c at 0.3 of its range, spread 0.05: the density
// 22 kg/m^3 up, 7 measurement sd), cohesion explains the ratios (CV score -25 against the
// base's -42) and not the density; the model with both is fitted after it, told every
// nested model's simulations, and wins (3.5, misfit p 0.8): causes cohesion +
// polydispersity. With cohesion alone polydispersity is screened out and cohesion is the
// one cause. Fixed noise draws, so the outcome is fixed. (With spread 0.15 neither single
// cause beat the base model, the cohesion model as confident as it is wrong about the
// density, so no forward step starts: docs/diagnosis.md, "Two causes".)
struct TwoCauses {
  Diagnosis d;
  std::size_t pair_points = 0, nested_points = 0;
};

TwoCauses two_causes(double spread) {
  shear::CaseParameters base;
  std::vector<CandidateModel> models;
  for (const Candidate* c : parse_candidates("cohesion,polydispersity")) models.push_back(candidate_model(*c, base));
  const CandidateModel kc = models[0], poly = models[1];
  const double r_cell = base.cell.radius_m();
  const double solid = 1000 * 4.0 / 3.0 * 3.141592653589793 * std::pow(0.5 * base.particle_diameter_m, 3);
  std::vector<observe::LevelTarget> levels{level("a", 1000, 0.3), level("b", 2000, 0.3), level("c", 4000, 0.3)};
  for (auto& l : levels) {
    l.preshear_ratio += 600 / l.sigma_pre_pa * 0.3;
    l.bulk_density_kg_m3 = 1500 * (1 + 0.3 * spread);
    l.bulk_density_variance = 9;
  }
  const auto folds = held_out_folds(levels, FitObjective::Steady, {.bulk_density = true});
  const SelectionOptions selection{.folds = folds, .threshold = 2 + std::log(2.0), .pair_budget = 20};
  DiagnosisSource source(base, models, levels, FitObjective::Steady, fit::Options{.max_simulations = 12}, 40,
                         {.bulk_density = true}, {}, selection);
  std::size_t cases = 0;
  for (int round = 0; round < 2000 && !source.finished(); ++round) {
    const auto batch = source.more_cases(cases, 2);
    for (const auto& c : batch) {
      shear::CaseResult r;
      fit::Random noise(90000 + c.index);
      const double e1 = std::sqrt(-2 * std::log(1 - noise.uniform())) * std::cos(6.283185307179586 * noise.uniform());
      const double e2 = std::sqrt(-2 * std::log(1 - noise.uniform())) * std::cos(6.283185307179586 * noise.uniform());
      const double k = std::get<double>(kc.parameter.spec->get(c.parameters));
      const double s = std::get<double>(poly.parameter.spec->get(c.parameters));
      r.force_ratio_steady = 0.15 + 0.7 * c.parameters.particle_particle.sliding_friction -
                             2e-6 * c.parameters.sigma_pre_pa + 600 / c.parameters.sigma_pre_pa * k / kc.parameter.prior.hi +
                             0.004 * e1;
      const double density = 1500 * (1 + 0.3 * s) + 2 * e2;
      r.n_particles = 1000;
      r.consolidation.lid_position_m = {base.particle_density_kg_m3 * solid / (3.141592653589793 * r_cell * r_cell * density)};
      source.on_done(c, r);
    }
    cases += batch.size();
  }
  EXPECT_TRUE(source.finished());
  std::vector<ModelScore> scores, pairs;
  for (std::size_t k = 0; k < models.size(); ++k) {
    if (source.screening()[k].fitted) scores.push_back(score_model(models[k].candidate->name, *source.candidates()[k], folds));
  }
  TwoCauses out{decide(score_model("base", source.base(), folds), scores, models, selection.threshold, 0.01)};
  for (const auto& p : source.pairs()) {
    pairs.push_back(score_model(p.fit->model(), *p.fit, folds));
    out.pair_points = p.fit->told().size();
    out.nested_points = source.base().told().size();
    for (const auto& f : source.candidates()) out.nested_points += f->told().size() - source.base().told().size();
  }
  add_second_cause(out.d, pairs);
  return out;
}

TEST(DiagnosisSource, ASecondCauseIsAddedWhereTheModelWithBothBeatsTheFirst) {
  const TwoCauses both = two_causes(0.05);
  ASSERT_EQ(both.d.causes.size(), 2U) << both.d.cause;
  EXPECT_EQ(both.d.causes[0] + "+" + both.d.causes[1], both.d.chosen().model);
  EXPECT_GT(both.pair_points, both.nested_points);  // told every nested point, then its own
  EXPECT_GT(both.d.gain, 1);
  const TwoCauses one = two_causes(0);
  EXPECT_EQ(one.d.cause, "cohesion");
  EXPECT_EQ(one.d.causes, std::vector<std::string>{"cohesion"});
}

}  // namespace
}  // namespace cofsweep::calibrate
