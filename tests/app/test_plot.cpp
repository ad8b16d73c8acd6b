// `cofsweep plot` end to end on synthetic archives (written directly, no DEM: seconds) and
// measured files: each figure holds its panels, series, axes, set points, the measured
// band and the crossing, with a legend outside the data and colours that do not repeat.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "plot/svg_reading.h"
#include "shear/case_parameters.h"
#include "shear/case_result.h"
#include "store/archive.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
namespace svg = cofsweep::test::svg;
using cofsweep::test::CommandResult;
using cofsweep::test::slurp;

class Plot : public cofsweep::test::CommandTest {
 protected:
  // Keeps the figures when COFSWEEP_KEEP_PLOTS names a folder (to look at them).
  void TearDown() override {
    if (const char* keep = std::getenv("COFSWEEP_KEEP_PLOTS")) {
      for (const auto& e : fs::directory_iterator(dir_.path())) {
        if (e.path().extension() == ".svg") {
          const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
          fs::copy_file(e.path(), fs::path(keep) / (std::string(info->name()) + "-" + e.path().filename().string()),
                        fs::copy_options::overwrite_existing);
        }
      }
    }
  }
};

struct SyntheticCase {
  double mu = 0.2, sigma_pre_pa = 2000;
  std::uint64_t seed = 1;
  double ratio = 0.5;                  // the steady F_s/F_n; tau/sigma is kAreaExcess more
  std::vector<double> failure_set_pa;  // shear-to-failure stages
  bool steady = true;                  // what the steady check said
};

constexpr int kSamples = 51;
// tau/sigma above F_s/F_n, as the shrinking overlap of a translational cell makes it.
constexpr double kAreaExcess = 0.05;
constexpr double kShearM = 1e-3;

// A case whose F_s/F_n rises linearly to `ratio` over the first 0.3 mm and stays there:
// its steady F_s/F_n (the second half's) is `ratio` exactly, its tau/sigma ratio + kAreaExcess.
cofsweep::shear::CaseResult result_of(const SyntheticCase& c) {
  cofsweep::shear::CaseResult r;
  for (auto* s : {&r.settle, &r.consolidation, &r.shear}) {
    for (int k = 0; k < kSamples; ++k) {
      const double x = kShearM * k / (kSamples - 1);
      s->time_s.push_back(1e-3 * k);
      s->displacement_m.push_back(x);
      s->normal_stress_pa.push_back(c.sigma_pre_pa);
      const double rise = std::min(1.0, x / 3e-4);
      s->shear_stress_pa.push_back((c.ratio + kAreaExcess) * c.sigma_pre_pa * rise);
      s->contact_area_m2.push_back(7.8e-5);
      s->normal_force_n.push_back(c.sigma_pre_pa * 7.8e-5);
      s->shear_force_n.push_back(c.ratio * rise * s->normal_force_n.back());
      s->lid_position_m.push_back(0.005 + 1e-6 * k * c.mu);
      s->kinetic_energy_j.push_back(1e-7);
      s->particle_count.push_back(500);
    }
  }
  for (double f : c.failure_set_pa) {
    r.failure.push_back(r.shear);
    r.yield_points.push_back({.sigma_set_pa = f, .sigma_pa = f, .tau_pa = c.ratio * f, .force_ratio = c.ratio});
  }
  r.n_particles = 500;
  r.steps = 100;
  r.tau_peak_pa = (c.ratio + kAreaExcess) * c.sigma_pre_pa;
  r.tau_steady_pa = (c.ratio + kAreaExcess) * c.sigma_pre_pa;
  r.sigma_steady_pa = c.sigma_pre_pa;
  r.force_ratio_steady = c.ratio;
  r.steady = c.steady;
  return r;
}

void write_archive(const std::string& path, const std::vector<SyntheticCase>& cases) {
  using namespace cofsweep::store;
  const ArchiveLayout layout = standard_layout();
  std::vector<CaseRow> rows(cases.size());
  std::vector<cofsweep::shear::CaseParameters> params(cases.size());
  for (std::size_t k = 0; k < cases.size(); ++k) {
    params[k].particle_particle.sliding_friction = cases[k].mu;
    params[k].sigma_pre_pa = cases[k].sigma_pre_pa;
    params[k].seed = cases[k].seed;
    char id[32];
    std::snprintf(id, sizeof id, "%06zu", k);
    rows[k].case_id = id;
    rows[k].parameters = parameter_values(layout, params[k]);
  }
  ArchiveWriter writer = ArchiveWriter::create(path, "# synthetic\n", layout, rows, true);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const auto result = result_of(cases[k]);
    CaseRow row = rows[k];
    row.status = CaseStatus::Done;
    set_result_scalars(row, result);
    writer.write_case(k, row, params[k], result);
  }
  writer.close();
}

// F_s/F_n = 0.3 + mu + mu^2: 0.41, 0.54, 0.69, 0.86 at mu 0.1 .. 0.4; seeds +- 0.01.
double rising(double mu) { return 0.3 + mu + mu * mu; }

std::vector<SyntheticCase> mu_sweep(const std::vector<double>& sigmas, double (*ratio)(double) = rising) {
  std::vector<SyntheticCase> cases;
  for (double sigma : sigmas) {
    for (double mu : {0.1, 0.2, 0.3, 0.4}) {
      for (std::uint64_t seed : {1, 2}) {
        cases.push_back(
            {.mu = mu, .sigma_pre_pa = sigma, .seed = seed, .ratio = ratio(mu) + (seed == 1 ? -0.01 : 0.01)});
      }
    }
  }
  return cases;
}

// A measured file of preshear levels with a displacement (as a simulated or converted
// curve has): level k's steady tau/sigma is ratios[k] at sigma_pre.
std::string measured_csv(const std::vector<double>& ratios, double sigma_pre_pa, const std::string& name) {
  std::ostringstream out;
  out << "# cofsweep-measured: 2\n# name: " << name << "\n# particle_diameter_m: 0.0005\n"
      << "test,phase,displacement_m,normal_stress_pa,shear_stress_pa\n";
  for (std::size_t t = 0; t < ratios.size(); ++t) {
    for (int k = 0; k < kSamples; ++k) {
      const double x = kShearM * k / (kSamples - 1);
      out << t + 1 << ",preshear," << x << "," << sigma_pre_pa << ","
          << ratios[t] * sigma_pre_pa * std::min(1.0, x / 3e-4) << "\n";
    }
  }
  return out.str();
}

// The looks (stroke, dash) of a panel's series by data-series key.
std::map<std::string, std::pair<std::string, std::string>> looks(const std::string& panel) {
  std::map<std::string, std::pair<std::string, std::string>> out;
  for (const auto& tag : svg::tags_of_class(panel, "series")) {
    out[svg::attribute(tag, "data-series")] = {svg::attribute(tag, "stroke"), svg::attribute(tag, "stroke-dasharray")};
  }
  return out;
}

// Every legend entry inside the drawing and outside every plot area.
void expect_legend_clear_of_the_data(const std::string& out) {
  const svg::Box view = svg::viewport(out);
  const auto boxes = svg::tags_of_class(out, "legend-box");
  ASSERT_EQ(boxes.size(), 1u);
  const svg::Box legend = svg::rect(boxes.front());
  EXPECT_TRUE(legend.inside(view));
  for (const auto& area : svg::tags_of_class(out, "plot-area")) EXPECT_FALSE(legend.overlaps(svg::rect(area)));
  for (const auto& t : svg::legend_texts(out)) EXPECT_TRUE(t.box.inside(legend)) << t.text;
}

// A case whose steady window is not steady says so in the legend; the others do not.
TEST_F(Plot, ACaseThatIsNotSteadySaysSoInTheLegend) {
  std::vector<SyntheticCase> cases = mu_sweep({2000});
  cases[3].steady = false;
  write_archive((dir_ / "unsteady.h5").string(), cases);
  const CommandResult r = run("plot unsteady.h5 -o u.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::size_t flagged = 0;
  for (const auto& t : svg::legend_texts(slurp(dir_ / "u.svg"))) {
    if (t.text.find("(not steady)") == std::string::npos) continue;
    ++flagged;
    EXPECT_NE(t.text.find("000003"), std::string::npos) << t.text;
  }
  EXPECT_EQ(flagged, 1u);
}

TEST_F(Plot, EveryPanelHoldsItsSeriesAxesSetPointsBandAndCrossing) {
  std::vector<SyntheticCase> cases = mu_sweep({2000});
  cases[0].failure_set_pa = {1000, 500};
  write_archive((dir_ / "sweep.h5").string(), cases);
  write("lab.csv", measured_csv({0.59, 0.61}, 2000, "synthetic lab"));
  const CommandResult r = run("plot sweep.h5 --measured lab.csv -o p.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("written p.svg (5 panels)"), std::string::npos) << r.out;
  const std::string out = slurp(dir_ / "p.svg");
  const std::vector<std::string> panels = svg::panels(out);
  ASSERT_EQ(panels.size(), 5u);
  const std::vector<std::string> y_labels = {"tau / sigma", "tau (Pa)", "sigma (Pa)", "lid rise (mm)",
                                             "F_s / F_n, tau / sigma"};
  for (std::size_t p = 0; p < panels.size(); ++p) {
    ASSERT_EQ(svg::texts_of_class(panels[p], "y-label").size(), 1u);
    EXPECT_EQ(svg::texts_of_class(panels[p], "y-label").front(), y_labels[p]) << p;
    EXPECT_EQ(svg::texts_of_class(panels[p], "x-label").front(), p < 4 ? "displacement (mm)" : "mu") << p;
  }
  // 8 cases and the 2 measured levels in each curve panel, the same look for a curve in
  // every panel, and no two looks alike (10 curves: 10 colours).
  const auto first = looks(panels[0]);
  EXPECT_EQ(first.size(), 10u);
  std::set<std::string> colours;
  for (const auto& [key, look] : first) colours.insert(look.first);
  EXPECT_EQ(colours.size(), 10u);
  for (std::size_t p = 1; p < 3; ++p) EXPECT_EQ(looks(panels[p]), first) << p;
  EXPECT_EQ(looks(panels[3]).size(), 8u) << "the measured file has no lid";
  // Tick labels span the data and not much more: displacement 0 .. 1 mm, tau 0 .. 0.92 x 2000 Pa.
  const std::vector<double> x_ticks = svg::numbers_of_class(panels[1], "x-tick");
  EXPECT_LE(x_ticks.front(), 0.0);
  EXPECT_GE(x_ticks.back(), 1.0);
  EXPECT_LE(x_ticks.back(), 1.5);
  const std::vector<double> tau_ticks = svg::numbers_of_class(panels[1], "y-tick");
  EXPECT_LE(tau_ticks.front(), 0.0);
  EXPECT_GE(tau_ticks.back(), 0.92 * 2000);
  EXPECT_LE(tau_ticks.back(), 2.0 * 0.92 * 2000);
  // The servo set point and the shear-to-failure ones on the sigma panel.
  EXPECT_EQ(svg::count_class(panels[2], "setpoint"), 1u);
  EXPECT_EQ(svg::count_class(panels[2], "failure-setpoint"), 2u);
  const std::vector<double> sigma_ticks = svg::numbers_of_class(panels[2], "y-tick");
  EXPECT_LE(sigma_ticks.front(), 500.0);
  EXPECT_GE(sigma_ticks.back(), 2000.0);
  // Steady panel: F_s/F_n and tau/sigma, the band of mean 0.6 +- sd(0.59, 0.61), and
  // where F_s/F_n (what a measured tau/sigma compares with) crosses it:
  // mu = 0.2 + (0.6 - 0.54) / (0.69 - 0.54) x 0.1 = 0.24 (tau/sigma would give 0.207).
  EXPECT_EQ(svg::count_class(panels[4], "series"), 2u);
  EXPECT_EQ(svg::count_class(panels[4], "measured-band"), 1u);
  ASSERT_EQ(svg::count_class(panels[4], "crossing"), 1u);
  EXPECT_NE(panels[4].find(">mu = 0.24<"), std::string::npos);
  EXPECT_NE(out.find("F_s/F_n crosses the measured mean at mu = 0.240"), std::string::npos);
  EXPECT_NE(out.find("measured steady 0.600 +- 0.014 (sd over 2 levels at 2000 Pa)"), std::string::npos);
  EXPECT_TRUE(svg::texts_of_class(panels[4], "note").empty());
  // The crossing's line where mu = 0.24 falls on the x axis.
  const std::string crossing = panels[4].substr(panels[4].find("class='crossing'"));
  const double line_x = svg::number_attribute(crossing.substr(crossing.find("<line")), "x1");
  const svg::Box area = svg::rect(svg::tags_of_class(panels[4], "plot-area").front());
  const std::vector<double> mu_ticks = svg::numbers_of_class(panels[4], "x-tick");
  EXPECT_NEAR(mu_ticks.front() + (line_x - area.x) / area.width * (mu_ticks.back() - mu_ticks.front()), 0.24, 1e-3);
  expect_legend_clear_of_the_data(out);
}

TEST_F(Plot, MeasuredRunsWithoutDisplacementGetAPanelByPointNumber) {
  write_archive((dir_ / "sweep.h5").string(), mu_sweep({2000}));
  // The real RheoCompass-derived file: point numbers, no displacement, sigma_pre ~9 kPa.
  const std::string rheocompass =
      std::string(COFSWEEP_TEST_DATA_DIR) + "/measured/glass-beads-0.5mm-mineral-oil.v2.csv";
  const CommandResult r = run("plot sweep.h5 --measured '" + rheocompass + "' -o p.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string out = slurp(dir_ / "p.svg");
  const std::vector<std::string> panels = svg::panels(out);
  ASSERT_EQ(panels.size(), 6u);
  for (std::size_t p = 0; p < 4; ++p)
    EXPECT_EQ(svg::count_class(panels[p], "series"), 8u) << "only the simulation on mm";
  EXPECT_EQ(svg::texts_of_class(panels[4], "x-label").front(), "point no.");
  EXPECT_EQ(svg::texts_of_class(panels[4], "y-label").front(), "tau / sigma");
  EXPECT_EQ(svg::count_class(panels[4], "series"), 7u) << "the seven preshear intervals";
  const std::vector<double> points = svg::numbers_of_class(panels[4], "x-tick");
  EXPECT_LE(points.front(), 1.0);
  EXPECT_GE(points.back(), 800.0);
  EXPECT_LE(points.back(), 1000.0);
  // 7 + 8 curves: the looks still differ.
  std::set<std::pair<std::string, std::string>> distinct;
  for (std::size_t p : {0u, 4u}) {
    for (const auto& [key, look] : looks(panels[p])) distinct.insert(look);
  }
  EXPECT_EQ(distinct.size(), 15u);
  // Its steady ratio (~0.1 at 9 kPa) is below every simulated one: said, not invented.
  EXPECT_EQ(svg::count_class(panels[5], "crossing"), 0u);
  EXPECT_EQ(svg::count_class(panels[5], "measured-band"), 1u);
  std::string note;
  for (const auto& line : svg::texts_of_class(panels[5], "note")) note += line;
  EXPECT_NE(note.find("never crosses"), std::string::npos) << note;
  EXPECT_NE(out.find("simulated at 2000 Pa"), std::string::npos);
  expect_legend_clear_of_the_data(out);
}

TEST_F(Plot, NormalStressesAreNeverAveragedTogetherAndManyCurvesStillDiffer) {
  write_archive((dir_ / "sweep.h5").string(), mu_sweep({1000, 2000}));
  CommandResult r = run("plot sweep.h5 --mean -o mean.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string out = slurp(dir_ / "mean.svg");
  std::vector<std::string> panels = svg::panels(out);
  ASSERT_EQ(panels.size(), 5u);
  EXPECT_EQ(svg::count_class(panels[0], "series"), 8u) << "4 mu x 2 sigma_pre, each the mean of 2 seeds";
  EXPECT_NE(out.find("mean of 2 seeds mu=0.1 mu_wall=0.1 sigma_pre_pa=1000"), std::string::npos);
  EXPECT_EQ(svg::count_class(panels[2], "setpoint"), 2u) << "one line per set point";
  EXPECT_EQ(svg::count_class(panels[4], "series"), 4u) << "F_s/F_n and tau/sigma per sigma_pre";
  EXPECT_NE(out.find("F_s/F_n, mean +- sd over seeds sigma_pre_pa=1000"), std::string::npos);
  EXPECT_NE(out.find("F_s/F_n, mean +- sd over seeds sigma_pre_pa=2000"), std::string::npos);
  expect_legend_clear_of_the_data(out);

  // All 16 cases: more curves than colours, and still no two look the same.
  r = run("plot sweep.h5 --max-cases 16 -o all.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  out = slurp(dir_ / "all.svg");
  panels = svg::panels(out);
  std::set<std::pair<std::string, std::string>> distinct;
  for (const auto& [key, look] : looks(panels[0])) distinct.insert(look);
  EXPECT_EQ(looks(panels[0]).size(), 16u);
  EXPECT_EQ(distinct.size(), 16u);
  r = run("plot sweep.h5 -o twelve.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(looks(svg::panels(slurp(dir_ / "twelve.svg"))[0]).size(), 12u) << "--max-cases is 12 by default";
}

double hump(double mu) { return 0.5 + 0.2 * std::sin(mu * 3.14159265 / 0.5); }  // up, then down

TEST_F(Plot, ACurveCrossingTheMeasuredValueTwiceSaysSoInsteadOfPickingOne) {
  write_archive((dir_ / "sweep.h5").string(), mu_sweep({2000}, hump));
  write("lab.csv", measured_csv({0.64}, 2000, "one level"));
  const CommandResult r = run("plot sweep.h5 --mean --measured lab.csv -o p.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string out = slurp(dir_ / "p.svg");
  const std::vector<std::string> panels = svg::panels(out);
  ASSERT_EQ(panels.size(), 5u);
  EXPECT_EQ(svg::count_class(panels[4], "crossing"), 0u);
  ASSERT_EQ(svg::texts_of_class(panels[4], "note").size(), 1u);
  EXPECT_NE(svg::texts_of_class(panels[4], "note").front().find("2 times"), std::string::npos)
      << svg::texts_of_class(panels[4], "note").front();
  EXPECT_NE(out.find("(sd of 1 level at 2000 Pa)"), std::string::npos);
}

}  // namespace

namespace {

TEST_F(Plot, HelpNamesThePanelsAndTheOptions) {
  const CommandResult r = run("plot --help");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* what : {"tau (Pa)", "servo set points", "point number", "F_s/F_n crosses it", "--max-cases",
                           "never averaged", "outside the plot areas"}) {
    EXPECT_NE(r.out.find(what), std::string::npos) << what << "\n" << r.out;
  }
}

}  // namespace

namespace {

// A fit archive (cofsweep fit's /fit group, docs/fit.md) written directly: the posterior of
// mu, the surrogate of one feature along mu, the measured target and five simulations.
TEST_F(Plot, AFitArchiveGetsThePosteriorAndTheSurrogateWithTheTargetAndTheSimulations) {
  const std::string path = (dir_ / "fit.h5").string();
  write_archive(path, mu_sweep({2000}));
  using cofsweep::store::ResultGroup;
  ResultGroup fit{.name = "fit"};
  fit.numbers = {{"confidence", 0.9}, {"mu", 0.24}, {"mu_ci_low", 0.21}, {"mu_ci_high", 0.27}, {"mu_identifiable", 1}};
  fit.texts = {{"features", "preshear F_s/F_n at 2000 Pa"}, {"objective", "preshear"}};
  fit.datasets.push_back({.name = "measured_features", .unit = "1", .values = {0.6}});
  fit.datasets.push_back({.name = "measured_variance", .unit = "1", .values = {1e-4}});
  ResultGroup::Dataset simulated{.name = "simulated", .unit = "1", .columns = 2};
  for (double mu : {0.1, 0.2, 0.25, 0.3, 0.4}) simulated.values.insert(simulated.values.end(), {mu, rising(mu)});
  fit.datasets.push_back(simulated);
  ResultGroup posterior{.name = "posterior_mu"}, surrogate{.name = "surrogate"};
  ResultGroup::Dataset theta{.name = "theta", .unit = "1"}, probability{.name = "probability", .unit = "1"};
  ResultGroup::Dataset mean{.name = "mean", .unit = "1", .columns = 1}, sd{.name = "sd", .unit = "1", .columns = 1};
  for (int i = 0; i <= 200; ++i) {
    const double mu = 0.02 + 0.78 * i / 200.0;
    theta.values.push_back(mu);
    probability.values.push_back(std::exp(-0.5 * std::pow((mu - 0.24) / 0.018, 2)));
    mean.values.push_back(rising(mu));
    sd.values.push_back(0.02);
  }
  posterior.datasets = {theta, probability};
  surrogate.datasets = {theta, mean, sd};
  fit.groups = {posterior, surrogate};
  cofsweep::store::add_result_group(path, fit);

  const CommandResult r = run("plot fit.h5 -o p.svg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(7 panels)"), std::string::npos) << r.out;
  const std::string out = slurp(dir_ / "p.svg");
  const std::vector<std::string> panels = svg::panels(out);
  ASSERT_EQ(panels.size(), 7u);
  EXPECT_EQ(svg::texts_of_class(panels[5], "title").front(), "posterior of mu");
  EXPECT_EQ(svg::texts_of_class(panels[5], "x-label").front(), "mu");
  EXPECT_EQ(svg::count_class(panels[5], "series"), 1u);
  EXPECT_EQ(svg::count_class(panels[5], "fit-estimate"), 1u);
  EXPECT_EQ(svg::count_class(panels[5], "fit-interval"), 2u);
  EXPECT_NE(panels[5].find(">mu = 0.24<"), std::string::npos);
  EXPECT_EQ(svg::texts_of_class(panels[6], "title").front(), "surrogate: preshear F_s/F_n at 2000 Pa");
  EXPECT_EQ(svg::count_class(panels[6], "series"), 2u) << "the surrogate and the simulations";
  EXPECT_EQ(svg::count_class(panels[6], "series-band"), 1u);
  EXPECT_EQ(svg::count_class(panels[6], "measured-band"), 1u);
  const std::string points = panels[6].substr(panels[6].find("data-series='simulations"));
  std::size_t circles = 0;
  for (std::size_t at = points.find("<circle"); at != std::string::npos && at < points.find("</g>");
       at = points.find("<circle", at + 1)) {
    ++circles;
  }
  EXPECT_EQ(circles, 5u);
  EXPECT_NE(out.find("90 % interval [0.21, 0.27]"), std::string::npos);
  expect_legend_clear_of_the_data(out);
}

}  // namespace
