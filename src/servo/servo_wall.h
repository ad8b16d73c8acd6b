// A servo wall: a mesh whose velocity along an axis is set by a PID controller so that
// the force the particles exert on it (against the axis) follows a set point, e.g. the
// shear cell's lid held at sigma_pre * A.
#pragma once

#include <cstddef>

#include "dem/world.h"
#include "servo/pid.h"

namespace cofsweep::servo {

class ServoWall {
 public:
  // `axis`: direction the wall moves when it must push harder (the lid: -z).
  // `max_speed_m_s` is the output limit; `gains` are dimensionless (scaled by
  // max_speed / |target force|).
  ServoWall(std::size_t mesh_index, const dem::Vec3& axis, double target_force_n, double max_speed_m_s,
            double kp, double ki_per_s, double kd_s, AntiWindup anti_windup = AntiWindup::ConditionalIntegration);

  // Force of the particles on the wall against the axis (> 0 when they resist the push).
  [[nodiscard]] double process_value(const dem::World& world) const;
  // Reads the wall load of the last force evaluation and sets the wall velocity.
  void update(dem::World& world, double dt_s);
  void stop(dem::World& world);

  [[nodiscard]] double target_force_n() const { return target_force_n_; }
  [[nodiscard]] const PidController& controller() const { return controller_; }

 private:
  std::size_t mesh_index_;
  dem::Vec3 axis_;
  double target_force_n_;
  double max_speed_m_s_;
  PidController controller_;
};

}  // namespace cofsweep::servo
