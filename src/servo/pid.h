// PID controller of the servo wall (docs/physics.md section 4, docs/servo.md).
//
//   e = setpoint - measurement
//   I += e dt                       (only while it does not drive the output further into saturation)
//   D = -(measurement - previous)/dt   (derivative on measurement: no kick when the set point changes)
//   u = scale (kp e + ki I + kd D), limited to |u| <= output_limit
//
// With scale = v_max / |f_SP| the gains are dimensionless, as in LIGGGHTS' servo wall;
// the servo wall's adaptive mode sets the scale every step instead (docs/servo.md).
// Anti-windup works on signed quantities, so it is right for either sign of the set
// point and of the error (LIGGGHTS' back-calculation is only right for one sign).
#pragma once

#include "dem/state_io.h"

namespace cofsweep::servo {

enum class AntiWindup {
  ConditionalIntegration,  // freeze I while saturated in the direction of the error
  BackCalculation,         // while saturated, set I so that the unlimited output equals the limit
};

struct PidSettings {
  double kp = 0;
  double ki = 0;  // 1/s
  double kd = 0;  // s
  double scale = 1;         // output units per measurement unit
  double output_limit = 1;  // |u| <= output_limit
  AntiWindup anti_windup = AntiWindup::ConditionalIntegration;
};

class PidController {
 public:
  explicit PidController(const PidSettings& settings) : settings_(settings) {}

  // New output for a measurement taken dt after the previous one.
  double update(double setpoint, double measurement, double dt);
  void reset();
  // A new scale for the next updates (the integral is kept: it is in measurement units).
  void set_scale(double scale) { settings_.scale = scale; }

  [[nodiscard]] double integral() const { return integral_; }
  [[nodiscard]] double output() const { return output_; }
  [[nodiscard]] bool saturated() const { return saturated_; }
  [[nodiscard]] const PidSettings& settings() const { return settings_; }

 // Mixes the byte layout of the controller (and of its settings) into `f`: a checkpoint
  // stores it as raw bytes (dem::LayoutFingerprint).
  static void byte_layout(dem::LayoutFingerprint& f);

 private:
  PidSettings settings_;
  double integral_ = 0;
  double previous_measurement_ = 0;
  bool has_previous_ = false;
  double output_ = 0;
  bool saturated_ = false;
};

}  // namespace cofsweep::servo
