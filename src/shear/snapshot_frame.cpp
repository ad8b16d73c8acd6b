#include "shear/snapshot_frame.h"

#include <cmath>
#include <cstdio>
#include <utility>

#include "dem/world.h"

namespace cofsweep::shear {

SnapshotFrame snapshot_frame(const World& world) {
  SnapshotFrame f;
  f.particles = capture_packing(world);
  const dem::Particles& q = world.particles();
  const dem::Vec3 g = world.settings().gravity_m_s2;
  // capture_packing orders by tag: the same order for the forces.
  std::vector<std::size_t> index_of_id;
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (q.tag[i] >= index_of_id.size()) index_of_id.resize(q.tag[i] + 1, 0);
    index_of_id[q.tag[i]] = i;
  }
  f.contact_force_n.reserve(q.size());
  for (const std::uint32_t id : f.particles.id) {
    const std::size_t i = index_of_id[id];
    // The force arrays hold the last evaluation's total force: contacts plus weight.
    f.contact_force_n.push_back(std::sqrt(std::pow(q.fx[i] - q.mass[i] * g.x, 2) +
                                          std::pow(q.fy[i] - q.mass[i] * g.y, 2) +
                                          std::pow(q.fz[i] - q.mass[i] * g.z, 2)));
  }
  for (std::size_t m = 0; m < world.mesh_count(); ++m) {
    const dem::TriangleMesh& mesh = world.mesh(m);
    const dem::Vec3 d = mesh.displacement();
    SnapshotFrame::Mesh out;
    for (std::uint32_t v = 0; v < mesh.vertex_count(); ++v) {
      const dem::Vec3 p = mesh.vertex(v) + d;
      out.vertices_m.push_back({p.x, p.y, p.z});
    }
    for (std::uint32_t t = 0; t < mesh.triangle_count(); ++t) {
      const auto& tri = mesh.triangle(t);
      out.triangles.push_back({tri[0], tri[1], tri[2]});
    }
    f.meshes.push_back(std::move(out));
  }
  return f;
}

PhaseHook frame_phase_hook(FrameSink sink) {
  return [sink = std::move(sink)](World& world, const char* phase) { sink(snapshot_frame(world), phase); };
}

ShearWatch frame_shear_watch(double every_m, FrameSink sink) {
  if (!(every_m > 0)) return {};
  return {.every_m = every_m, .at = [sink = std::move(sink)](World& world, double displacement_m) {
            char label[64];
            std::snprintf(label, sizeof label, "shear at %.6g mm", 1e3 * displacement_m);
            sink(snapshot_frame(world), label);
          }};
}

}  // namespace cofsweep::shear
