#include "dem/mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <unordered_map>

namespace cofsweep::dem {

TrianglePoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a;
  const Vec3 ac = c - a;
  const Vec3 ap = p - a;
  const double d1 = dot(ab, ap);
  const double d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, SurfaceFeature::Vertex, 0};

  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp);
  const double d4 = dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, SurfaceFeature::Vertex, 1};

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {a + v * ab, SurfaceFeature::Edge, 0};
  }

  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp);
  const double d6 = dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, SurfaceFeature::Vertex, 2};

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {a + w * ac, SurfaceFeature::Edge, 2};
  }

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + w * (c - b), SurfaceFeature::Edge, 1};
  }

  const double denom = 1.0 / (va + vb + vc);
  return {a + ab * (vb * denom) + ac * (vc * denom), SurfaceFeature::Face, 0};
}

namespace {

// Relative tolerance of the local-minimum test: directions within this cosine of
// perpendicular count as "not closer", so a sphere exactly above a shared flat edge
// is accepted by both triangles and then merged as one contact.
constexpr double kMinimumTolerance = 1e-9;

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

}  // namespace

TriangleMesh::TriangleMesh(std::string name, const std::vector<std::array<Vec3, 3>>& triangles,
                           double weld_tolerance_m)
    : name_(std::move(name)) {
  if (!(weld_tolerance_m > 0.0)) throw std::invalid_argument("weld tolerance must be positive");
  // Weld vertices: hash on a grid of the tolerance, look in the 27 surrounding cells.
  using Key = std::tuple<long long, long long, long long>;
  std::map<Key, std::vector<std::uint32_t>> grid;
  auto cell_of = [&](double v) { return static_cast<long long>(std::floor(v / weld_tolerance_m)); };
  auto weld = [&](const Vec3& p) -> std::uint32_t {
    const long long cx = cell_of(p.x), cy = cell_of(p.y), cz = cell_of(p.z);
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          auto it = grid.find({cx + dx, cy + dy, cz + dz});
          if (it == grid.end()) continue;
          for (std::uint32_t v : it->second)
            if (norm2(vertices_[v] - p) <= weld_tolerance_m * weld_tolerance_m) return v;
        }
    const auto id = static_cast<std::uint32_t>(vertices_.size());
    vertices_.push_back(p);
    grid[{cx, cy, cz}].push_back(id);
    return id;
  };

  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const auto& tri = triangles[t];
    const Vec3 n = cross(tri[1] - tri[0], tri[2] - tri[0]);
    const double area2 = norm(n);
    if (!(area2 > weld_tolerance_m * weld_tolerance_m) || !std::isfinite(area2)) {
      throw std::invalid_argument("triangle " + std::to_string(t + 1) + " of mesh '" + name_ +
                                  "' is degenerate (zero area or non-finite vertex)");
    }
    TriangleIndices idx{weld(tri[0]), weld(tri[1]), weld(tri[2])};
    if (idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2]) {
      throw std::invalid_argument("triangle " + std::to_string(t + 1) + " of mesh '" + name_ +
                                  "' has two corners closer than the weld tolerance");
    }
    triangles_.push_back(idx);
    normals_.push_back(n / area2);
  }

  // Edges and which triangles share them.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> edge_id;
  triangle_edges_.resize(triangles_.size());
  for (std::uint32_t t = 0; t < triangles_.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = triangles_[t][k];
      std::uint32_t b = triangles_[t][(k + 1) % 3];
      auto key = std::minmax(a, b);
      auto [it, inserted] = edge_id.try_emplace({key.first, key.second}, static_cast<std::uint32_t>(edges_.size()));
      if (inserted) {
        edges_.push_back({key.first, key.second});
        edge_sides_.emplace_back();
      }
      const std::uint32_t e = it->second;
      triangle_edges_[t][k] = e;
      const Vec3 pa = vertices_[a];
      const Vec3 along = normalized(vertices_[b] - pa);
      const Vec3 opposite = vertices_[triangles_[t][(k + 2) % 3]] - pa;
      Vec3 inward = opposite - along * dot(opposite, along);
      edge_sides_[e].push_back({t, normalized(inward)});
    }
  }

  // Directions along the edges leaving each vertex (CSR).
  std::vector<std::vector<Vec3>> dirs(vertices_.size());
  for (const auto& e : edges_) {
    const Vec3 d = normalized(vertices_[e[1]] - vertices_[e[0]]);
    dirs[e[0]].push_back(d);
    dirs[e[1]].push_back(-d);
  }
  vertex_neighbour_start_.assign(1, 0);
  for (const auto& list : dirs) {
    vertex_neighbour_dir_.insert(vertex_neighbour_dir_.end(), list.begin(), list.end());
    vertex_neighbour_start_.push_back(static_cast<std::uint32_t>(vertex_neighbour_dir_.size()));
  }

  // Coplanar connected triangles form one plane (one history key).
  UnionFind uf(triangles_.size());
  for (const auto& sides : edge_sides_) {
    for (std::size_t i = 1; i < sides.size(); ++i) {
      const auto t0 = sides[0].triangle, t1 = sides[i].triangle;
      if (std::abs(dot(normals_[t0], normals_[t1])) > 1.0 - 1e-10) uf.unite(t0, t1);
    }
  }
  std::unordered_map<std::uint32_t, std::uint32_t> plane_index;
  plane_of_.resize(triangles_.size());
  for (std::uint32_t t = 0; t < triangles_.size(); ++t) {
    auto [it, inserted] = plane_index.try_emplace(uf.find(t), static_cast<std::uint32_t>(plane_index.size()));
    plane_of_[t] = it->second;
  }
  plane_count_ = plane_index.size();

  // A feature of one flat plane (inside it or on its rim) shares that plane's key, so a
  // contact moving from the face onto the rim keeps its history; a crease or a corner
  // between planes has a key of its own.
  constexpr std::uint32_t kUnset = 0xffffffffu, kMixed = 0xfffffffeu;
  edge_key_.resize(edges_.size());
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    const auto& sides = edge_sides_[e];
    const std::uint32_t plane = plane_of_[sides[0].triangle];
    const bool flat = std::all_of(sides.begin(), sides.end(), [&](const EdgeSide& s) {
      return plane_of_[s.triangle] == plane;
    });
    edge_key_[e] = flat ? plane : static_cast<std::uint32_t>(plane_count_ + e);
  }
  std::vector<std::uint32_t> vertex_plane(vertices_.size(), kUnset);
  for (std::uint32_t t = 0; t < triangles_.size(); ++t) {
    for (std::uint32_t v : triangles_[t]) {
      if (vertex_plane[v] == kUnset) vertex_plane[v] = plane_of_[t];
      else if (vertex_plane[v] != plane_of_[t]) vertex_plane[v] = kMixed;
    }
  }
  vertex_key_.resize(vertices_.size());
  for (std::size_t v = 0; v < vertices_.size(); ++v) {
    vertex_key_[v] = vertex_plane[v] < kMixed ? vertex_plane[v]
                                              : static_cast<std::uint32_t>(plane_count_ + edges_.size() + v);
  }
}

std::size_t TriangleMesh::boundary_edge_count() const {
  return static_cast<std::size_t>(
      std::count_if(edge_sides_.begin(), edge_sides_.end(), [](const auto& s) { return s.size() == 1; }));
}

std::vector<std::array<Vec3, 2>> TriangleMesh::boundary_edges() const {
  std::vector<std::array<Vec3, 2>> out;
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    if (edge_sides_[e].size() == 1) out.push_back({vertices_[edges_[e][0]], vertices_[edges_[e][1]]});
  }
  return out;
}

void TriangleMesh::bounds(Vec3& lo, Vec3& hi) const {
  lo = {1e300, 1e300, 1e300};
  hi = {-1e300, -1e300, -1e300};
  for (const auto& v : vertices_) {
    lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
    hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
  }
  lo += displacement_;
  hi += displacement_;
}

bool TriangleMesh::is_local_minimum(std::uint32_t t, const TrianglePoint& tp, const Vec3& p) const {
  if (tp.feature == SurfaceFeature::Face) return true;
  const Vec3 d = p - tp.point;
  const double limit = kMinimumTolerance * norm(d);
  if (tp.feature == SurfaceFeature::Edge) {
    for (const auto& side : edge_sides_[triangle_edges_[t][tp.local_index]]) {
      if (side.triangle != t && dot(d, side.inward) > limit) return false;
    }
    return true;
  }
  const std::uint32_t v = triangles_[t][tp.local_index];
  for (std::uint32_t k = vertex_neighbour_start_[v]; k < vertex_neighbour_start_[v + 1]; ++k) {
    if (dot(d, vertex_neighbour_dir_[k]) > limit) return false;
  }
  return true;
}

std::uint32_t TriangleMesh::feature_key(std::uint32_t t, const TrianglePoint& tp) const {
  switch (tp.feature) {
    case SurfaceFeature::Face:
      return plane_of_[t];
    case SurfaceFeature::Edge:
      return edge_key_[triangle_edges_[t][tp.local_index]];
    case SurfaceFeature::Vertex:
      break;
  }
  return vertex_key_[triangles_[t][tp.local_index]];
}

#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("fp-contract=off")))  // the products of x and y rounded, as before
#endif
void TriangleMesh::drift(double dt) {
  const double dx = velocity.x * dt, dy = velocity.y * dt;
  displacement_.x = displacement_.x + dx;
  displacement_.y = displacement_.y + dy;
#if defined(__FMA__)
  displacement_.z = std::fma(velocity.z, dt, displacement_.z);
#else
  displacement_.z = displacement_.z + velocity.z * dt;
#endif
}

void TriangleMesh::save_motion(StateWriter& out) const {
  out.put_tag("MESH");
  out.put(static_cast<std::uint64_t>(vertices_.size()));
  out.put(static_cast<std::uint64_t>(triangles_.size()));
  out.put(displacement_);
  out.put(velocity);
  out.put(force_n);
  out.put(torque_nm);
  out.put(torque_reference);
  out.put(contact_stiffness_n_m);
  out.put(contact_damping_n_s_m);
}

void TriangleMesh::load_motion(StateReader& in) {
  in.expect_tag("MESH");
  std::uint64_t vertices = 0, triangles = 0;
  in.get(vertices);
  in.get(triangles);
  if (vertices != vertices_.size() || triangles != triangles_.size()) {
    throw std::runtime_error("simulation state: mesh '" + name_ + "' is not the mesh the state was saved with");
  }
  in.get(displacement_);
  in.get(velocity);
  in.get(force_n);
  in.get(torque_nm);
  in.get(torque_reference);
  in.get(contact_stiffness_n_m);
  in.get(contact_damping_n_s_m);
}

}  // namespace cofsweep::dem
