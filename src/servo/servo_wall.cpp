#include "servo/servo_wall.h"

#include <cmath>
#include <stdexcept>

namespace cofsweep::servo {

namespace {

PidSettings make_settings(double target_force_n, double max_speed_m_s, double kp, double ki, double kd,
                          AntiWindup anti_windup) {
  if (!(target_force_n != 0.0)) throw std::invalid_argument("servo wall target force must not be zero");
  PidSettings s;
  s.kp = kp;
  s.ki = ki;
  s.kd = kd;
  s.scale = max_speed_m_s / std::abs(target_force_n);
  s.output_limit = max_speed_m_s;
  s.anti_windup = anti_windup;
  return s;
}

}  // namespace

ServoWall::ServoWall(std::size_t mesh_index, const dem::Vec3& axis, double target_force_n, double max_speed_m_s,
                     double kp, double ki_per_s, double kd_s, AntiWindup anti_windup)
    : mesh_index_(mesh_index),
      axis_(dem::normalized(axis)),
      target_force_n_(target_force_n),
      max_speed_m_s_(max_speed_m_s),
      controller_(make_settings(target_force_n, max_speed_m_s, kp, ki_per_s, kd_s, anti_windup)) {}

double ServoWall::process_value(const dem::World& world) const {
  return -dot(world.mesh(mesh_index_).force_n, axis_);
}

void ServoWall::update(dem::World& world, double dt_s) {
  const double speed = controller_.update(target_force_n_, process_value(world), dt_s);
  world.mesh(mesh_index_).velocity = axis_ * speed;
}

void ServoWall::stop(dem::World& world) { world.mesh(mesh_index_).velocity = {}; }

}  // namespace cofsweep::servo
