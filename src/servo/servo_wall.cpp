#include "servo/servo_wall.h"

#include <algorithm>
#include <cstddef>
#include <cmath>
#include <stdexcept>

namespace cofsweep::servo {

namespace {

PidSettings make_settings(const ServoSettings& s) {
  if (!(s.target_force_n != 0.0)) throw std::invalid_argument("servo wall target force must not be zero");
  if (!(s.max_speed_m_s > 0.0)) throw std::invalid_argument("servo wall speed limit must be positive");
  if (s.mode == ServoMode::Adaptive && !(s.loop_gain > 0.0 && s.loop_gain < 1.0)) {
    throw std::invalid_argument("servo wall loop gain must lie in (0, 1)");
  }
  PidSettings p;
  p.kp = s.mode == ServoMode::Liggghts ? s.kp : 1.0;
  p.ki = s.ki_per_s;
  p.kd = s.kd_s;
  // Adaptive: replaced before every update.
  p.scale = s.max_speed_m_s / std::abs(s.target_force_n);
  p.output_limit = s.max_speed_m_s;
  p.anti_windup = s.anti_windup;
  return p;
}

}  // namespace

void StepChangeMonitor::add(double force_n) {
  if (has_previous_) {
    const double change = force_n - previous_force_n_;
    const bool flips = std::abs(change) > threshold_n_ && std::abs(last_change_n_) > threshold_n_ &&
                       (change > 0) != (last_change_n_ > 0);
    alternating_steps_ = flips ? alternating_steps_ + 1 : 0;
    max_change_n_ = std::max(max_change_n_, std::abs(change));
    last_change_n_ = change;
  }
  previous_force_n_ = force_n;
  has_previous_ = true;
}

void StepChangeMonitor::byte_layout(dem::LayoutFingerprint& f) {
  f.type<StepChangeMonitor>()
      .member(offsetof(StepChangeMonitor, threshold_n_), sizeof(threshold_n_))
      .member(offsetof(StepChangeMonitor, previous_force_n_), sizeof(previous_force_n_))
      .member(offsetof(StepChangeMonitor, last_change_n_), sizeof(last_change_n_))
      .member(offsetof(StepChangeMonitor, max_change_n_), sizeof(max_change_n_))
      .member(offsetof(StepChangeMonitor, has_previous_), sizeof(has_previous_))
      .member(offsetof(StepChangeMonitor, alternating_steps_), sizeof(alternating_steps_));
}

void ServoWall::byte_layout(dem::LayoutFingerprint& f) {
  f.type<ServoSettings>()
      .member(offsetof(ServoSettings, mode), sizeof(ServoSettings::mode))
      .member(offsetof(ServoSettings, target_force_n), sizeof(ServoSettings::target_force_n))
      .member(offsetof(ServoSettings, max_speed_m_s), sizeof(ServoSettings::max_speed_m_s))
      .member(offsetof(ServoSettings, loop_gain), sizeof(ServoSettings::loop_gain))
      .member(offsetof(ServoSettings, kp), sizeof(ServoSettings::kp))
      .member(offsetof(ServoSettings, ki_per_s), sizeof(ServoSettings::ki_per_s))
      .member(offsetof(ServoSettings, kd_s), sizeof(ServoSettings::kd_s))
      .member(offsetof(ServoSettings, anti_windup), sizeof(ServoSettings::anti_windup))
      .member(offsetof(ServoSettings, alternation_fraction), sizeof(ServoSettings::alternation_fraction))
      .member(offsetof(ServoSettings, limit_cycle_steps), sizeof(ServoSettings::limit_cycle_steps));
  PidController::byte_layout(f);
  StepChangeMonitor::byte_layout(f);
  f.type<dem::Vec3>();
  f.type<ServoWall>()
      .member(offsetof(ServoWall, mesh_index_), sizeof(mesh_index_))
      .member(offsetof(ServoWall, axis_), sizeof(axis_))
      .member(offsetof(ServoWall, settings_), sizeof(settings_))
      .member(offsetof(ServoWall, controller_), sizeof(controller_))
      .member(offsetof(ServoWall, steps_), sizeof(steps_))
      .member(offsetof(ServoWall, gain_sum_), sizeof(gain_sum_))
      .member(offsetof(ServoWall, gain_steps_), sizeof(gain_steps_));
}

double adaptive_scale_m_s_n(double loop_gain, double step_response_n_s_m, double max_speed_m_s, double target_force_n) {
  const double max_scale = max_speed_m_s / (1e-3 * std::abs(target_force_n));
  return step_response_n_s_m * max_scale > loop_gain ? loop_gain / step_response_n_s_m : max_scale;
}

ServoWall::ServoWall(std::size_t mesh_index, const dem::Vec3& axis, const ServoSettings& settings)
    : mesh_index_(mesh_index),
      axis_(dem::normalized(axis)),
      settings_(settings),
      controller_(make_settings(settings)),
      steps_(settings.alternation_fraction * std::abs(settings.target_force_n)) {}

double ServoWall::process_value(const dem::World& world) const {
  return -dot(world.mesh(mesh_index_).force_n, axis_);
}

double ServoWall::step_response_n_s_m(const dem::World& world, double dt_s) const {
  const dem::TriangleMesh& mesh = world.mesh(mesh_index_);
  return dt_s * mesh.contact_stiffness_n_m.along(axis_) + 2.0 * mesh.contact_damping_n_s_m.along(axis_);
}

double ServoWall::loop_gain(const dem::World& world, double dt_s) const {
  return gain_of(step_response_n_s_m(world, dt_s));
}

double ServoWall::gain_of(double step_response_n_s_m) const {
  const PidSettings& p = controller_.settings();
  return std::abs(p.scale * p.kp) * step_response_n_s_m;
}

void ServoWall::update(dem::World& world, double dt_s) {
  const double force = process_value(world);
  steps_.add(force);
  const double response = step_response_n_s_m(world, dt_s);  // once per step, for the scale and the gain
  if (settings_.mode == ServoMode::Adaptive) {
    controller_.set_scale(
        adaptive_scale_m_s_n(settings_.loop_gain, response, settings_.max_speed_m_s, settings_.target_force_n));
  }
  gain_sum_ += gain_of(response);
  gain_steps_ += 1;
  const double speed = controller_.update(settings_.target_force_n, force, dt_s);
  world.mesh(mesh_index_).velocity = axis_ * speed;
}

void ServoWall::stop(dem::World& world) { world.mesh(mesh_index_).velocity = {}; }

void ServoWall::set_target_force(double target_force_n) {
  ServoSettings s = settings_;
  s.target_force_n = target_force_n;
  const PidSettings p = make_settings(s);  // checks the new target
  settings_ = s;
  if (s.mode == ServoMode::Liggghts) controller_.set_scale(p.scale);
  steps_.set_threshold(s.alternation_fraction * std::abs(target_force_n));
}

}  // namespace cofsweep::servo
