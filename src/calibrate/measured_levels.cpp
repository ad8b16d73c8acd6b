#include "calibrate/measured_levels.h"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "common/input_error.h"
#include "config/schema.h"
#include "measured/measured_csv.h"

namespace cofsweep::calibrate {

namespace {

// 'a', 'b', 'c'
std::string quoted_list(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "'" : ", '") + name + "'";
  return out;
}

}  // namespace

bool level_chosen(const std::string& id, const std::vector<std::string>& names) {
  if (names.empty()) return true;
  const std::size_t slash = id.rfind("/level ");
  for (const std::string& name : names) {
    if (name == id || (slash != std::string::npos && id.compare(0, slash, name) == 0 && slash == name.size()))
      return true;
  }
  return false;
}

std::vector<observe::LevelTarget> measured_levels(const LevelSelection& o, const shear::CaseParameters& base,
                                                  FitObjective objective, std::vector<std::string>& notes) {
  std::vector<observe::LevelTarget> levels;
  std::vector<std::string> all_tests, used_tests;
  std::vector<bool> name_matched(o.tests.size(), false);
  for (const std::string& path : o.files) {
    const measured::MeasuredData data = measured::read_measured_csv(path);
    if (!data.has_particle_diameter()) {
      notes.push_back(path + " has no particle_diameter_m: the config's particles.diameter_m = " +
                      config::format_value(base.particle_diameter_m) + " m is taken");
    } else if (std::abs(data.particle_diameter_m - base.particle_diameter_m) > 0.01 * base.particle_diameter_m) {
      throw InputError(path, 0,
                       "particle_diameter_m " + config::format_value(data.particle_diameter_m) +
                           " m does not match the config's particles.diameter_m = " +
                           config::format_value(base.particle_diameter_m) + " m");
    }
    std::vector<observe::LevelTarget> file_levels;
    try {
      file_levels = observe::calibration_targets(data);
    } catch (const std::invalid_argument& e) {
      throw InputError(path, 0, e.what());
    }
    for (auto& level : file_levels) {
      all_tests.push_back(level.test);
      if (!level_chosen(level.test, o.tests)) continue;
      for (std::size_t n = 0; n < o.tests.size(); ++n)
        name_matched[n] = name_matched[n] || level_chosen(level.test, {o.tests[n]});
      used_tests.push_back(level.test);
      if (objective == FitObjective::YieldLocus && level.failure_ratio.empty()) {
        throw InputError(path, 0,
                         "test " + level.test +
                             " has no shear-to-failure points: the yield-locus objective needs them "
                             "(or use --objective steady)");
      }
      if (objective == FitObjective::Curve) {
        if (level.curve_ratio.empty()) {
          throw InputError(path, 0,
                           "test " + level.test +
                               " has no displacement column: the curve objective compares tau/sigma along the "
                               "displacement (use --objective steady or peak)");
        }
        for (std::size_t k = 0; k < level.curve_ratio.size(); ++k) {
          if (!(level.curve_ratio_variance[k] > 0)) {
            throw InputError(path, 0,
                             "test " + level.test + ": bin " + std::to_string(k + 1) + " of " +
                                 std::to_string(observe::kCurveBins) +
                                 " of its first preshear interval's displacement holds no sample, or the "
                                 "interval has no measurable noise (3 samples or more)");
          }
        }
      }
      if (objective == FitObjective::Peak && !(level.preshear_peak_variance > 0)) {
        throw InputError(path, 0, "test " + level.test + " has too few preshear samples for a peak (3 or more)");
      }
      if (o.measurement_sd > 0) observe::set_single_reading_sd(level, o.measurement_sd);
      if (!(level.preshear_ratio_variance > 0)) {
        throw InputError(path, 0,
                         "test " + level.test +
                             (level.preshear_single_reading
                                  ? " has one preshear reading (an analysis report) and fewer than three yield points "
                                    "to estimate its measurement noise from: give --measurement-sd"
                                  : " has too few preshear samples to estimate its measurement noise (10 or more), "
                                    "or give --measurement-sd"));
      }
      if (level.preshear_single_reading) {
        notes.push_back("test " + level.test + ": measurement noise of its preshear point from " +
                        level.preshear_noise);
      }
      if (o.files.size() > 1) level.test = std::filesystem::path(path).filename().string() + ":" + level.test;
      levels.push_back(std::move(level));
    }
  }
  for (std::size_t n = 0; n < o.tests.size(); ++n) {
    if (name_matched[n]) continue;
    throw InputError(
        "--test", 0,
        "'" + o.tests[n] + "' names no test of the measured data (its tests: " + quoted_list(all_tests) + ")");
  }
  if (levels.empty()) throw InputError(o.files.front(), 0, "no measured test to fit");
  notes.push_back("fitted to " + std::to_string(used_tests.size()) + " of " + std::to_string(all_tests.size()) +
                  " measured tests: " + quoted_list(used_tests) +
                  (o.tests.empty() ? " (all; --test chooses)" : " (chosen by --test)"));
  return levels;
}

}  // namespace cofsweep::calibrate
