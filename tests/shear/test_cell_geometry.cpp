// The generated shear cell: the meshes it is built from and the sheared-area formula.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/mesh.h"
#include "shear/cell_geometry.h"

namespace cofsweep::shear {
namespace {

using dem::TriangleMesh;

TEST(MeshTopology, WeldsSharedVerticesAndFindsPlanes) {
  ShearCellGeometry g;
  TriangleMesh bottom("bottom", bottom_ring_triangles(g), 1e-9);
  // Wall (2 n), flange (2 n), floor (n) triangles; floor fan centre + 3 rings of n vertices.
  EXPECT_EQ(bottom.triangle_count(), 5u * g.segments);
  EXPECT_EQ(bottom.vertex_count(), 3u * g.segments + 1);
  // Only the outer rim of the flange is open.
  EXPECT_EQ(bottom.boundary_edge_count(), static_cast<std::size_t>(g.segments));
  // One plane per wall facet, plus the floor and the flange.
  EXPECT_EQ(bottom.plane_count(), static_cast<std::size_t>(g.segments) + 2);
}

}  // namespace
}  // namespace cofsweep::shear
