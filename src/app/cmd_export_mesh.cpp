// `cofsweep export-mesh`: the generated cell as STL, a starting point for own geometry.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>

#include "app/commands.h"
#include "common/input_error.h"
#include "config/case_config.h"
#include "config/stl.h"
#include "config/sweep_config.h"
#include "shear/cell_geometry.h"
#include "store/output_path.h"

namespace cofsweep::app {

namespace {

struct Options {
  std::string config;
  std::vector<std::string> overrides;
  std::string case_id;
  std::string directory = ".";
};

// The case whose cell is written: the config itself, or one case of a sweep config
// (the first unless --case names another). `note` says which, for a sweep.
shear::CaseParameters chosen_case(const Options& o, std::string& note) {
  if (o.config.empty() || !config::has_sweep_table(o.config)) {
    if (!o.case_id.empty())
      throw InputError("--case", 0,
                       "--case picks a case of a sweep config; " +
                           (o.config.empty() ? std::string("no config given") : o.config + " has no [sweep] table"));
    return config::load_case_config(o.config, o.overrides).parameters;
  }
  const config::SweepSpec spec = config::load_sweep_config(o.config, o.overrides);
  const std::vector<config::SweepCase> cases = config::expand_cases(spec);
  const std::string wanted = o.case_id.empty() ? cases.front().case_id : o.case_id;
  for (const auto& c : cases) {
    if (c.case_id != wanted) continue;
    bool cell_swept = false;
    for (const auto& axis : spec.axes)
      cell_swept |= axis.key == config::kCellDiameterDpAxis || axis.key.rfind("cell.", 0) == 0;
    for (const auto& assignment : spec.explicit_cases)
      for (const auto& [key, value] : assignment)
        cell_swept |= key == config::kCellDiameterDpAxis || key.rfind("cell.", 0) == 0;
    note = " (case " + wanted + " of sweep '" + spec.name + "'" +
           (cell_swept ? "; the cell differs between its cases, --case picks another" : "") + ")";
    return c.parameters;
  }
  throw InputError("--case", 0,
                   "no case '" + wanted + "' in sweep '" + spec.name + "' (" + cases.front().case_id + " .. " +
                       cases.back().case_id + ")");
}

int export_mesh(const Options& o) {
  std::string note;
  const shear::CaseParameters p = chosen_case(o, note);
  const shear::ShearCellGeometry& g = p.cell;
  std::error_code ec;
  std::filesystem::create_directories(o.directory, ec);
  if (ec) throw InputError(o.directory, 0, "cannot create the folder: " + ec.message());
  const std::filesystem::path dir(o.directory);
  store::check_output_path((dir / "bottom.stl").string());
  dem::TriangleSoup lid = shear::lid_triangles(g);
  for (auto& t : lid)
    for (auto& v : t) v.z += g.lid_start_height_m;
  config::write_stl_ascii((dir / "bottom.stl").string(), "bottom", shear::bottom_ring_triangles(g));
  config::write_stl_ascii((dir / "top.stl").string(), "top", shear::top_ring_triangles(g));
  config::write_stl_ascii((dir / "lid.stl").string(), "lid", lid);
  std::cout << "written " << (dir / "bottom.stl").string() << ", top.stl, lid.stl" << note << "\n";
  return 0;
}

}  // namespace

Runner add_export_mesh_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand(
      "export-mesh",
      "Write the generated shear cell of a config as bottom.stl, top.stl and lid.stl (ASCII),\n"
      "e.g. to modify it and use it through cell.bottom_stl, cell.top_stl, cell.lid_stl. A case config, or a\n"
      "sweep config (its first case, or the one --case names). Example: cofsweep export-mesh cof.toml -o meshes");
  c->add_option("config", o->config, "case or sweep config (TOML); without it the built-in default case")
      ->check(CLI::ExistingFile);
  add_set_option(*c, o->overrides, "override a parameter: key=value; repeat --set for more");
  c->add_option("--case", o->case_id, "with a sweep config: the case whose cell to write (default: the first)")
      ->type_name("ID");
  c->add_option("-o,--output-dir", o->directory, "folder for the STL files")->capture_default_str();
  return [o] { return export_mesh(*o); };
}

}  // namespace cofsweep::app
