// Geometry of the simplified Jenike shear cell (docs/physics.md section 1), generated as
// triangle meshes in the layout of the LIGGGHTS reference (bench/liggghts/make_cell_stl.py):
//   bottom: cup = side wall 0..h + floor disk at z = 0 + flange annulus at z = h
//   top:    ring = side wall h..top + flange annulus at z = h
//   lid:    disk of radius r - lid_clearance at z = lid_z
// The ring axis is z, the shear plane is z = h, the bottom ring moves along +x.
#pragma once

#include <array>
#include <vector>

#include "dem/mesh.h"

namespace cofsweep::shear {

using dem::TriangleSoup;
using dem::Vec3;

struct ShearCellGeometry {
  double cell_diameter_m = 0.01;
  double ring_height_m = 0.0025;     // bottom ring (cup) height = height of the shear plane
  double top_ring_top_m = 0.016;     // z of the upper rim of the top ring
  double flange_width_m = 0.002;
  double lid_clearance_m = 1e-4;     // lid radius = cell radius - clearance
  double lid_start_height_m = 0.0115;
  int segments = 64;                 // facets around the circumference

  [[nodiscard]] double radius_m() const { return 0.5 * cell_diameter_m; }
  [[nodiscard]] double lid_radius_m() const { return radius_m() - lid_clearance_m; }
};

TriangleSoup bottom_ring_triangles(const ShearCellGeometry& g);
TriangleSoup top_ring_triangles(const ShearCellGeometry& g);
TriangleSoup lid_triangles(const ShearCellGeometry& g);  // at z = 0: place it with translate()

// Overlap area of two circles of radius r displaced by delta (docs/physics.md section 1):
// h = r - delta/2, alpha = 2 acos(1 - h/r), A = r^2 (alpha - sin alpha); A(0) = pi r^2.
double sheared_area_m2(double radius_m, double displacement_m);

}  // namespace cofsweep::shear
