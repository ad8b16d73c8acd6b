// Sphere-triangle contacts: closest-point regions, one contact on shared edges and
// vertices, the right contacts in concave and convex corners, moving meshes.
#include <gtest/gtest.h>

#include <numbers>

#include "dem/test_support.h"

namespace cofsweep::dem {
namespace {

using test::kDensity;
using test::kRadius;

TEST(ClosestPoint, ClassifiesFaceEdgeAndVertexRegions) {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  auto face = closest_point_on_triangle({0.2, 0.2, 1}, a, b, c);
  EXPECT_EQ(face.feature, SurfaceFeature::Face);
  EXPECT_NEAR(face.point.x, 0.2, 1e-15);
  EXPECT_NEAR(face.point.z, 0.0, 1e-15);
  auto edge = closest_point_on_triangle({0.5, -1, 0.3}, a, b, c);
  EXPECT_EQ(edge.feature, SurfaceFeature::Edge);
  EXPECT_EQ(edge.local_index, 0);
  EXPECT_NEAR(edge.point.x, 0.5, 1e-15);
  auto hyp = closest_point_on_triangle({1, 1, 0}, a, b, c);
  EXPECT_EQ(hyp.feature, SurfaceFeature::Edge);
  EXPECT_EQ(hyp.local_index, 1);
  EXPECT_NEAR(hyp.point.x, 0.5, 1e-15);
  auto vertex = closest_point_on_triangle({-1, -1, 0}, a, b, c);
  EXPECT_EQ(vertex.feature, SurfaceFeature::Vertex);
  EXPECT_EQ(vertex.local_index, 0);
}


TEST(MeshTopology, RejectsDegenerateTriangles) {
  EXPECT_THROW(TriangleMesh("bad", {{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{2, 0, 0}}}, 1e-9), std::invalid_argument);
}

// The wall force of a sphere with overlap d above a point of a flat mesh, wherever that
// point lies: inside a triangle, on the shared edge, on a vertex shared by many.
double wall_force_z(TriangleMesh mesh, const Vec3& surface_point, double overlap, std::uint64_t* contacts = nullptr) {
  World w(test::settings(0.9, 0.3));
  w.add_mesh(std::move(mesh));
  w.particles().add(surface_point + Vec3{0, 0, kRadius - overlap}, kRadius, kDensity);
  w.compute_forces();
  if (contacts) *contacts = w.statistics().wall_contacts;
  EXPECT_NEAR(w.particles().fx[0], 0.0, 1e-15);
  EXPECT_NEAR(w.particles().fy[0], 0.0, 1e-15);
  return w.particles().fz[0];
}

TriangleMesh fan(int n, double r) {
  std::vector<std::array<Vec3, 3>> t;
  for (int i = 0; i < n; ++i) {
    const double a0 = 2 * std::numbers::pi * i / n, a1 = 2 * std::numbers::pi * (i + 1) / n;
    t.push_back({Vec3{0, 0, 0}, Vec3{r * std::cos(a0), r * std::sin(a0), 0}, Vec3{r * std::cos(a1), r * std::sin(a1), 0}});
  }
  return TriangleMesh("fan", t, 1e-12);
}

TEST(MeshContact, SharedEdgeAndVertexGiveTheFaceForceOnce) {
  const double overlap = 3e-6;
  const double h = 0.002;
  const double face = wall_force_z(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, h), {0.0011, 0.0003, 0}, overlap);
  const double expected = test::hertz_force(test::settings(0.9, 0.3).particle_wall, kRadius, overlap);
  EXPECT_NEAR(face, expected, 1e-12 * expected);
  std::uint64_t contacts = 0;
  // On the diagonal shared by the two triangles.
  const double edge = wall_force_z(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, h), {0.0005, 0.0005, 0}, overlap, &contacts);
  EXPECT_EQ(contacts, 1u);
  EXPECT_NEAR(edge, face, 1e-12 * face);
  // On the centre vertex shared by 16 triangles, and next to it (many edges within reach).
  const double vertex = wall_force_z(fan(16, 0.002), {0, 0, 0}, overlap, &contacts);
  EXPECT_EQ(contacts, 1u);
  EXPECT_NEAR(vertex, face, 1e-12 * face);
  const double near_vertex = wall_force_z(fan(16, 0.002), {1e-6, 2e-6, 0}, overlap, &contacts);
  EXPECT_EQ(contacts, 1u);
  EXPECT_NEAR(near_vertex, face, 1e-12 * face);
}

TEST(MeshContact, ConcaveCornerGivesTwoContactsConvexEdgeOne) {
  const double overlap = 2e-6;
  const double h = 0.002;
  // Floor z = 0 and a wall x = 0 meeting at a concave edge; the sphere touches both.
  {
    World w(test::settings(0.9, 0.3));
    w.add_mesh(TriangleMesh("corner",
                            {{Vec3{0, -h, 0}, Vec3{h, -h, 0}, Vec3{h, h, 0}}, {Vec3{0, -h, 0}, Vec3{h, h, 0}, Vec3{0, h, 0}},
                             {Vec3{0, -h, 0}, Vec3{0, h, 0}, Vec3{0, h, h}}, {Vec3{0, -h, 0}, Vec3{0, h, h}, Vec3{0, -h, h}}},
                            1e-12));
    w.particles().add({kRadius - overlap, 0, kRadius - overlap}, kRadius, kDensity);
    w.compute_forces();
    EXPECT_EQ(w.statistics().wall_contacts, 2u);
    const double f = test::hertz_force(w.settings().particle_wall, kRadius, overlap);
    EXPECT_NEAR(w.particles().fx[0], f, 1e-12 * f);
    EXPECT_NEAR(w.particles().fz[0], f, 1e-12 * f);
  }
  // A sphere beyond the rim of a plate (z = 0, x <= 0) touches the rim edge only, and
  // is pushed away from the edge, not from the plane.
  {
    World w(test::settings(0.9, 0.3));
    w.add_mesh(test::square_mesh({-h, 0, 0}, {1, 0, 0}, {0, 1, 0}, h));
    const double d = kRadius - overlap;
    w.particles().add({d / std::sqrt(2.0), 0.0002, d / std::sqrt(2.0)}, kRadius, kDensity);
    w.compute_forces();
    EXPECT_EQ(w.statistics().wall_contacts, 1u);
    const double f = test::hertz_force(w.settings().particle_wall, kRadius, overlap);
    EXPECT_NEAR(w.particles().fx[0], f / std::sqrt(2.0), 1e-9 * f);
    EXPECT_NEAR(w.particles().fz[0], f / std::sqrt(2.0), 1e-9 * f);
  }
}

// A sphere pressed on a flat two-triangle plate and dragged across the shared edge keeps
// a smooth tangential force: the history is carried across the edge.
TEST(MeshContact, TangentialHistorySurvivesCrossingAFlatEdge) {
  WorldSettings s = test::settings(0.9, 0.5);
  World w(s);
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.002));
  const double overlap = 2e-6;
  // Start inside the lower-right triangle, 2 um from the diagonal, and slide 4 um along +y:
  // sticking until step ~940, sliding after, the diagonal crossed at step 2000.
  w.particles().add({0.0003, 0.0003 - 2e-6, kRadius - overlap}, kRadius, kDensity);
  w.compute_forces();
  double previous = 0;
  double max_jump = 0;
  for (int k = 0; k < 4000; ++k) {
    // Kinematic drive: hold the sphere at fixed overlap, move it at 0.01 m/s.
    auto& p = w.particles();
    p.set_velocity(0, {0, 0.01, 0});
    p.set_angular_velocity(0, {});
    p.y[0] += 0.01 * s.time_step_s;
    p.z[0] = kRadius - overlap;
    w.compute_forces();
    const double fy = w.particles().fy[0];
    if (k > 1200) max_jump = std::max(max_jump, std::abs(fy - previous));
    previous = fy;
  }
  // The sphere crossed the diagonal y = x.
  EXPECT_GT(w.particles().y[0], 0.0003);
  const double f_n = test::hertz_force(s.particle_wall, kRadius, overlap);
  EXPECT_NEAR(std::abs(previous), 0.5 * f_n, 1e-6 * f_n) << "sliding at the Coulomb limit";
  EXPECT_LT(max_jump, 0.01 * f_n) << "no jump where the contact changes triangle";
}

TEST(MeshContact, MovingMeshDragsARestingSphere) {
  WorldSettings s = test::settings(0.5, 0.4);
  s.gravity_m_s2 = {0, 0, -9.81};
  s.time_step_s = 2e-6;
  World w(s);
  w.add_mesh(test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.01));
  w.particles().add({0, 0, kRadius}, kRadius, kDensity);
  w.run(5000);  // settle
  w.mesh(0).velocity = {0.05, 0, 0};
  w.run(20000);
  // The sphere rolls along with the plate (no slip once the contact sticks): its centre
  // moves at 2/7 of the plate speed (rolling sphere on a moving plane, I = 0.4 m R^2).
  EXPECT_NEAR(w.particles().vx[0], 0.05 * 2.0 / 7.0, 0.01 * 0.05);
  EXPECT_NEAR(w.mesh(0).force_n.z, -test::sphere_mass() * 9.81, 1e-3 * test::sphere_mass() * 9.81);
}

// A mesh's step, displacement += velocity * dt, rounds as World::step always has: x and
// y as the rounded product added, z as one fused multiply-add (where the build has FMA).
TEST(MeshMotion, DriftRoundsAsTheStepAlwaysHas) {
  TriangleMesh m = test::square_mesh({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.001);
  // Displacements of the order of the steps, where the two roundings part (in 2, 1 and 4
  // of these 1000 steps for x, y and z).
  m.translate({-1e-6 / 11.0, -2e-7 / 3.0, -1e-5 / 3.0});
  m.velocity = {1.0 / 3.0, -2.0 / 7.0, 0.2 / 3.0};
  const double dt = 2e-6 / 3.0;
  for (int s = 0; s < 1000; ++s) {
    const Vec3 d = m.displacement();
    volatile double px = m.velocity.x * dt, py = m.velocity.y * dt;  // rounded products
    const double x = d.x + px, y = d.y + py;
#if defined(__FMA__)
    const double z = std::fma(m.velocity.z, dt, d.z);
#else
    volatile double pz = m.velocity.z * dt;
    const double z = d.z + pz;
#endif
    m.drift(dt);
    ASSERT_EQ(m.displacement().x, x) << s;
    ASSERT_EQ(m.displacement().y, y) << s;
    ASSERT_EQ(m.displacement().z, z) << s;
  }
}

}  // namespace
}  // namespace cofsweep::dem
