// A servo wall: a mesh whose velocity along an axis is set by a PID controller so that
// the force the particles exert on it (against the axis) follows a set point, e.g. the
// shear cell's lid held at sigma_pre * A. The controller's law and why it is stable at
// any stress and stiffness: docs/servo.md.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dem/world.h"
#include "servo/pid.h"

namespace cofsweep::servo {

enum class ServoMode {
  // Gain = loop_gain / G, G the change of the wall force within one step per unit of
  // wall speed (from the stiffness and damping of the wall's contacts): the force error
  // shrinks by about (1 - loop_gain) per step, whatever the stress and the stiffness.
  Adaptive,
  // Gain = kp v_max / |F_set| (dimensionless gains, LIGGGHTS 3.8's servo wall): a
  // period-2 limit cycle once kp v_max G / |F_set| exceeds 2 (low stress, stiff grains).
  Liggghts,
};

struct ServoSettings {
  ServoMode mode = ServoMode::Adaptive;
  double target_force_n = 0;
  double max_speed_m_s = 0;  // output limit
  double loop_gain = 0.5;    // Adaptive: fraction of the force error removed per step, in (0, 1)
  double kp = 5.0;           // Liggghts: dimensionless proportional gain (Adaptive: 1)
  double ki_per_s = 0;
  double kd_s = 0;
  AntiWindup anti_windup = AntiWindup::ConditionalIntegration;
  // A step-to-step change of the wall force larger than this fraction of |F_set|, with
  // the sign opposite to the previous one, counts as one step of a period-2 oscillation.
  double alternation_fraction = 0.05;
  std::uint64_t limit_cycle_steps = 20;  // that many in a row are a limit cycle
};

// Step-to-step changes of a force: the largest since the last reset, and how many steps
// in a row the change exceeded a threshold with alternating sign.
class StepChangeMonitor {
 public:
  explicit StepChangeMonitor(double threshold_n) : threshold_n_(threshold_n) {}
  void add(double force_n);
  void reset_maximum() { max_change_n_ = 0; }
  void set_threshold(double threshold_n) { threshold_n_ = threshold_n; }
  [[nodiscard]] double max_change_n() const { return max_change_n_; }
  [[nodiscard]] double last_change_n() const { return last_change_n_; }
  [[nodiscard]] std::uint64_t alternating_steps() const { return alternating_steps_; }
  static void byte_layout(dem::LayoutFingerprint& f);  // as PidController's

 private:
  double threshold_n_;
  double previous_force_n_ = 0;
  double last_change_n_ = 0;
  double max_change_n_ = 0;
  bool has_previous_ = false;
  std::uint64_t alternating_steps_ = 0;
};

class ServoWall {
 public:
  // `axis`: direction the wall moves when it must push harder (the lid: -z).
  ServoWall(std::size_t mesh_index, const dem::Vec3& axis, const ServoSettings& settings);

  // Force of the particles on the wall against the axis (> 0 when they resist the push).
  [[nodiscard]] double process_value(const dem::World& world) const;
  // G = dt k + 2 gamma (N s/m): by how much the wall force alternates per unit of an
  // alternating wall speed, from the stiffness k and damping gamma of the wall's
  // contacts along the axis in the last force evaluation.
  [[nodiscard]] double step_response_n_s_m(const dem::World& world, double dt_s) const;
  // The loop gain g G of the proportional term (g = scale kp, m/s per N) on the step
  // response of the last force evaluation: the one-step model's stability number,
  // stable below 2, a period-2 limit cycle above (docs/servo.md). The adaptive mode
  // holds it at loop_gain while the wall has contacts.
  [[nodiscard]] double loop_gain(const dem::World& world, double dt_s) const;
  // Its mean over the updates since reset_loop_gain() (0 before the first).
  [[nodiscard]] double mean_loop_gain() const { return gain_steps_ > 0 ? gain_sum_ / gain_steps_ : 0.0; }
  void reset_loop_gain() {
    gain_sum_ = 0;
    gain_steps_ = 0;
  }
  // Reads the wall load of the last force evaluation and sets the wall velocity.
  void update(dem::World& world, double dt_s);
  void stop(dem::World& world);
  // A new set point (e.g. the lower normal stress of a shear-to-failure step).
  void set_target_force(double target_force_n);

  [[nodiscard]] double target_force_n() const { return settings_.target_force_n; }
  [[nodiscard]] const PidController& controller() const { return controller_; }
  [[nodiscard]] const StepChangeMonitor& steps() const { return steps_; }
  StepChangeMonitor& steps() { return steps_; }
  [[nodiscard]] bool in_limit_cycle() const { return steps_.alternating_steps() >= settings_.limit_cycle_steps; }
  // The fingerprint of the servo's byte layout, with its members' (a checkpoint stores
  // it as raw bytes: dem::LayoutFingerprint).
  static void byte_layout(dem::LayoutFingerprint& f);

 private:
  [[nodiscard]] double gain_of(double step_response_n_s_m) const;  // the loop gain at that G

  std::size_t mesh_index_;
  dem::Vec3 axis_;
  ServoSettings settings_;
  PidController controller_;
  StepChangeMonitor steps_;
  double gain_sum_ = 0;
  double gain_steps_ = 0;
};

// The adaptive mode's scale (m/s per N) for a step response G (N s/m): loop_gain / G,
// and at most max_speed / (1e-3 |target|) (an error of 0.1 % of the set point saturates)
// while the wall has no or barely any contact.
double adaptive_scale_m_s_n(double loop_gain, double step_response_n_s_m, double max_speed_m_s, double target_force_n);

}  // namespace cofsweep::servo
