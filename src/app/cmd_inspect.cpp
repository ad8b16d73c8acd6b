// `cofsweep measured` and `cofsweep mesh`: check an input file before a sweep uses it,
// and see what cofsweep reads from it.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "common/input_error.h"
#include "config/stl.h"
#include "dem/mesh.h"
#include "measured/measured_csv.h"

namespace cofsweep::app {

Runner add_measured_command(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  CLI::App* c =
      app.add_subcommand("measured",
                         "Read a measured shear-test CSV (cofsweep-measured, docs/formats.md) and show what it\n"
                         "holds: metadata, tests and phases, stress ranges. Errors name the line.");
  c->add_option("csv", *path, "measured data (CSV)")->required();
  return [path] {
    const measured::MeasuredData d = measured::read_measured_csv(*path);
    std::cout << *path << ": cofsweep-measured version " << d.version << ", " << d.tests.size() << " runs, ";
    if (d.particle_diameter_m > 0) {
      std::cout << "particle diameter " << d.particle_diameter_m << " m\n";
    } else {
      std::cout << "no particle diameter (fit takes the config's)\n";
    }
    for (const auto& [key, value] : d.metadata) std::cout << "  " << key << ": " << value << "\n";
    for (const auto& key : d.unknown_metadata_keys)
      std::cout << "  note: metadata key '" << key << "' is not a known one (kept)\n";
    for (const auto& column : d.extra_columns) std::cout << "  note: extra column '" << column << "' (kept)\n";
    for (const auto& t : d.tests) {
      double s_lo = 1e300, s_hi = -1e300, t_max = -1e300;
      for (const auto& s : t.samples) {
        s_lo = std::min(s_lo, s.normal_stress_pa);
        s_hi = std::max(s_hi, s.normal_stress_pa);
        t_max = std::max(t_max, s.shear_stress_pa);
      }
      const std::string interval = t.interval < 0 ? "" : " interval " + std::to_string(t.interval);
      std::printf("  test %s%s%s%s: %zu samples, sigma %.1f .. %.1f Pa, max tau %.1f Pa\n", t.id.c_str(),
                  t.phase.empty() ? "" : " ", t.phase.c_str(), interval.c_str(), t.samples.size(), s_lo, s_hi, t_max);
    }
    return 0;
  };
}

Runner add_mesh_command(CLI::App& app) {
  struct Options {
    std::string path;
    double weld_m = 5e-10;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c =
      app.add_subcommand("mesh",
                         "Read an STL file (ASCII or binary) as cofsweep will: triangles, welded vertices, edges,\n"
                         "flat faces, the open rims (a cup may be open only at the top), the bounding box.");
  c->add_option("stl", o->path, "STL file")->required();
  c->add_option("--weld", o->weld_m, "vertices closer than this are one (m)")->capture_default_str();
  return [o] {
    const dem::TriangleSoup soup = config::read_stl(o->path);
    dem::TriangleMesh mesh = [&] {
      try {
        return dem::TriangleMesh(o->path, soup, o->weld_m);
      } catch (const std::invalid_argument& e) {
        throw InputError(o->path, 0, e.what());
      }
    }();
    dem::Vec3 lo, hi;
    mesh.bounds(lo, hi);
    std::printf("%s: %zu triangles, %zu vertices, %zu edges, %zu flat faces, %zu open edges\n", o->path.c_str(),
                mesh.triangle_count(), mesh.vertex_count(), mesh.edge_count(), mesh.plane_count(),
                mesh.boundary_edge_count());
    std::printf("  box x %.6g .. %.6g, y %.6g .. %.6g, z %.6g .. %.6g m\n", lo.x, hi.x, lo.y, hi.y, lo.z, hi.z);
    double z_lo = 1e300, z_hi = -1e300;
    for (const auto& e : mesh.boundary_edges()) {
      z_lo = std::min({z_lo, e[0].z, e[1].z});
      z_hi = std::max({z_hi, e[0].z, e[1].z});
    }
    if (mesh.boundary_edge_count() > 0) std::printf("  open edges between z = %.6g and %.6g m\n", z_lo, z_hi);
    return 0;
  };
}

}  // namespace cofsweep::app
