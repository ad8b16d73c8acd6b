#include "shear/cell_geometry.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cofsweep::shear {

namespace {

Vec3 on_circle(double r, double angle, double z) { return {r * std::cos(angle), r * std::sin(angle), z}; }

double angle_of(int i, int n) { return 2.0 * std::numbers::pi * i / n; }

void add_wall(TriangleSoup& out, double r, double z0, double z1, int n) {
  for (int i = 0; i < n; ++i) {
    const double a0 = angle_of(i, n), a1 = angle_of(i + 1, n);
    out.push_back({on_circle(r, a0, z0), on_circle(r, a1, z0), on_circle(r, a1, z1)});
    out.push_back({on_circle(r, a0, z0), on_circle(r, a1, z1), on_circle(r, a0, z1)});
  }
}

void add_annulus(TriangleSoup& out, double r_in, double r_out, double z, int n) {
  for (int i = 0; i < n; ++i) {
    const double a0 = angle_of(i, n), a1 = angle_of(i + 1, n);
    out.push_back({on_circle(r_in, a0, z), on_circle(r_in, a1, z), on_circle(r_out, a1, z)});
    out.push_back({on_circle(r_in, a0, z), on_circle(r_out, a1, z), on_circle(r_out, a0, z)});
  }
}

void add_disk(TriangleSoup& out, double r, double z, int n) {
  for (int i = 0; i < n; ++i) {
    out.push_back({Vec3{0.0, 0.0, z}, on_circle(r, angle_of(i, n), z), on_circle(r, angle_of(i + 1, n), z)});
  }
}

}  // namespace

TriangleSoup bottom_ring_triangles(const ShearCellGeometry& g) {
  TriangleSoup t;
  add_wall(t, g.radius_m(), 0.0, g.ring_height_m, g.segments);
  if (g.flange_width_m > 0) add_annulus(t, g.radius_m(), g.radius_m() + g.flange_width_m, g.ring_height_m, g.segments);
  add_disk(t, g.radius_m(), 0.0, g.segments);
  return t;
}

TriangleSoup top_ring_triangles(const ShearCellGeometry& g) {
  TriangleSoup t;
  add_wall(t, g.radius_m(), g.ring_height_m, g.top_ring_top_m, g.segments);
  if (g.flange_width_m > 0) add_annulus(t, g.radius_m(), g.radius_m() + g.flange_width_m, g.ring_height_m, g.segments);
  return t;
}

TriangleSoup lid_triangles(const ShearCellGeometry& g) {
  TriangleSoup t;
  add_disk(t, g.lid_radius_m(), 0.0, g.segments);
  return t;
}

double sheared_area_m2(double radius_m, double displacement_m) {
  const double delta = std::clamp(std::abs(displacement_m), 0.0, 2.0 * radius_m);
  const double h = radius_m - 0.5 * delta;
  const double alpha = 2.0 * std::acos(std::clamp(1.0 - h / radius_m, -1.0, 1.0));
  return radius_m * radius_m * (alpha - std::sin(alpha));
}

}  // namespace cofsweep::shear
