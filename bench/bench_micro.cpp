// Micro-benchmarks (Google Benchmark) of the three parts of a DEM step:
//   ContactKernel  - pair forces on a dense, overlapping FCC packing (every listed pair
//                    in contact half the time), reported per contact;
//   NeighbourBuild - sort + half Verlet list + history transfer, per particle;
//   MeshContacts   - wall forces of a layer of spheres resting on a 64-segment cup
//                    (floor fan and side wall), per wall contact;
//   ClosestPoint   - the sphere-triangle closest-point query.
//   bench_micro --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "dem/contact/registry.h"
#include "dem/neighbour_list.h"
#include "dem/packing.h"
#include "shear/cell_geometry.h"
#include "dem/world.h"

using namespace cofsweep::dem;
using cofsweep::shear::ShearCellGeometry;
using cofsweep::shear::bottom_ring_triangles;

namespace {

constexpr double kRadius = 2.5e-4;

WorldSettings settings(const std::string& rolling_model) {
  WorldSettings s;
  const ElasticMaterial m{.youngs_modulus_pa = 5e6, .poisson_ratio = 0.45};
  PairProperties pair{.restitution = 0.9, .sliding_friction = 0.2};
  set_sub_model_parameter(pair.sub_models, "rolling_friction", 0.06);
  s.particle_particle = derive_pair_constants(m, m, pair);
  s.particle_wall = s.particle_particle;
  s.rolling_model = rolling_model;
  s.time_step_s = 2e-6;
  s.skin_m = 1.5e-4;
  s.domain_lo = {-1, -1, -1};
  s.domain_hi = {1, 1, 1};
  return s;
}

// A counter that Google Benchmark shows as nanoseconds of CPU time per item.
benchmark::Counter ns_per(double items) {
  return benchmark::Counter(items * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// FCC lattice of n^3 unit cells, spacing 1 % below contact, with small random velocities.
void fill_fcc(World& w, int n) {
  const double a = 2.0 * kRadius * std::sqrt(2.0) * 0.99;  // cube edge for touching spheres, squeezed
  Random rng(3);
  const double offsets[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& o : offsets) {
          w.particles().add({(i + o[0]) * a, (j + o[1]) * a, (k + o[2]) * a}, kRadius, 2500);
          w.particles().set_velocity(w.particles().size() - 1,
                                     {rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-3, 1e-3)});
        }
}

void ContactKernel(benchmark::State& state) {
  // The argument: the rolling model's index in its list (0 none, 1 epsd2).
  World w(settings(model_names(SubModelKind::Rolling).at(static_cast<std::size_t>(state.range(0)))));
  fill_fcc(w, 12);  // 6912 particles
  w.compute_forces();
  std::uint64_t contacts = 0;
  for (auto _ : state) {
    w.compute_forces();
    contacts += w.statistics().pair_contacts;
  }
  state.counters["ns_per_contact"] = ns_per(static_cast<double>(contacts));
  state.counters["contacts_per_particle"] =
      static_cast<double>(w.statistics().pair_contacts) / static_cast<double>(w.particles().size());
}
BENCHMARK(ContactKernel)->Arg(0)->Arg(1)
    ->Unit(benchmark::kMicrosecond);

void NeighbourBuild(benchmark::State& state) {
  World w(settings("epsd2"));
  fill_fcc(w, static_cast<int>(state.range(0)));
  w.compute_forces();
  NeighbourList nl;
  for (auto _ : state) {
    nl.build(w.particles(), {}, 1.5e-4, {-1, -1, -1}, {1, 1, 1});
  }
  state.counters["ns_per_particle"] =
      ns_per(static_cast<double>(w.particles().size()) * static_cast<double>(state.iterations()));
}
BENCHMARK(NeighbourBuild)->Arg(8)->Arg(16)->Arg(24)->Unit(benchmark::kMicrosecond);

void MeshContacts(benchmark::State& state) {
  WorldSettings s = settings("epsd2");
  World w(s);
  ShearCellGeometry g;  // 20 d_p cup, 64 segments
  w.add_mesh(TriangleMesh("bottom", bottom_ring_triangles(g), 1e-9));
  // One layer on the floor and a ring against the wall, all slightly overlapping the mesh.
  const double r_cell = g.radius_m();
  for (double x = -r_cell + kRadius; x <= r_cell - kRadius; x += 2.02 * kRadius)
    for (double y = -r_cell + kRadius; y <= r_cell - kRadius; y += 2.02 * kRadius)
      if (std::hypot(x, y) < r_cell - kRadius) w.particles().add({x, y, kRadius * 0.99}, kRadius, 2500);
  for (int k = 0; k < 120; ++k) {
    const double phi = 2 * std::numbers::pi * k / 120;
    const double rr = r_cell - kRadius * 0.99;
    w.particles().add({rr * std::cos(phi), rr * std::sin(phi), 1.2e-3}, kRadius, 2500);
  }
  w.compute_forces();
  std::uint64_t contacts = 0;
  for (auto _ : state) {
    w.compute_forces();
    contacts += w.statistics().wall_contacts;
  }
  state.counters["ns_per_wall_contact"] = ns_per(static_cast<double>(contacts));
  state.counters["wall_contacts"] = static_cast<double>(w.statistics().wall_contacts);
}
BENCHMARK(MeshContacts)->Unit(benchmark::kMicrosecond);

void ClosestPoint(benchmark::State& state) {
  Random rng(5);
  std::vector<Vec3> points(1024);
  for (auto& p : points) p = {rng.uniform(-1, 2), rng.uniform(-1, 2), rng.uniform(-0.5, 0.5)};
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0.3, 0.9, 0};
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(closest_point_on_triangle(points[k++ & 1023], a, b, c));
  }
}
BENCHMARK(ClosestPoint);

}  // namespace

BENCHMARK_MAIN();
