// The fit as a case source for the MPI master: the calibration (src/fit) proposes
// parameter points, each point becomes one DEM case per measured level (run at that
// level's normal stresses), the cases' results are reduced to the features the
// measurement is compared with, and the calibration is told them (docs/fit.md).
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "calibrate/objective.h"
#include "config/schema.h"
#include "ensemble/case_source.h"
#include "fit/calibration.h"
#include "observe/calibration_targets.h"
#include "shear/case_parameters.h"

namespace cofsweep::store {
class ArchiveReader;
}

namespace cofsweep::calibrate {

class FitSource : public ensemble::CaseSource {
 public:
  // `model`: the name of the candidate model these cases belong to (their `case.label`),
  // so that several models' fits share one archive; empty for a plain fit.
  FitSource(shear::CaseParameters base, std::vector<FittedParameter> parameters,
            std::vector<observe::LevelTarget> levels, FitObjective objective, const fit::Options& options,
            std::string model = "", BedFeatures bed = {});

  std::vector<config::SweepCase> more_cases(std::size_t first_index, std::size_t idle_workers) override;
  void on_done(const config::SweepCase& c, const shear::CaseResult& result) override;
  void on_failed(const config::SweepCase& c, const std::string& message) override;
  [[nodiscard]] bool finished() const override;

  // A resumed fit: the done cases of the archive told again (their parameter point from the
  // row's columns, their level from sigma_pre, their point from the seed), those of this
  // model only (the rows whose label is the model; with no model, the unlabelled rows).
  void replay(const store::ArchiveReader& archive);

  // A simulation run elsewhere whose parameter point lies in this model (a nested model's
  // simulations: the base fit's at the extension's base value), told as extra data. Its
  // features are in this source's order; it is not one of this source's cases.
  void add_point(const std::vector<double>& theta, const std::vector<double>& features);

  // The cases of point number `point` (seed: the base's + point) at theta, a point chosen
  // outside the calibration (a diagnosis' screening step), told to the calibration as extra
  // data once all its levels are done. Only its levels not yet done are made (a point half
  // done before a resume keeps its theta); points before it never made stay abandoned.
  std::vector<config::SweepCase> cases_at(std::size_t point, const std::vector<double>& theta,
                                          std::size_t first_index);
  // The features of a point once all its levels are done; empty before, or if it failed.
  [[nodiscard]] std::vector<double> point_features(std::size_t point) const;
  [[nodiscard]] std::vector<double> point_theta(std::size_t point) const;

  [[nodiscard]] const fit::Calibration& calibration() const { return calibration_; }
  [[nodiscard]] const fit::Measured& measured() const { return measured_; }
  [[nodiscard]] const std::vector<FittedParameter>& parameters() const { return parameters_; }
  [[nodiscard]] const std::vector<observe::LevelTarget>& levels() const { return levels_; }
  [[nodiscard]] FitObjective objective() const { return objective_; }
  [[nodiscard]] const std::string& model() const { return model_; }
  [[nodiscard]] const BedFeatures& bed_features() const { return bed_; }
  // The names of the features, in the calibration's order ("level 1 preshear", ...).
  [[nodiscard]] const std::vector<std::string>& feature_names() const { return feature_names_; }
  // The simulated features of each told point (for plots).
  struct Told {
    std::vector<double> theta;
    std::vector<double> features;
  };
  [[nodiscard]] const std::vector<Told>& told() const { return told_; }

 private:
  struct Point {
    std::vector<double> theta;
    std::vector<std::vector<double>> level_features;  // per level, empty until its case is done
    std::size_t missing = 0;
    bool abandoned = false;
    bool extra = false;  // not proposed by the calibration (cases_at, or rebuilt by replay)
  };
  // The simulated features of a level's case: its steady ratio, its shear series (the
  // displacement and the forces: peak and curve) and its yield points' ratios.
  struct CaseOutcome {
    double steady_ratio = 0;
    std::span<const double> displacement_m, shear_force_n, normal_force_n;
    std::vector<double> failure_ratios;
    double dilation_m = 0, bulk_density_kg_m3 = 0;
  };
  // The bulk density of a case's bed after consolidation: its particles' mass over the
  // cell's cross-section times the lid's last height in the consolidation.
  [[nodiscard]] double bulk_density(std::span<const double> consolidation_lid_m, std::span<const double> radii,
                                    std::uint64_t n_particles) const;
  [[nodiscard]] std::vector<double> level_features(std::size_t level, const CaseOutcome& outcome) const;
  void level_done(std::size_t point, std::size_t level, std::vector<double> features);
  std::vector<config::SweepCase> point_cases(std::size_t point, std::size_t first_index);
  [[nodiscard]] shear::CaseParameters case_parameters(const std::vector<double>& theta, std::size_t level,
                                                      std::uint64_t seed) const;

  shear::CaseParameters base_;
  std::vector<FittedParameter> parameters_;
  std::vector<observe::LevelTarget> levels_;
  FitObjective objective_;
  std::string model_;
  BedFeatures bed_;
  std::vector<std::string> feature_names_;  // before measured_, which the constructor builds with it
  fit::Measured measured_;
  fit::Calibration calibration_;
  std::vector<Point> points_;
  std::map<std::size_t, std::pair<std::size_t, std::size_t>> case_point_;  // case index -> (point, level)
  std::vector<Told> told_;
};

}  // namespace cofsweep::calibrate
