// The diagnosis' catalogue of material causes: each a model extension with its own
// parameter, prior range and physical meaning, run through the DEM (docs/diagnosis.md,
// "Candidates"). A candidate model is the base model with that parameter freed (and the
// sub-model it needs switched on); the base model is the candidate at its base value.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "calibrate/objective.h"
#include "shear/case_parameters.h"

namespace cofsweep::calibrate {

struct Candidate {
  std::string name;     // "cohesion", "capillary_cohesion", ...
  std::string key;      // the config key it frees
  std::string meaning;  // what the parameter is, physically
  // What the extension moves, so that its signature can be told from the others'; and the
  // measurement that separates it from the candidates it is confused with.
  std::string signature, separating_measurement;
  // Settings the extension needs on top of the base case (key, value as TOML text): the
  // sub-model it lives in, and the protocol (cohesion switched on after a dry fill).
  std::vector<std::pair<std::string, std::string>> settings;
};

// cohesion, capillary_cohesion, rolling_resistance, wall_friction, polydispersity.
const std::vector<Candidate>& candidate_catalogue();

// "all" or a comma-separated list of catalogue names. Throws InputError("--candidates")
// naming an unknown one (with the nearest name) or one given twice.
std::vector<const Candidate*> parse_candidates(const std::string& list);

// A candidate applied to a base case: the case it runs (settings applied), its fitted
// parameter with the prior range for this case, the parameter's base value (the base
// model's) and whether that value lies on the prior's boundary (k_c = 0 and
// diameter_spread = 0 do, so a likelihood-ratio test there needs the half chi^2 mixture).
struct CandidateModel {
  const Candidate* candidate = nullptr;
  shear::CaseParameters base;
  FittedParameter parameter;
  double base_value = 0;
  bool base_on_boundary = false;
  std::string prior_note;  // where the prior was cut to what the base case allows; else empty
};

// Throws InputError naming the candidate when it cannot extend this base (e.g. capillary
// cohesion on a base that already runs SJKR cohesion; a base value outside the prior).
CandidateModel candidate_model(const Candidate& candidate, const shear::CaseParameters& base);

}  // namespace cofsweep::calibrate
