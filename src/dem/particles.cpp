#include "dem/particles.h"

#include <algorithm>
#include <numbers>
#include <type_traits>

namespace cofsweep::dem {

namespace {

template <class T>
void apply_order(std::vector<T>& v, const std::vector<std::uint32_t>& order, std::vector<T>& scratch) {
  scratch.resize(v.size());
  for (std::size_t k = 0; k < order.size(); ++k) scratch[k] = v[order[k]];
  v.swap(scratch);
}

template <class T>
void erase_flagged(std::vector<T>& v, const std::vector<char>& flagged) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!flagged[i]) v[out++] = v[i];
  }
  v.resize(out);
}

template <class F>
void for_each_array(Particles& p, F&& f) {
  for (auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz,
                  &p.tx, &p.ty, &p.tz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia}) {
    f(*a);
  }
  f(p.tag);
}

}  // namespace

void Particles::add(const Vec3& position, double radius_m, double density_kg_m3) {
  const double m = density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
  x.push_back(position.x);
  y.push_back(position.y);
  z.push_back(position.z);
  for (auto* a : {&vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz}) a->push_back(0.0);
  radius.push_back(radius_m);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / (0.4 * m * radius_m * radius_m));
  tag.push_back(static_cast<std::uint32_t>(tag.size()));
}

void Particles::save(StateWriter& out) const {
  out.put_tag("PART");
  for_each_array(const_cast<Particles&>(*this), [&](const auto& a) { out.put(a); });
}

void Particles::load(StateReader& in) {
  in.expect_tag("PART");
  for_each_array(*this, [&](auto& a) { in.get(a); });
}

void Particles::clear() {
  for_each_array(*this, [](auto& a) { a.clear(); });
}

void Particles::permute(const std::vector<std::uint32_t>& order) {
  for_each_array(*this, [&](auto& a) {
    std::remove_reference_t<decltype(a)> scratch;
    apply_order(a, order, scratch);
  });
}

std::size_t Particles::remove_if_flagged(const std::vector<char>& flagged) {
  const std::size_t before = size();
  for_each_array(*this, [&](auto& a) { erase_flagged(a, flagged); });
  return before - size();
}

double Particles::kinetic_energy_j() const {
  double e = 0.0;
  for (std::size_t i = 0; i < size(); ++i) {
    const double v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
    const double w2 = wx[i] * wx[i] + wy[i] * wy[i] + wz[i] * wz[i];
    e += 0.5 * mass[i] * v2 + 0.5 * w2 / inv_inertia[i];
  }
  return e;
}

double Particles::max_radius() const {
  return radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end());
}

double Particles::min_radius() const {
  return radius.empty() ? 0.0 : *std::min_element(radius.begin(), radius.end());
}

}  // namespace cofsweep::dem
