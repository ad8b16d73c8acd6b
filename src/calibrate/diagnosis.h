// The diagnosis (docs/diagnosis.md): the base model and its candidate extensions fitted
// side by side into one archive, each scored by how well it predicts measured features
// it was not fitted to, and the choice between them.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "calibrate/candidates.h"
#include "calibrate/fit_record.h"
#include "calibrate/fit_source.h"
#include "ensemble/case_source.h"

namespace cofsweep::calibrate {

// The screening of the candidates before their joint fits (docs/diagnosis.md, "Screening"):
// each extension parameter moved by a finite step from its base value to the far end of
// its prior, at the base fit's mu, a few replicas run there, and the features' shift compared with the base model's
// residuals. A slope at the base value would miss an effect with a threshold (cohesion
// does nothing until it holds contacts open); a step scaled to the prior does not.
struct ScreenOptions {
  std::size_t replicas = 2;  // runs at the step (0: no screening, every candidate fitted)
  // chi^2 drop the step's direction must allow for the candidate to be fitted. 2.71 is
  // chi^2_1's 0.90 quantile: without an effect 1 in 10 candidates is fitted for nothing,
  // and an effect the choice could detect (a drop of about 2 x its threshold) passes.
  double threshold = 2.71;
  // The step's shift must also exceed its own noise (seed scatter, surrogate) at this
  // level: a shift that is noise points anywhere, and against a large misfit its chance
  // alignment alone would pass the threshold.
  double shift_alpha = 0.01;
};

struct Screening {
  double step_value = 0;        // the extension parameter at the step
  std::vector<double> theta;    // (mu, the step) where the replicas ran
  std::size_t replicas = 0;     // of them, done
  double improvement = std::nan("");  // the chi^2 drop the step's direction allows (screen_improvement)
  double shift = std::nan("");        // the size of the step's shift, in noise units, mu's direction removed
  double shift_p_value = std::nan("");  // of that shift under "the step moves nothing" (its own noise)
  std::vector<double> shift_z;           // the step's shift of each feature, in the base misfit's noise units
  bool fitted = true;           // passed (or could not be screened): fitted jointly
  std::size_t first_point = 0;  // the candidate's point number of the first replica
  int halvings = 0;             // the step halved toward the base value after all its runs failed
};

// The linearised chi^2 drop that moving along a step's shift allows once mu has refitted:
// with z the base model's standardized residuals, d the step's shift of the features and
// g mu's direction per unit of mu (both in the same noise units), the least |z - a d - b g|^2
// over a step a along d (a >= 0 only when `one_sided`: an extension whose base value is its
// range's bound moves one way) and a change b of mu within [mu_lo, mu_hi] (what is left of
// mu's prior range, so that a base fit against its prior's bound can be helped by an
// extension that moves the features as mu does), subtracted from the least over b alone.
// 0 when d moves nothing that mu cannot.
double screen_improvement(const std::vector<double>& z, const std::vector<double>& d, const std::vector<double>& g,
                          bool one_sided, double mu_lo = -std::numeric_limits<double>::infinity(),
                          double mu_hi = std::numeric_limits<double>::infinity());

// The base model's fit first; then every candidate screened (all at once); then every
// candidate that passed fitted, one after the other (each then proposes from its own
// results only), each told the base fit's simulations as points of its own model (at the
// extension's base value) and its screening runs before it proposes any. Cases carry
// their model's name as their label ("base", a candidate's name).
// Forward selection of a second cause (docs/diagnosis.md, "Two causes"): once the single
// candidates are fitted and one explains the data (decide() below, with these folds and
// this threshold), the models with it and each other fitted candidate are fitted in turn
// (mu and both parameters), each told every simulation of the models nested in it.
struct SelectionOptions {
  bool forward = true;
  std::vector<std::vector<std::size_t>> folds;  // held_out_folds
  double threshold = 2, misfit_alpha = 0.01;
  std::size_t pair_budget = 30;  // new simulations per pair
};

class DiagnosisSource : public ensemble::CaseSource {
 public:
  // `budget`: new simulations per candidate beyond the base fit's shared ones.
  DiagnosisSource(const shear::CaseParameters& base, std::vector<CandidateModel> candidates,
                  const std::vector<observe::LevelTarget>& levels, FitObjective objective, const fit::Options& options,
                  std::size_t candidate_budget, BedFeatures bed = {}, ScreenOptions screen = {},
                  SelectionOptions selection = {});

  std::vector<config::SweepCase> more_cases(std::size_t first_index, std::size_t idle_workers) override;
  void on_done(const config::SweepCase& c, const shear::CaseResult& result) override;
  void on_failed(const config::SweepCase& c, const std::string& message) override;
  [[nodiscard]] bool finished() const override;
  // A resumed diagnosis: every model's done cases told again.
  void replay(const store::ArchiveReader& archive);

  [[nodiscard]] const FitSource& base() const { return *base_; }
  [[nodiscard]] const std::vector<std::unique_ptr<FitSource>>& candidates() const { return fits_; }
  [[nodiscard]] const std::vector<CandidateModel>& models() const { return models_; }
  // Per candidate; complete once finished().
  [[nodiscard]] const std::vector<Screening>& screening() const { return screening_; }
  // The models of two causes fitted by the forward selection: (first, second) candidate
  // indices and the fit, labelled "<first>+<second>".
  struct Pair {
    std::size_t first = 0, second = 0;
    std::unique_ptr<FitSource> fit;
  };
  [[nodiscard]] const std::vector<Pair>& pairs() const { return pairs_; }

 private:
  void share_base_points();
  void start_screening();
  void decide_screening();
  void start_pairs();
  Pair& pair(std::size_t first, std::size_t second);
  const shear::CaseParameters base_case_;
  const std::vector<observe::LevelTarget> levels_;
  const FitObjective objective_;
  const fit::Options options_;
  const std::size_t candidate_budget_;
  const BedFeatures bed_;
  FitSource& owner(std::size_t case_index);

  std::unique_ptr<FitSource> base_;
  std::vector<CandidateModel> models_;
  std::vector<std::unique_ptr<FitSource>> fits_;
  std::map<std::size_t, std::size_t> owner_;  // case index -> 0 the base, k + 1 candidate k
  bool shared_ = false;
  std::vector<std::size_t> shared_at_;  // per candidate: where in its told points the base fit's begin
  ScreenOptions screen_;
  std::vector<Screening> screening_;
  bool screen_started_ = false, screened_ = false;
  std::size_t screen_in_flight_ = 0;  // screening cases not yet back
  bool screen_started_round_ = false;  // the first round of steps is out
  std::set<std::size_t> screen_cases_;
  std::set<std::pair<std::size_t, std::size_t>> screen_issued_;  // (candidate, point) made in this run
  SelectionOptions selection_;
  std::vector<Pair> pairs_;
  bool paired_ = false;  // the pairs the selection wants exist (none if no cause)
};

// The held-out folds of a fit's features: with two levels or more, every level in turn
// (all its features out, the bed's too); with one level, every shear-to-failure point in
// turn (the preshear point and the bed always kept). Empty when the features allow no fold.
std::vector<std::vector<std::size_t>> held_out_folds(const std::vector<observe::LevelTarget>& levels,
                                                     FitObjective objective, BedFeatures bed = {});

// How well a fitted model explains and predicts the measurement.
struct ModelScore {
  std::string model;                          // "base" or a candidate's name
  std::vector<FitRecord::Parameter> parameters;  // estimates and intervals
  double log_evidence = 0, bic = 0;
  fit::Misfit misfit;  // its residual and standardized residual per feature
  std::vector<std::string> feature_names;
  std::vector<double> measured;
  std::vector<double> fold_log_density;  // log p(held-out | rest), per fold
  double score = 0;                      // their sum: the grouped cross-validation score
  double training_error_pa = 0;          // RMS of (measured - fit) x sigma over the features, at the likelihood's peak
  double held_out_error_pa = 0;          // RMS of (measured - predicted) x sigma over the held-out features
  double held_out_error_se_pa = 0;       // its standard error, from the predictive sd of each held-out feature
  std::size_t n_simulations = 0;         // told to this model's calibration (shared ones included)
};

ModelScore score_model(const std::string& model, const FitSource& source,
                       const std::vector<std::vector<std::size_t>>& folds);

// The choice (docs/diagnosis.md, "The choice"): a candidate explains the data when its
// cross-validation score beats the base model's by more than `threshold` nats and its
// evidence is higher too; the best of those is the cause. Without one: "none" when the
// base model's misfit p-value is at least `misfit_alpha`, else "unexplained".
struct Diagnosis {
  std::string cause;  // "none", "unexplained" or a candidate's name
  bool identifiable = true;
  std::string separating_test;  // when not identifiable: the measurement that would separate the two best
  std::string confused_with;    // when not identifiable: the candidate that explains the data as well
  double threshold = 0;
  std::vector<ModelScore> ranked;  // the candidates, best score first
  ModelScore base;
  int chosen_index = -1;  // into ranked: the cause; -1: the base model
  double gain = 1;        // held-out error base / chosen
  // Every candidate's screening (name, outcome), those not fitted included.
  std::vector<std::pair<std::string, Screening>> screening;
  // The causes: the cause, and a second where the model with both beats it (the forward
  // selection); `combined` that model, the chosen one then.
  std::vector<std::string> causes;
  std::vector<ModelScore> pairs;  // every two-cause model scored, best first
  int combined_index = -1;        // into pairs
  [[nodiscard]] const ModelScore& chosen() const {
    if (combined_index >= 0) return pairs[static_cast<std::size_t>(combined_index)];
    return chosen_index < 0 ? base : ranked[static_cast<std::size_t>(chosen_index)];
  }
};

Diagnosis decide(ModelScore base, std::vector<ModelScore> candidates, const std::vector<CandidateModel>& models,
                 double threshold, double misfit_alpha);

// The forward step: the best two-cause model (named "<first>+<second>") is the chosen one,
// and its second cause is added to `causes`, when its score beats the single cause's by
// more than the threshold and its evidence is higher too. Recomputes the gain.
void add_second_cause(Diagnosis& d, std::vector<ModelScore> pairs);

// The set-up's differences from the lab (docs/diagnosis.md, "Corrections of the set-up"):
// the simulated cell against the lab's, the particles' softness at the measured stresses,
// the shear's inertial number. None is applied yet; each is stated with how much it could
// matter, so that a miss it explains is not read as a material cause.
struct SetUpCorrection {
  std::string name;  // "cell_size", "stiffness", "rate"
  bool applied = false;
  std::vector<std::pair<std::string, double>> figures;  // NaN: not known
  std::string note;
};
// `lab_cell_diameter_m`: from the measured file's metadata or --lab-cell-diameter (NaN:
// not stated). The cell-size law is docs/sensitivity.md's, F_s/F_n = a + b d_p/D with
// b = 7.8 (the quick-default cell at 2 kPa, mu 0.2).
std::vector<SetUpCorrection> set_up_corrections(const shear::CaseParameters& base,
                                                const std::vector<observe::LevelTarget>& levels,
                                                double lab_cell_diameter_m);

// diagnosis.json (docs/diagnosis.md, "Report").
std::string diagnosis_json(const Diagnosis& d, std::size_t n_simulations, const std::vector<SetUpCorrection>& corrections);
// The closing line: "cause: cohesion (k_c = 6.1e4 [5.2e4, 7.0e4]); held-out error 212 Pa -> 48 Pa; 64 simulations".
std::string diagnosis_line(const Diagnosis& d, std::size_t n_simulations);

}  // namespace cofsweep::calibrate
