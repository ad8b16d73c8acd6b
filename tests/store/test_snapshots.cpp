// The snapshot writer (store/snapshots.h) on a hand-made world: the files and the
// collection it writes, the values in them, and a write that fails. The end-to-end check
// with VTK's reader is in tests/app (Cli.SnapshotsReadBackWithVtkAndMatchTheArchive).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dem/contact/pair_constants.h"
#include "dem/material.h"
#include "dem/world.h"
#include "store/snapshots.h"
#include "test_files.h"

namespace cofsweep::store {
namespace {

namespace fs = std::filesystem;

// The numbers of the DataArray called `name` in a VTU text, read as the Float32 they are.
std::vector<double> array_values(const std::string& vtu, const std::string& name) {
  const std::size_t at = vtu.find("Name=\"" + name + "\"");
  if (at == std::string::npos) return {};
  const std::size_t begin = vtu.find('>', at) + 1, end = vtu.find("</DataArray>", begin);
  std::istringstream in(vtu.substr(begin, end - begin));
  std::vector<double> v;
  for (float x; in >> x;) v.push_back(x);
  return v;
}

TEST(Snapshots, ParticlesAndMeshesWithTheirValuesAndTheCollection) {
  // Contact constants of soft glass (the defaults are zero: no contact force at all, and
  // a test on them would see only rounding, which differs with FMA contraction).
  dem::WorldSettings settings;
  const dem::ElasticMaterial glass{.youngs_modulus_pa = 5e6, .poisson_ratio = 0.45};
  settings.particle_particle = dem::derive_pair_constants(glass, glass, {});
  settings.particle_wall = settings.particle_particle;
  dem::World world(settings);
  // Two touching particles (a contact force) and a free one (none: only its weight).
  world.particles().add({0.0, 0.0, 0.01}, 5e-4, 2500);
  world.particles().add({9.5e-4, 0.0, 0.01}, 5e-4, 2500);
  world.particles().add({0.0, 0.005, 0.01}, 4e-4, 2500);
  world.particles().set_velocity(2, {0.1, -0.2, 0.3});
  dem::TriangleSoup square{{{{-0.01, -0.01, 0}, {0.01, -0.01, 0}, {0.01, 0.01, 0}}},
                           {{{-0.01, -0.01, 0}, {0.01, 0.01, 0}, {-0.01, 0.01, 0}}}};
  world.add_mesh(dem::TriangleMesh("floor", square, 1e-9));
  world.mesh(0).translate({0.0, 0.0, 0.002});
  world.compute_forces();

  const std::string particles = particles_vtu(shear::snapshot_frame(world));
  EXPECT_NE(particles.find("NumberOfPoints=\"3\" NumberOfCells=\"3\""), std::string::npos);
  EXPECT_EQ(array_values(particles, "radius_m"),
            (std::vector<double>{static_cast<float>(5e-4), static_cast<float>(5e-4), static_cast<float>(4e-4)}));
  const std::vector<double> force = array_values(particles, "contact_force_n");
  ASSERT_EQ(force.size(), 3u);
  // Hertz: F = 4/3 Y* sqrt(R*) d^1.5 at R* = 0.25 mm, d = 50 um (no relative velocity).
  const double y_eff = settings.particle_particle.youngs_modulus_eff_pa;
  EXPECT_NEAR(force[0], 4.0 / 3.0 * y_eff * std::sqrt(2.5e-4) * std::pow(5e-5, 1.5), 1e-5 * force[0]);
  EXPECT_NEAR(force[0], force[1], 1e-6 * force[0]) << "equal and opposite";
  EXPECT_NEAR(force[2], 0.0, 1e-12) << "a free particle has no contact force, only its weight";
  const std::vector<double> v = array_values(particles, "velocity_m_s");
  ASSERT_EQ(v.size(), 9u);
  EXPECT_EQ(v[6], static_cast<float>(0.1));
  EXPECT_EQ(v[8], static_cast<float>(0.3));
  EXPECT_EQ(array_values(particles, "position_m").size(), 9u);
  EXPECT_EQ(array_values(particles, "types"), (std::vector<double>{1, 1, 1}));

  const std::string meshes = meshes_vtu(shear::snapshot_frame(world));
  EXPECT_NE(meshes.find("NumberOfPoints=\"4\" NumberOfCells=\"2\""), std::string::npos) << meshes;
  const std::vector<double> corners = array_values(meshes, "position_m");
  ASSERT_EQ(corners.size(), 12u);
  for (std::size_t k = 2; k < 12; k += 3) EXPECT_EQ(corners[k], static_cast<float>(0.002)) << "at its displaced height";
  EXPECT_EQ(array_values(meshes, "offsets"), (std::vector<double>{3, 6}));
  EXPECT_EQ(array_values(meshes, "types"), (std::vector<double>{5, 5}));

  const test::TempDir dir;
  const std::string folder = (dir / "a.snapshots").string();
  fs::create_directories(folder + "/c1");
  std::ofstream(folder + "/c1/particles_007.vtu") << "stale";
  std::ofstream(folder + "/c1/notes.txt") << "the user's";
  SnapshotWriter writer(folder, "c1");
  EXPECT_FALSE(fs::exists(folder + "/c1/particles_007.vtu")) << "an earlier run's snapshot is removed";
  EXPECT_TRUE(fs::exists(folder + "/c1/notes.txt")) << "other files are left alone";
  writer.write(shear::snapshot_frame(world), "settle");
  world.run(3);
  writer.write(shear::snapshot_frame(world), "shear at 0.1 mm");
  EXPECT_EQ(writer.count(), 2u);
  EXPECT_EQ(writer.collection_path(), folder + "/c1.pvd");
  const std::string pvd = test::slurp(folder + "/c1.pvd");
  EXPECT_NE(pvd.find("part=\"0\" name=\"particles\" phase=\"settle\" file=\"c1/particles_000.vtu\""), std::string::npos)
      << pvd;
  EXPECT_NE(pvd.find("part=\"1\" name=\"meshes\" phase=\"shear at 0.1 mm\" file=\"c1/meshes_001.vtu\""),
            std::string::npos)
      << pvd;
  EXPECT_EQ(test::slurp(folder + "/c1/particles_001.vtu"), particles_vtu(shear::snapshot_frame(world)));
  EXPECT_EQ(snapshot_folder("runs/a.h5"), "runs/a.snapshots");

  // A file that cannot be written is an error naming it.
  fs::remove_all(folder + "/c1");
  std::ofstream(folder + "/c1") << "a file where the case's folder was";
  try {
    writer.write(shear::snapshot_frame(world), "shear");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("c1/particles_002.vtu: cannot write"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SnapshotWriter(folder, "c1"), std::runtime_error);
}

}  // namespace
}  // namespace cofsweep::store
