// The diagnosis (docs/diagnosis.md): the base model and its candidate extensions fitted
// side by side into one archive, each scored by how well it predicts measured features
// it was not fitted to, and the choice between them.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "calibrate/candidates.h"
#include "calibrate/fit_record.h"
#include "calibrate/fit_source.h"
#include "ensemble/case_source.h"

namespace cofsweep::calibrate {

// The base model's fit first; then every candidate's, one after the other (each then
// proposes from its own results only), each told the base fit's simulations
// as points of its own model (at the extension's base value) before it proposes any. Cases carry their model's name as their label ("base", a candidate's name).
class DiagnosisSource : public ensemble::CaseSource {
 public:
  // `budget`: new simulations per candidate beyond the base fit's shared ones.
  DiagnosisSource(const shear::CaseParameters& base, std::vector<CandidateModel> candidates,
                  const std::vector<observe::LevelTarget>& levels, FitObjective objective, const fit::Options& options,
                  std::size_t candidate_budget, BedFeatures bed = {});

  std::vector<config::SweepCase> more_cases(std::size_t first_index, std::size_t idle_workers) override;
  void on_done(const config::SweepCase& c, const shear::CaseResult& result) override;
  void on_failed(const config::SweepCase& c, const std::string& message) override;
  [[nodiscard]] bool finished() const override;
  // A resumed diagnosis: every model's done cases told again.
  void replay(const store::ArchiveReader& archive);

  [[nodiscard]] const FitSource& base() const { return *base_; }
  [[nodiscard]] const std::vector<std::unique_ptr<FitSource>>& candidates() const { return fits_; }
  [[nodiscard]] const std::vector<CandidateModel>& models() const { return models_; }

 private:
  void share_base_points();
  FitSource& owner(std::size_t case_index);

  std::unique_ptr<FitSource> base_;
  std::vector<CandidateModel> models_;
  std::vector<std::unique_ptr<FitSource>> fits_;
  std::map<std::size_t, std::size_t> owner_;  // case index -> 0 the base, k + 1 candidate k
  bool shared_ = false;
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
  fit::Misfit misfit;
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
  [[nodiscard]] const ModelScore& chosen() const { return chosen_index < 0 ? base : ranked[static_cast<std::size_t>(chosen_index)]; }
};

Diagnosis decide(ModelScore base, std::vector<ModelScore> candidates, const std::vector<CandidateModel>& models,
                 double threshold, double misfit_alpha);

// diagnosis.json (docs/diagnosis.md, "Report").
std::string diagnosis_json(const Diagnosis& d, std::size_t n_simulations, const std::string& corrections_note);
// The closing line: "cause: cohesion (k_c = 6.1e4 [5.2e4, 7.0e4]); held-out error 212 Pa -> 48 Pa; 64 simulations".
std::string diagnosis_line(const Diagnosis& d, std::size_t n_simulations);

}  // namespace cofsweep::calibrate
