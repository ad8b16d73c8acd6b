#include "servo/pid.h"

#include <cstddef>

#include <algorithm>
#include <cmath>

namespace cofsweep::servo {

void PidController::byte_layout(dem::LayoutFingerprint& f) {
  f.type<PidSettings>()
      .member(offsetof(PidSettings, kp), sizeof(PidSettings::kp))
      .member(offsetof(PidSettings, ki), sizeof(PidSettings::ki))
      .member(offsetof(PidSettings, kd), sizeof(PidSettings::kd))
      .member(offsetof(PidSettings, scale), sizeof(PidSettings::scale))
      .member(offsetof(PidSettings, output_limit), sizeof(PidSettings::output_limit))
      .member(offsetof(PidSettings, anti_windup), sizeof(PidSettings::anti_windup));
  f.type<PidController>()
      .member(offsetof(PidController, settings_), sizeof(settings_))
      .member(offsetof(PidController, integral_), sizeof(integral_))
      .member(offsetof(PidController, previous_measurement_), sizeof(previous_measurement_))
      .member(offsetof(PidController, has_previous_), sizeof(has_previous_))
      .member(offsetof(PidController, output_), sizeof(output_))
      .member(offsetof(PidController, saturated_), sizeof(saturated_));
}

double PidController::update(double setpoint, double measurement, double dt) {
  const PidSettings& s = settings_;
  const double error = setpoint - measurement;
  const double derivative = has_previous_ && dt > 0 ? -(measurement - previous_measurement_) / dt : 0.0;
  previous_measurement_ = measurement;
  has_previous_ = true;

  const double trial_integral = integral_ + error * dt;
  const double unlimited = s.scale * (s.kp * error + s.ki * trial_integral + s.kd * derivative);
  const double limited = std::clamp(unlimited, -s.output_limit, s.output_limit);
  saturated_ = limited != unlimited;

  if (!saturated_ || s.ki == 0.0) {
    integral_ = trial_integral;
  } else if (s.anti_windup == AntiWindup::BackCalculation) {
    // Unlimited output equal to the limit: scale (kp e + ki I + kd D) = limited.
    integral_ = (limited / s.scale - s.kp * error - s.kd * derivative) / s.ki;
  } else if ((error > 0) != (unlimited > 0)) {
    // Conditional integration: integrate only if that pulls the output back from the limit.
    integral_ = trial_integral;
  }
  output_ = limited;
  return limited;
}

void PidController::reset() {
  integral_ = 0;
  previous_measurement_ = 0;
  has_previous_ = false;
  output_ = 0;
  saturated_ = false;
}

}  // namespace cofsweep::servo
