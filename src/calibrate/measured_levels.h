// The measured levels a fit or a diagnosis is compared with: every test of the measured
// files (or those chosen by name), reduced to its calibration targets and checked against
// the objective and the base case.
#pragma once

#include <string>
#include <vector>

#include "calibrate/objective.h"
#include "observe/calibration_targets.h"
#include "shear/case_parameters.h"

namespace cofsweep::calibrate {

struct LevelSelection {
  std::vector<std::string> files;  // cofsweep-measured CSVs
  std::vector<std::string> tests;  // --test: test names or level ids; empty: all
  double measurement_sd = 0;       // --measurement-sd: relative sd of one reading (0: from the file)
};

// A level id "<Test>/level k" (several tests in one export) belongs to the test "<Test>";
// a name also selects a level by its own id.
bool level_chosen(const std::string& id, const std::vector<std::string>& names);

// The measured levels of every file, checked against the base case and the objective
// (InputError naming the file and the test otherwise). With several files a level's test
// name is prefixed with its file's name. `notes` gets what was taken from elsewhere than
// the files (the config's particle diameter where a file has none, the noise model of a
// report's preshear point) and which tests were fitted.
std::vector<observe::LevelTarget> measured_levels(const LevelSelection& selection, const shear::CaseParameters& base,
                                                  FitObjective objective, std::vector<std::string>& notes);

}  // namespace cofsweep::calibrate
