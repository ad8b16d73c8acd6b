// `cofsweep export-mesh`: the generated cell as STL, a starting point for own geometry.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>

#include "app/commands.h"
#include "shear/cell_geometry.h"
#include "config/case_config.h"
#include "config/stl.h"

namespace cofsweep::app {

Runner add_export_mesh_command(CLI::App& app) {
  struct Options {
    std::string config;
    std::vector<std::string> overrides;
    std::string directory = ".";
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand("export-mesh",
                                   "Write the generated shear cell of a config as bottom.stl, top.stl and lid.stl (ASCII),\n"
                                   "e.g. to modify it and use it through cell.bottom_stl, cell.top_stl, cell.lid_stl.");
  c->add_option("config", o->config, "case config (TOML)")->check(CLI::ExistingFile);
  c->add_option("--set", o->overrides, "override a parameter: key=value")->type_name("KEY=VALUE");
  c->add_option("-o,--output-dir", o->directory, "folder for the STL files")->capture_default_str();
  return [o] {
    const config::CaseConfig config = config::load_case_config(o->config, o->overrides);
    const shear::ShearCellGeometry& g = config.parameters.cell;
    std::filesystem::create_directories(o->directory);
    dem::TriangleSoup lid = shear::lid_triangles(g);
    for (auto& t : lid)
      for (auto& v : t) v.z += g.lid_start_height_m;
    const std::filesystem::path dir(o->directory);
    config::write_stl_ascii((dir / "bottom.stl").string(), "bottom", shear::bottom_ring_triangles(g));
    config::write_stl_ascii((dir / "top.stl").string(), "top", shear::top_ring_triangles(g));
    config::write_stl_ascii((dir / "lid.stl").string(), "lid", lid);
    std::cout << "written " << (dir / "bottom.stl").string() << ", top.stl, lid.stl\n";
    return 0;
  };
}

}  // namespace cofsweep::app
