#include "fit/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <optional>
#include <stdexcept>

#include "fit/design.h"
#include "fit/distributions.h"
#include "fit/gaussian_process.h"
#include "fit/posterior.h"
#include "fit/random.h"
#include "fit/seed_scatter.h"

namespace cofsweep::fit {

namespace {

using Theta = std::vector<double>;

// The grid is predicted in blocks of this many cells: the kernel matrix of a block
// against the design stays small.
constexpr Eigen::Index kPredictionBlock = 4096;

struct Run {
  Theta theta;
  Eigen::VectorXd y;
};

// Runs are kept in this order, so that the fit depends on the set of results and not on
// the order they arrived in.
bool run_less(const Run& a, const Run& b) {
  if (a.theta != b.theta) return a.theta < b.theta;
  return std::lexicographical_compare(a.y.begin(), a.y.end(), b.y.begin(), b.y.end());
}

// The runs at one parameter point.
struct Site {
  Theta theta;
  Eigen::VectorXd x;  // unit coordinates
  std::vector<Eigen::VectorXd> runs;
};

struct Fit {
  std::vector<Site> sites;
  std::vector<GaussianProcess> surrogate;  // per feature, of the site means
  SeedScatter scatter;
  GridPosterior posterior;
  std::vector<double> low, median, high;  // per parameter, unit coordinates; low, high: the reported interval
  std::vector<std::pair<double, double>> credible, likelihood_ratio;  // the two it is the hull of
  std::vector<double> surrogate_share;  // per feature: posterior mean of var_gp / (v + s^2)
  // For the comparison of models: the surrogate's mean and variance of every feature at
  // every grid cell, the log likelihood there, and the likelihood's degrees of freedom.
  Eigen::MatrixXd grid_mean, grid_variance;
  Eigen::VectorXd log_likelihood;
  double likelihood_dof = 0;
};

std::string format(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, a);
  return buf;
}

std::string number(double v) { return format("%.4g", v); }

std::size_t default_grid_points(std::size_t dimension) {
  switch (dimension) {
    case 1:
      return 2000;
    case 2:
      return 200;
    case 3:
      return 60;
    default:
      return static_cast<std::size_t>(std::pow(216000.0, 1.0 / static_cast<double>(dimension)));
  }
}

}  // namespace

struct Calibration::State {
  std::vector<Parameter> parameters;
  Eigen::VectorXd measured, variance;
  Options options;
  std::size_t dimension = 0, features = 0, budget = 0, initial_runs = 0;
  double final_dof = 0;  // Options::final_replicate_dof, capped at half the budget
  UnitGrid grid;
  Eigen::MatrixXd centres;
  std::deque<Theta> initial;  // initial design not yet proposed
  std::vector<Theta> pending;
  std::vector<Run> runs;
  std::optional<Fit> fit;
  std::vector<std::vector<double>> history;  // per fit: (low, high) of each parameter, unit coordinates
  StopReason stop = StopReason::running;
  std::uint64_t fallbacks = 0;

  State(std::vector<Parameter> p, Measured m, Options o);
  double to_unit(std::size_t j, double theta) const;
  double from_unit(std::size_t j, double x) const;
  Eigen::VectorXd unit(const Theta& theta) const;
  Theta value(const Eigen::VectorXd& x) const;
  std::optional<Fit> fit_model() const;
  void update();
  Theta what_the_fit_lacks();
};

Calibration::State::State(std::vector<Parameter> p, Measured m, Options o)
    : parameters(std::move(p)), options(o), grid({1}) {
  dimension = parameters.size();
  if (dimension == 0) throw std::invalid_argument("calibration: no parameters");
  for (const Parameter& q : parameters) {
    if (!(std::isfinite(q.lo) && std::isfinite(q.hi) && q.lo < q.hi))
      throw std::invalid_argument("calibration: parameter " + q.name + " needs finite lo < hi");
    if (q.log_scale && !(q.lo > 0))
      throw std::invalid_argument("calibration: parameter " + q.name + " on a log scale needs lo > 0");
  }
  features = m.value.size();
  if (features == 0 || m.variance.size() != features)
    throw std::invalid_argument("calibration: one measurement variance per measured feature, at least one feature");
  measured = Eigen::Map<const Eigen::VectorXd>(m.value.data(), static_cast<Eigen::Index>(features));
  variance = Eigen::Map<const Eigen::VectorXd>(m.variance.data(), static_cast<Eigen::Index>(features));
  if (!measured.allFinite() || !variance.allFinite() || (variance.array() < 0).any())
    throw std::invalid_argument("calibration: measured features and variances must be finite, variances >= 0");
  if (!(options.confidence > 0 && options.confidence < 1))
    throw std::invalid_argument("calibration: confidence must lie in (0, 1)");
  if (options.initial_replicas == 0)
    throw std::invalid_argument("calibration: at least one initial replica (the seed scatter needs one)");
  if (options.stable_additions == 0 || !(options.stable_fraction > 0) || !(options.surrogate_sd_fraction > 0))
    throw std::invalid_argument("calibration: the stopping rule needs positive fractions and additions");
  budget = options.max_simulations > 0 ? options.max_simulations : (dimension == 1 ? 20 : 120);
  for (const Eigen::VectorXd& x : initial_design(dimension, options.initial_replicas, options.seed))
    initial.push_back(value(x));
  initial_runs = initial.size();
  final_dof = std::min(options.final_replicate_dof, 0.5 * static_cast<double>(budget));
  if (budget < initial_runs)
    throw std::invalid_argument("calibration: max_simulations is below the initial design's " +
                                std::to_string(initial_runs) + " runs");
  const std::size_t n = options.grid_points > 0 ? options.grid_points : default_grid_points(dimension);
  grid = UnitGrid(std::vector<std::size_t>(dimension, n));
  centres = grid.centres();
}

double Calibration::State::to_unit(std::size_t j, double theta) const {
  const Parameter& q = parameters[j];
  if (q.log_scale) return std::log(theta / q.lo) / std::log(q.hi / q.lo);
  return (theta - q.lo) / (q.hi - q.lo);
}

double Calibration::State::from_unit(std::size_t j, double x) const {
  const Parameter& q = parameters[j];
  if (q.log_scale) return q.lo * std::pow(q.hi / q.lo, x);
  return q.lo + x * (q.hi - q.lo);
}

Eigen::VectorXd Calibration::State::unit(const Theta& theta) const {
  Eigen::VectorXd x(static_cast<Eigen::Index>(dimension));
  for (std::size_t j = 0; j < dimension; ++j) x(static_cast<Eigen::Index>(j)) = to_unit(j, theta[j]);
  return x;
}

Theta Calibration::State::value(const Eigen::VectorXd& x) const {
  Theta theta(dimension);
  for (std::size_t j = 0; j < dimension; ++j) theta[j] = from_unit(j, x(static_cast<Eigen::Index>(j)));
  return theta;
}

std::optional<Fit> Calibration::State::fit_model() const {
  std::vector<Site> sites;
  for (const Run& r : runs) {
    if (sites.empty() || sites.back().theta != r.theta) sites.push_back({r.theta, unit(r.theta), {}});
    sites.back().runs.push_back(r.y);
  }
  std::vector<std::vector<Eigen::VectorXd>> groups;
  for (const Site& s : sites) groups.push_back(s.runs);
  SeedScatter scatter = pool_seed_scatter(groups, options.scatter);
  // The surrogate's linear mean has dimension + 1 coefficients; it needs more sites, and
  // sites that span every dimension (a nested model's shared points all lie at one value
  // of the extension's parameter until its own design has run).
  if (scatter.dof == 0 || sites.size() <= dimension + 1) return std::nullopt;
  {
    Eigen::MatrixXd design(static_cast<Eigen::Index>(sites.size()), static_cast<Eigen::Index>(dimension + 1));
    for (std::size_t i = 0; i < sites.size(); ++i) {
      design(static_cast<Eigen::Index>(i), 0) = 1;
      design.row(static_cast<Eigen::Index>(i)).tail(static_cast<Eigen::Index>(dimension)) = sites[i].x.transpose();
    }
    if (Eigen::ColPivHouseholderQR<Eigen::MatrixXd>(design).rank() <= static_cast<Eigen::Index>(dimension))
      return std::nullopt;
  }

  const auto n_sites = static_cast<Eigen::Index>(sites.size());
  const auto k_features = static_cast<Eigen::Index>(features);
  Eigen::MatrixXd x(static_cast<Eigen::Index>(dimension), n_sites), mean(k_features, n_sites),
      noise(k_features, n_sites);
  for (Eigen::Index i = 0; i < n_sites; ++i) {
    const Site& s = sites[static_cast<std::size_t>(i)];
    x.col(i) = s.x;
    Eigen::VectorXd m = Eigen::VectorXd::Zero(k_features);
    for (const auto& y : s.runs) m += y;
    mean.col(i) = m / static_cast<double>(s.runs.size());
    // The nugget: one run's seed variance over the number of runs averaged.
    noise.col(i) = scatter.at(mean.col(i)).diagonal() / static_cast<double>(s.runs.size());
  }
  std::vector<GaussianProcess> surrogate;
  for (Eigen::Index k = 0; k < k_features; ++k)
    surrogate.emplace_back(x, mean.row(k).transpose(), noise.row(k).transpose(), MeanFunction::linear);

  // The surrogate on the grid.
  const auto cells = static_cast<Eigen::Index>(grid.size());
  Eigen::MatrixXd f(k_features, cells), g(k_features, cells);
  for (Eigen::Index b = 0; b < cells; b += kPredictionBlock) {
    const Eigen::Index len = std::min(kPredictionBlock, cells - b);
    for (Eigen::Index k = 0; k < k_features; ++k) {
      const auto p = surrogate[static_cast<std::size_t>(k)].predict(centres.middleCols(b, len));
      f.row(k).segment(b, len) = p.mean.transpose();
      g.row(k).segment(b, len) = p.variance.transpose();
    }
  }

  // Student t for the estimated seed variance (Satterthwaite degrees of freedom), its
  // share of the likelihood variance taken at the mean of the site means.
  const Eigen::VectorXd s_ref = scatter.at(mean.rowwise().mean()).diagonal();
  const double seed_share =
      (s_ref.array() / (variance + s_ref).array().max(1e-300)).sum() / static_cast<double>(features);
  const double dof = likelihood_dof(scatter.dof, seed_share);
  FeatureLikelihood likelihood(k_features, dof);
  Eigen::VectorXd log_density(cells);
  Eigen::MatrixXd cov(k_features, k_features);
  Eigen::VectorXd residual(k_features);
  std::vector<double> share(features, 0.0);
  std::vector<Eigen::VectorXd> t_cell(features, Eigen::VectorXd(cells));
  for (Eigen::Index c = 0; c < cells; ++c) {
    cov = scatter.at(f.col(c));
    for (Eigen::Index k = 0; k < k_features; ++k) t_cell[static_cast<std::size_t>(k)](c) = variance(k) + cov(k, k);
    // The surrogates' errors, fully correlated across the features: they come from one
    // design, so where it is sparse every feature's surrogate is off at the same place.
    // Independent errors would count one gap in the design K times.
    cov.diagonal() += variance;
    cov.noalias() += g.col(c).cwiseSqrt() * g.col(c).cwiseSqrt().transpose();
    residual = measured - f.col(c);
    log_density(c) = likelihood(residual, cov);
  }
  GridPosterior posterior(grid, log_density);
  for (std::size_t k = 0; k < features; ++k)
    share[k] = posterior.probability().dot(
        (g.row(static_cast<Eigen::Index>(k)).transpose().array() / t_cell[k].array().max(1e-300)).matrix());

  Fit fit{std::move(sites), std::move(surrogate), std::move(scatter), std::move(posterior), {}, {}, {}, {}, {}, share,
          std::move(f), std::move(g), std::move(log_density), dof};
  for (std::size_t j = 0; j < dimension; ++j) {
    const GridPosterior::Interval interval = fit.posterior.interval(j, options.confidence);
    fit.low.push_back(interval.low);
    fit.median.push_back(fit.posterior.quantile(j, 0.5));
    fit.high.push_back(interval.high);
    fit.credible.push_back(interval.credible);
    fit.likelihood_ratio.push_back(interval.likelihood_ratio);
  }
  return fit;
}

void Calibration::State::update() {
  fit = fit_model();
  if (fit) {
    std::vector<double> ends;
    for (std::size_t j = 0; j < dimension; ++j) {
      ends.push_back(fit->low[j]);
      ends.push_back(fit->high[j]);
    }
    history.push_back(std::move(ends));
  }
  if (stop != StopReason::running) return;
  if (runs.size() >= budget) {
    stop = StopReason::budget;
    return;
  }
  if (!fit || runs.size() < initial_runs || history.size() <= options.stable_additions) return;
  for (std::size_t j = 0; j < dimension; ++j) {
    const double allowed = options.stable_fraction * (fit->high[j] - fit->low[j]);
    for (std::size_t t = history.size() - options.stable_additions; t < history.size(); ++t)
      for (std::size_t e = 2 * j; e < 2 * j + 2; ++e)
        if (std::abs(history[t][e] - history[t - 1][e]) > allowed) return;
  }
  for (const double s : fit->surrogate_share)
    if (std::sqrt(s) > options.surrogate_sd_fraction) return;
  if (fit->scatter.dof < final_dof) return;
  stop = StopReason::converged;
}

// With nothing in flight and no posterior (runs abandoned, or results that cannot be
// fitted yet): a replica if the seed scatter has no degree of freedom, else a new point.
Theta Calibration::State::what_the_fit_lacks() {
  std::vector<Theta> distinct;
  bool replicated = false;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (i > 0 && runs[i].theta == runs[i - 1].theta) replicated = true;
    if (i == 0 || runs[i].theta != runs[i - 1].theta) distinct.push_back(runs[i].theta);
  }
  if (!replicated)
    return distinct.empty() ? value(Eigen::VectorXd::Constant(static_cast<Eigen::Index>(dimension), 0.5))
                            : distinct.front();
  Random random(mix_seed(options.seed, {runs.size(), ++fallbacks}));
  Eigen::VectorXd x(static_cast<Eigen::Index>(dimension));
  for (Eigen::Index j = 0; j < x.size(); ++j) x(j) = random.uniform();
  return value(x);
}

Calibration::Calibration(std::vector<Parameter> parameters, Measured measured, Options options)
    : s_(std::make_unique<State>(std::move(parameters), std::move(measured), options)) {}
Calibration::~Calibration() = default;
Calibration::Calibration(Calibration&&) noexcept = default;
Calibration& Calibration::operator=(Calibration&&) noexcept = default;

std::vector<std::vector<double>> Calibration::propose(std::size_t n) {
  State& s = *s_;
  std::vector<Theta> out;
  if (done()) return out;
  n = std::min(n, s.budget - std::min(s.budget, s.runs.size() + s.pending.size()));
  while (out.size() < n && !s.initial.empty()) {
    out.push_back(s.initial.front());
    s.pending.push_back(s.initial.front());
    s.initial.pop_front();
  }
  if (out.size() == n) return out;
  if (!s.fit) {
    if (s.pending.empty()) {
      out.push_back(s.what_the_fit_lacks());
      s.pending.push_back(out.back());
    }
    return out;
  }
  // Sites: the points told and those in flight; a run there adds a degree of freedom.
  std::vector<Theta> site_theta;
  std::vector<std::size_t> count;
  for (const Site& site : s.fit->sites) {
    site_theta.push_back(site.theta);
    count.push_back(site.runs.size());
  }
  for (const Theta& p : s.pending) {
    const auto it = std::find(site_theta.begin(), site_theta.end(), p);
    if (it == site_theta.end()) {
      site_theta.push_back(p);
      count.push_back(1);
    } else {
      ++count[static_cast<std::size_t>(it - site_theta.begin())];
    }
  }
  double dof = 0;
  for (const std::size_t c : count) dof += static_cast<double>(c - 1);
  DesignInput in{
      .surrogate = &s.fit->surrogate,
      .scatter = &s.fit->scatter,
      .measurement_variance = s.variance,
      .posterior = &s.fit->posterior,
      .confidence = s.options.confidence,
      .sites = Eigen::MatrixXd(static_cast<Eigen::Index>(s.dimension), static_cast<Eigen::Index>(site_theta.size())),
      .in_flight = Eigen::MatrixXd(static_cast<Eigen::Index>(s.dimension), static_cast<Eigen::Index>(s.pending.size())),
      .dof = dof,
      .min_dof = s.options.min_replicate_dof,
      .final_dof = s.final_dof,
      .runs_left = s.budget - std::min(s.budget, s.runs.size() + s.pending.size())};
  for (std::size_t i = 0; i < site_theta.size(); ++i)
    in.sites.col(static_cast<Eigen::Index>(i)) = s.unit(site_theta[i]);
  for (std::size_t i = 0; i < s.pending.size(); ++i)
    in.in_flight.col(static_cast<Eigen::Index>(i)) = s.unit(s.pending[i]);
  for (const DesignChoice& c :
       choose_batch(in, n - out.size(), mix_seed(s.options.seed, {s.runs.size(), s.pending.size()}))) {
    out.push_back(c.site ? site_theta[*c.site] : s.value(c.x));
    s.pending.push_back(out.back());
  }
  return out;
}

void Calibration::tell(const std::vector<double>& theta, const Features& features) {
  State& s = *s_;
  if (theta.size() != s.dimension) throw std::invalid_argument("tell: one value per parameter");
  for (std::size_t j = 0; j < s.dimension; ++j) {
    const double x = s.to_unit(j, theta[j]);
    if (!(x >= -1e-9 && x <= 1 + 1e-9))
      throw std::invalid_argument("tell: " + s.parameters[j].name + " = " + number(theta[j]) +
                                  " is outside its prior range");
  }
  if (features.value.size() != s.features) throw std::invalid_argument("tell: one value per measured feature");
  Run run{theta, Eigen::Map<const Eigen::VectorXd>(features.value.data(), static_cast<Eigen::Index>(s.features))};
  if (!run.y.allFinite()) throw std::invalid_argument("tell: features must be finite");
  if (s.options.scatter == ScatterModel::proportional && (run.y.array() == 0).any())
    throw std::invalid_argument("tell: a seed scatter proportional to the features needs features != 0");
  const auto it = std::find(s.pending.begin(), s.pending.end(), theta);
  if (it != s.pending.end()) s.pending.erase(it);
  s.runs.insert(std::upper_bound(s.runs.begin(), s.runs.end(), run, run_less), std::move(run));
  s.update();
}

void Calibration::abandon(const std::vector<double>& theta) {
  const auto it = std::find(s_->pending.begin(), s_->pending.end(), theta);
  if (it == s_->pending.end()) throw std::invalid_argument("abandon: no simulation in flight at this point");
  s_->pending.erase(it);
}

bool Calibration::done() const { return s_->stop != StopReason::running; }

std::size_t Calibration::in_flight() const { return s_->pending.size(); }

Result Calibration::result() const {
  const State& s = *s_;
  Result r{.confidence = s.options.confidence, .n_simulations = s.runs.size(), .stop_reason = s.stop};
  const std::string stopped = s.stop == StopReason::converged ? "converged"
                              : s.stop == StopReason::budget
                                  ? "stopped at the budget of " + std::to_string(s.budget) + " simulations"
                                  : "still running";
  if (!s.fit) {
    r.text = "no posterior yet (" + std::to_string(s.runs.size()) +
             " results: the surrogate needs more distinct points and the seed scatter a replica); " + stopped + "\n";
    return r;
  }
  const Fit& fit = *s.fit;
  r.n_points = fit.sites.size();
  r.seed_scatter_dof = fit.scatter.dof;
  Eigen::VectorXd x_hat(static_cast<Eigen::Index>(s.dimension));
  for (std::size_t j = 0; j < s.dimension; ++j) x_hat(static_cast<Eigen::Index>(j)) = fit.median[j];
  Eigen::VectorXd f_hat(static_cast<Eigen::Index>(s.features));
  for (std::size_t k = 0; k < s.features; ++k)
    f_hat(static_cast<Eigen::Index>(k)) = fit.surrogate[k].predict(x_hat).mean(0);
  const Eigen::VectorXd s2 = fit.scatter.at(f_hat).diagonal();
  for (Eigen::Index k = 0; k < s2.size(); ++k) r.seed_scatter_sd.push_back(std::sqrt(s2(k)));

  const std::string percent = format("%.0f %%", 100 * s.options.confidence);
  r.text = format("%.0f simulations", static_cast<double>(s.runs.size())) + " at " + std::to_string(fit.sites.size()) +
           " points, seed scatter from " + format("%.0f", fit.scatter.dof) + " replicate degrees of freedom; " +
           stopped + "\n";
  // The density at a bound at least exp(-z^2/2) of the peak: a normal posterior of that
  // peak would reach the bound inside its interval, so the prior, not the data, ends it.
  const double z = normal_quantile(0.5 * (1 + s.options.confidence));
  const double edge = std::exp(-0.5 * z * z);
  // The likelihood covariance at the estimate, for the local resolution.
  Eigen::MatrixXd cov = fit.scatter.at(f_hat);
  cov.diagonal() += s.variance;
  Eigen::VectorXd gp_sd(static_cast<Eigen::Index>(s.features));
  for (std::size_t k = 0; k < s.features; ++k)
    gp_sd(static_cast<Eigen::Index>(k)) = std::sqrt(fit.surrogate[k].predict(x_hat).variance(0));
  cov += gp_sd * gp_sd.transpose();
  const Eigen::LDLT<Eigen::MatrixXd> cov_ldlt(cov);
  for (std::size_t j = 0; j < s.dimension; ++j) {
    const Parameter& q = s.parameters[j];
    const Eigen::VectorXd m = fit.posterior.marginal(j);
    // The data's information on this parameter from the surrogate's gradient along it
    // (unit coordinates, the others at their estimates), at the estimate and at both ends
    // of its interval: the coarsest of the three decides. At the estimate alone a
    // surrogate that rises a little inside a saturated range would look resolved there
    // while the interval's end lies where the features are flat.
    auto information_at = [&](double xj) {
      constexpr double h = 1e-3;
      Eigen::MatrixXd ends(static_cast<Eigen::Index>(s.dimension), 2);
      ends.col(0) = x_hat;
      ends.col(1) = x_hat;
      ends(static_cast<Eigen::Index>(j), 0) = std::max(0.0, xj - h);
      ends(static_cast<Eigen::Index>(j), 1) = std::min(1.0, xj + h);
      Eigen::VectorXd gradient(static_cast<Eigen::Index>(s.features));
      for (std::size_t k = 0; k < s.features; ++k) {
        const Eigen::VectorXd f2 = fit.surrogate[k].predict(ends).mean;
        gradient(static_cast<Eigen::Index>(k)) =
            (f2(1) - f2(0)) / (ends(static_cast<Eigen::Index>(j), 1) - ends(static_cast<Eigen::Index>(j), 0));
      }
      return gradient.dot(cov_ldlt.solve(gradient));
    };
    const double information =
        std::min({information_at(fit.median[j]), information_at(fit.low[j]), information_at(fit.high[j])});
    ParameterResult p{.name = q.name,
                      .estimate = s.from_unit(j, fit.median[j]),
                      .credible_low = s.from_unit(j, fit.credible[j].first),
                      .credible_high = s.from_unit(j, fit.credible[j].second),
                      .likelihood_low = s.from_unit(j, fit.likelihood_ratio[j].first),
                      .likelihood_high = s.from_unit(j, fit.likelihood_ratio[j].second),
                      .low_end_is_prior = m(0) >= edge * m.maxCoeff(),
                      .high_end_is_prior = m(m.size() - 1) >= edge * m.maxCoeff(),
                      .width_fraction = fit.high[j] - fit.low[j],
                      .resolution_fraction = information > 0 ? z / std::sqrt(information) : HUGE_VAL};
    // The hull of the two, taken after the conversion: the same value as converting the
    // unit hull (the map is monotone), and equal bit for bit to one of its ends whatever
    // the compiler contracts into an FMA at each call of from_unit.
    p.ci_low = std::min(p.credible_low, p.likelihood_low);
    p.ci_high = std::max(p.credible_high, p.likelihood_high);
    p.identifiable =
        p.width_fraction <= s.options.max_width_fraction && p.resolution_fraction <= s.options.max_resolution_fraction;
    const std::string interval = number(p.ci_low) + " .. " + number(p.ci_high);
    if (p.identifiable) {
      r.text += q.name + " = " + number(p.estimate) + ", " + percent + " interval " + interval;
      if (p.low_end_is_prior) r.text += " (the lower end is near the prior's " + number(q.lo) + ")";
      if (p.high_end_is_prior) r.text += " (the upper end is near the prior's " + number(q.hi) + ")";
      r.text += "\n";
    } else if (p.width_fraction > s.options.max_width_fraction) {
      r.text += q.name + ": not identifiable: the " + percent + " interval " + interval + " covers " +
                format("%.0f %%", 100 * p.width_fraction) + " of the prior range " + number(q.lo) + " .. " +
                number(q.hi) + "; the features do not determine it\n";
    } else if (p.high_end_is_prior && !p.low_end_is_prior) {
      r.text += q.name + ": not identifiable above " + number(p.ci_low) +
                ": the features change too little there against their scatter; " + q.name + " >= " + number(p.ci_low) +
                " (" + percent + "), the upper end is the prior's " + number(q.hi) + "\n";
    } else if (p.low_end_is_prior && !p.high_end_is_prior) {
      r.text += q.name + ": not identifiable below " + number(p.ci_high) +
                ": the features change too little there against their scatter; " + q.name + " <= " + number(p.ci_high) +
                " (" + percent + "), the lower end is the prior's " + number(q.lo) + "\n";
    } else {
      r.text += q.name + ": not identifiable around " + number(p.estimate) +
                ": the features change too little there against their scatter; the " + percent + " interval " +
                interval + " is what the data allow, not a confident point\n";
    }
    r.parameters.push_back(std::move(p));
  }
  return r;
}

SurrogateValue Calibration::surrogate(const std::vector<double>& theta) const {
  const State& s = *s_;
  if (!s.fit) throw std::logic_error("surrogate: no fit yet");
  if (theta.size() != s.dimension) throw std::invalid_argument("surrogate: one value per parameter");
  SurrogateValue v;
  const Eigen::VectorXd x = s.unit(theta);
  for (const GaussianProcess& gp : s.fit->surrogate) {
    const auto p = gp.predict(x);
    v.mean.push_back(p.mean(0));
    v.sd.push_back(std::sqrt(p.variance(0)));
  }
  return v;
}

Marginal Calibration::marginal(std::size_t parameter) const {
  const State& s = *s_;
  if (!s.fit) throw std::logic_error("marginal: no fit yet");
  if (parameter >= s.dimension) throw std::invalid_argument("marginal: no such parameter");
  const Eigen::VectorXd m = s.fit->posterior.marginal(parameter);
  Marginal out;
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    out.theta.push_back(s.from_unit(parameter, (static_cast<double>(i) + 0.5) / static_cast<double>(m.size())));
    out.probability.push_back(m(i));
  }
  return out;
}

double Evidence::bic() const {
  return -2 * max_log_likelihood + static_cast<double>(parameters) * std::log(static_cast<double>(features));
}

Evidence Calibration::evidence() const {
  const State& s = *s_;
  if (!s.fit) throw std::logic_error("evidence: no fit yet");
  const Eigen::VectorXd& l = s.fit->log_likelihood;
  Eigen::Index best = 0;
  const double top = l.maxCoeff(&best);
  Evidence e{.log_evidence = top + std::log((l.array() - top).exp().mean()),
             .max_log_likelihood = top,
             .theta_max = s.value(s.centres.col(best)),
             .features = s.features,
             .parameters = s.dimension};
  return e;
}

Prediction Calibration::predict_held_out(const std::vector<std::size_t>& held_out) const {
  const State& s = *s_;
  if (!s.fit) throw std::logic_error("predict_held_out: no fit yet");
  const Fit& fit = *s.fit;
  std::vector<bool> held(s.features, false);
  for (const std::size_t k : held_out) {
    if (k >= s.features || held[k]) throw std::invalid_argument("predict_held_out: each feature index once, in range");
    held[k] = true;
  }
  std::vector<Eigen::Index> h, t;
  for (std::size_t k = 0; k < s.features; ++k) (held[k] ? h : t).push_back(static_cast<Eigen::Index>(k));
  if (h.empty() || t.empty()) throw std::invalid_argument("predict_held_out: hold out at least one feature, keep one");
  const auto nh = static_cast<Eigen::Index>(h.size()), nt = static_cast<Eigen::Index>(t.size());
  const auto cells = static_cast<Eigen::Index>(s.grid.size());
  const bool normal = fit.likelihood_dof >= 1e7;
  FeatureLikelihood kept(nt, fit.likelihood_dof);
  // A multivariate t conditioned on nt of its components is a t with dof + nt degrees of
  // freedom and its conditional scale widened by (dof + q) / (dof + nt) (Kotz & Nadarajah
  // 2004, section 1.11), q the kept residual's squared Mahalanobis length.
  FeatureLikelihood given(nh, normal ? fit.likelihood_dof : fit.likelihood_dof + static_cast<double>(nt));
  Eigen::VectorXd log_kept(cells), log_given(cells);
  Eigen::MatrixXd m_h(nh, cells), v_h(nh, cells);
  Eigen::MatrixXd cov(s.features, s.features), c_tt(nt, nt), c_ht(nh, nt), c_hh(nh, nh);
  Eigen::VectorXd r_t(nt), r_h(nh), sd;
  for (Eigen::Index c = 0; c < cells; ++c) {
    cov = fit.scatter.at(fit.grid_mean.col(c));
    cov.diagonal() += s.variance;
    sd = fit.grid_variance.col(c).cwiseSqrt();
    cov.noalias() += sd * sd.transpose();
    for (Eigen::Index i = 0; i < nt; ++i) {
      r_t(i) = s.measured(t[i]) - fit.grid_mean(t[i], c);
      for (Eigen::Index j = 0; j < nt; ++j) c_tt(i, j) = cov(t[i], t[j]);
      for (Eigen::Index j = 0; j < nh; ++j) c_ht(j, i) = cov(h[j], t[i]);
    }
    for (Eigen::Index i = 0; i < nh; ++i) {
      r_h(i) = s.measured(h[i]) - fit.grid_mean(h[i], c);
      for (Eigen::Index j = 0; j < nh; ++j) c_hh(i, j) = cov(h[i], h[j]);
    }
    log_kept(c) = kept(r_t, c_tt);
    const Eigen::LLT<Eigen::MatrixXd> llt(c_tt);
    const Eigen::VectorXd shift = c_ht * llt.solve(r_t);  // conditional mean of the held-out residual
    Eigen::MatrixXd scale = c_hh - c_ht * llt.solve(c_ht.transpose());
    if (!normal) scale *= (fit.likelihood_dof + r_t.dot(llt.solve(r_t))) / (fit.likelihood_dof + static_cast<double>(nt));
    log_given(c) = given(r_h - shift, scale);
    for (Eigen::Index i = 0; i < nh; ++i) {
      m_h(i, c) = fit.grid_mean(h[i], c) + shift(i);
      // The variance of a t of dof nu and scale S is S nu / (nu - 2); a normal's is S.
      const double nu = fit.likelihood_dof + static_cast<double>(nt);
      v_h(i, c) = scale(i, i) * (normal || nu <= 2 ? 1.0 : nu / (nu - 2));
    }
  }
  const double top = log_kept.maxCoeff();
  Eigen::VectorXd w = (log_kept.array() - top).exp().matrix();
  w /= w.sum();
  Prediction p;
  const Eigen::ArrayXd joint = log_given.array() + w.array().max(1e-300).log();
  const double joint_top = joint.maxCoeff();
  p.log_density = joint_top + std::log((joint - joint_top).exp().sum());
  for (Eigen::Index i = 0; i < nh; ++i) {
    const double mean = m_h.row(i).dot(w);
    const double second = (v_h.row(i).array() + m_h.row(i).array().square()).matrix().dot(w);
    p.measured.push_back(s.measured(h[i]));
    p.mean.push_back(mean);
    p.sd.push_back(std::sqrt(std::max(0.0, second - mean * mean)));
  }
  return p;
}

Misfit Calibration::misfit() const {
  const State& s = *s_;
  if (!s.fit) throw std::logic_error("misfit: no fit yet");
  const Fit& fit = *s.fit;
  // At the likelihood's largest grid cell, where the chi^2 null with K - d degrees of
  // freedom applies (the marginal medians can lie off a ridge of two correlated parameters).
  Eigen::Index best = 0;
  fit.log_likelihood.maxCoeff(&best);
  const Eigen::VectorXd x_hat = s.centres.col(best);
  const auto k_features = static_cast<Eigen::Index>(s.features);
  Eigen::VectorXd f_hat(k_features), gp_sd(k_features);
  for (Eigen::Index k = 0; k < k_features; ++k) {
    const auto p = fit.surrogate[static_cast<std::size_t>(k)].predict(x_hat);
    f_hat(k) = p.mean(0);
    gp_sd(k) = std::sqrt(p.variance(0));
  }
  Eigen::MatrixXd cov = fit.scatter.at(f_hat);
  cov.diagonal() += s.variance;
  cov.noalias() += gp_sd * gp_sd.transpose();
  const Eigen::VectorXd r = s.measured - f_hat;
  Misfit m;
  for (Eigen::Index k = 0; k < k_features; ++k) {
    m.residual.push_back(r(k));
    m.sd.push_back(std::sqrt(cov(k, k)));
    m.standardized.push_back(r(k) / m.sd.back());
  }
  m.statistic = r.dot(Eigen::LDLT<Eigen::MatrixXd>(cov).solve(r));
  m.dof = std::max(1.0, static_cast<double>(s.features) - static_cast<double>(s.dimension));
  m.p_value = chi_square_upper_tail(m.statistic, m.dof);
  return m;
}

}  // namespace cofsweep::fit
