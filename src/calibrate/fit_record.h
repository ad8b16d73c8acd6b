// The result of a calibration as it is stored: one typed record, written as a group of the
// archive (`/fit`; a diagnosis stores one per fitted model under `/diagnosis`) and read
// back by `plot` and by the diagnosis. The group's layout (docs/formats.md, "The /fit
// group") is the record's fields by name; this file is its one writer and reader.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "fit/calibration.h"
#include "store/archive.h"

namespace cofsweep::calibrate {

class FitSource;

struct FitRecord {
  struct Parameter {
    std::string name, unit;
    double estimate = 0, ci_low = 0, ci_high = 0;
    // The two intervals the reported one is the hull of (docs/fit.md section 1).
    double credible_low = 0, credible_high = 0, likelihood_low = 0, likelihood_high = 0;
    bool identifiable = false;
    std::vector<double> posterior_theta, posterior_probability;  // the marginal on its grid
  };
  // The surrogate of every feature along the one fitted parameter: mean and sd, one row of
  // K features per theta.
  struct Surrogate {
    std::string unit;
    std::vector<double> theta, mean, sd;
  };

  double confidence = 0.9;
  std::size_t n_simulations = 0, n_points = 0;
  double seed_scatter_dof = 0;
  std::string objective, stop_reason, text;
  std::vector<std::string> feature_names;
  std::vector<double> measured_features, measured_variance, seed_scatter_sd;
  // The normal stress of each feature (a level's sigma_pre, a point's sigma_S) and, with the
  // curve objective, each feature's bin centre; empty where they do not apply.
  std::vector<double> feature_normal_stress_pa, feature_displacement_m;
  std::vector<double> best_fit_mean, best_fit_sd;  // the surrogate at the estimate
  std::vector<double> simulated;                   // rows of (theta..., features...)
  std::size_t simulated_columns = 0;
  std::vector<Parameter> parameters;  // empty when the fit has no result
  std::optional<Surrogate> surrogate;

  [[nodiscard]] std::size_t features() const { return measured_features.size(); }
};

// What a finished (or interrupted) fit stores: its source's features and levels, the
// calibration's result, the notes on what was taken from elsewhere than the files.
FitRecord make_fit_record(const FitSource& source, const fit::Result& result, const std::vector<std::string>& notes);

store::ResultGroup to_result_group(const FitRecord& record, const std::string& name = "fit");
// Throws std::runtime_error naming what is missing or inconsistent.
FitRecord from_result_group(const store::ResultGroup& group);
// The record in the archive's group `name`, or nothing when there is none.
std::optional<FitRecord> read_fit_record(const std::string& archive_path, const std::string& name = "fit");

}  // namespace cofsweep::calibrate
