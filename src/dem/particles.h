// Particle storage: structure of arrays, one std::vector per component, so that the
// integrator loops are contiguous and vectorise, and so that a reorder (spatial sort)
// is one permutation applied to every array.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dem/state_io.h"
#include "dem/vec3.h"

namespace cofsweep::dem {

struct Particles {
  std::vector<double> x, y, z;     // position, m
  std::vector<double> vx, vy, vz;  // velocity, m/s
  std::vector<double> wx, wy, wz;  // angular velocity, rad/s
  std::vector<double> fx, fy, fz;  // force, N
  std::vector<double> tx, ty, tz;  // torque, N m
  std::vector<double> radius;      // m
  std::vector<double> mass;        // kg
  std::vector<double> inv_mass;    // 1/kg
  std::vector<double> inv_inertia; // 1/(kg m^2), solid sphere I = 0.4 m R^2
  std::vector<std::uint32_t> tag;  // stable identity, survives reordering

  [[nodiscard]] std::size_t size() const { return x.size(); }

  void add(const Vec3& position, double radius_m, double density_kg_m3);
  void clear();

  [[nodiscard]] Vec3 position(std::size_t i) const { return {x[i], y[i], z[i]}; }
  [[nodiscard]] Vec3 velocity(std::size_t i) const { return {vx[i], vy[i], vz[i]}; }
  [[nodiscard]] Vec3 angular_velocity(std::size_t i) const { return {wx[i], wy[i], wz[i]}; }
  [[nodiscard]] Vec3 force(std::size_t i) const { return {fx[i], fy[i], fz[i]}; }
  [[nodiscard]] Vec3 torque(std::size_t i) const { return {tx[i], ty[i], tz[i]}; }
  void set_position(std::size_t i, const Vec3& p) { x[i] = p.x, y[i] = p.y, z[i] = p.z; }
  void set_velocity(std::size_t i, const Vec3& v) { vx[i] = v.x, vy[i] = v.y, vz[i] = v.z; }
  void set_angular_velocity(std::size_t i, const Vec3& w) { wx[i] = w.x, wy[i] = w.y, wz[i] = w.z; }

  // Reorders every per-particle array so that new index k holds old index order[k].
  void permute(const std::vector<std::uint32_t>& order);

  // Removes the particles whose flag is set (keeps the order of the others).
  // Returns the number removed.
  std::size_t remove_if_flagged(const std::vector<char>& flagged);

  [[nodiscard]] double kinetic_energy_j() const;  // translational + rotational
  // Every array, for checkpoints (StateWriter / StateReader).
  void save(StateWriter& out) const;
  void load(StateReader& in);
  [[nodiscard]] double max_radius() const;
  [[nodiscard]] double min_radius() const;
};

}  // namespace cofsweep::dem
