// Triangle-mesh walls: geometry, topology and the sphere-triangle contact query.
//
// A sphere touches a polyhedral surface where the distance from its centre to the
// surface has a local minimum that is smaller than its radius. A triangle's closest
// point lies on its face, on one of its edges or on one of its vertices. A face point
// is always a local minimum of the whole surface. An edge or vertex point is one only
// if no neighbouring triangle offers a closer point; that test needs the topology
// (which triangles share an edge, which vertices share an edge), so meshes are welded
// on construction. This gives exactly one contact where a sphere sits on a shared edge
// or vertex of a flat surface and the right contacts in concave and convex corners.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dem/state_io.h"
#include "dem/vec3.h"

namespace cofsweep::dem {

// Triangles as three corners each, unwelded: what STL files and the cell generator give.
using TriangleSoup = std::vector<std::array<Vec3, 3>>;

enum class SurfaceFeature : std::uint8_t { Face, Edge, Vertex };

struct TrianglePoint {
  Vec3 point;
  SurfaceFeature feature = SurfaceFeature::Face;
  std::uint8_t local_index = 0;  // edge k joins corners k and (k+1)%3; vertex k is corner k
};

// Closest point of triangle (a, b, c) to p, with the feature it lies on
// (Ericson, Real-Time Collision Detection, 5.1.5).
TrianglePoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

using TriangleIndices = std::array<std::uint32_t, 3>;

class TriangleMesh {
 public:
  // Vertices closer than weld_tolerance_m are merged; degenerate triangles
  // (area below tolerance^2) are rejected with std::invalid_argument.
  TriangleMesh(std::string name, const std::vector<std::array<Vec3, 3>>& triangles,
               double weld_tolerance_m);

  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] std::size_t triangle_count() const { return triangles_.size(); }
  [[nodiscard]] std::size_t vertex_count() const { return vertices_.size(); }
  [[nodiscard]] std::size_t edge_count() const { return edges_.size(); }
  [[nodiscard]] std::size_t plane_count() const { return plane_count_; }

  // Geometry in the mesh's own frame (position = reference + displacement()).
  [[nodiscard]] const Vec3& vertex(std::uint32_t v) const { return vertices_[v]; }
  [[nodiscard]] const TriangleIndices& triangle(std::uint32_t t) const { return triangles_[t]; }
  [[nodiscard]] const Vec3& triangle_normal(std::uint32_t t) const { return normals_[t]; }
  [[nodiscard]] std::uint32_t triangle_edge(std::uint32_t t, int k) const { return triangle_edges_[t][k]; }
  [[nodiscard]] std::uint32_t plane_of(std::uint32_t t) const { return plane_of_[t]; }
  [[nodiscard]] std::size_t boundary_edge_count() const;
  // Edges used by one triangle only (the rim of an open surface), as vertex pairs.
  [[nodiscard]] std::vector<std::array<Vec3, 2>> boundary_edges() const;
  void bounds(Vec3& lo, Vec3& hi) const;  // world frame

  // Rigid translation (the only motion the shear tester needs).
  [[nodiscard]] const Vec3& displacement() const { return displacement_; }
  void translate(const Vec3& d) { displacement_ += d; }
  // One time step's motion, displacement += velocity * dt, rounded as World::step has
  // always rounded it (its `translate(velocity * dt)`, inlined, compiled by GCC with x
  // and y as a rounded product then a sum, and z as one fused multiply-add): written out
  // so, so that the code around it can change without changing the results.
  void drift(double dt);
  Vec3 velocity;  // m/s, prescribed or servo-controlled

  // Loads from particles on this mesh, summed over the last force evaluation.
  Vec3 force_n;
  Vec3 torque_nm;          // about torque_reference, a point fixed to the mesh
  Vec3 torque_reference;   // mesh frame
  // How that load answers a move of the mesh within one step, while the particles have
  // no time to follow: sum over its contacts of S_n n n^T and gamma_n n n^T, with the
  // Hertz tangent stiffness S_n = dF_n/d(overlap) = 2 Y* sqrt(R* d) and the normal
  // damping gamma_n (contact_model.h); the servo scales its gain by them (docs/servo.md).
  SymmetricTensor contact_stiffness_n_m;
  SymmetricTensor contact_damping_n_s_m;

  // The mesh's motion and load (not its geometry, which its config rebuilds), for
  // checkpoints; loading checks that the geometry is the same.
  void save_motion(StateWriter& out) const;
  void load_motion(StateReader& in);

  // True if the closest point `tp` of triangle t to a sphere centre p (mesh frame)
  // is a local minimum of the distance to the whole mesh.
  [[nodiscard]] bool is_local_minimum(std::uint32_t t, const TrianglePoint& tp, const Vec3& p) const;

  // History key of the feature a contact lies on, unique within this mesh: coplanar
  // connected triangles share one key, so a contact sliding across a flat internal edge
  // keeps its tangential history.
  [[nodiscard]] std::uint32_t feature_key(std::uint32_t t, const TrianglePoint& tp) const;
  [[nodiscard]] std::uint32_t key_count() const {
    return static_cast<std::uint32_t>(plane_count_ + edges_.size() + vertices_.size());
  }

 private:
  struct EdgeSide {
    std::uint32_t triangle;
    Vec3 inward;  // unit vector in the triangle's plane, perpendicular to the edge, pointing into it
  };
  std::string name_;
  std::vector<Vec3> vertices_;
  std::vector<TriangleIndices> triangles_;
  std::vector<Vec3> normals_;
  std::vector<std::array<std::uint32_t, 3>> triangle_edges_;
  std::vector<std::array<std::uint32_t, 2>> edges_;
  std::vector<std::vector<EdgeSide>> edge_sides_;
  std::vector<std::uint32_t> vertex_neighbour_start_;  // CSR into vertex_neighbour_dir_
  std::vector<Vec3> vertex_neighbour_dir_;              // unit directions along edges leaving a vertex
  std::vector<std::uint32_t> plane_of_;
  std::vector<std::uint32_t> edge_key_;
  std::vector<std::uint32_t> vertex_key_;
  std::size_t plane_count_ = 0;
  Vec3 displacement_;
};

}  // namespace cofsweep::dem
