#include "app/cli.h"

#include <CLI/CLI.hpp>

#include <iostream>
#include <map>

#include "app/commands.h"
#include "common/input_error.h"
#include "shear/protocol.h"

#ifndef COFSWEEP_VERSION
#define COFSWEEP_VERSION "unknown"
#endif

namespace cofsweep::app {

int run_cli(int argc, char** argv, const RunHooks& hooks) {
  CLI::App app{
      "cofsweep: the coefficient of friction of a granular material from DEM simulations of a shear tester,\n"
      "fitted to measured shear-test data.\n\n"
      "  mpirun -n 3 --oversubscribe cofsweep run [SWEEP.toml]   a sweep (built-in quick default without one)\n"
      "  cofsweep case CONFIG.toml -o case.h5        one DEM shear test (no MPI needed)\n"
      "  cofsweep params                            every config key with unit, default, range and help\n"
      "  cofsweep summary archive.h5                table of the cases in an archive\n"
      "  cofsweep merge -o all.h5 shard*.h5         combine the archives of a job array\n"
      "  cofsweep plot archive.h5 [--measured x.csv] -o plot.svg   stress curves and steady values\n"
      "  cofsweep export-mesh [CONFIG.toml] -o DIR  the generated cell as STL files\n"
      "  cofsweep measured data.csv / mesh cup.stl   check an input file and show what it holds\n"
      "  cofsweep import EXPORT... -o measured.csv --particle-diameter D   RheoCompass exports as measured CSV\n"
      "  cofsweep locus measured.csv [--json FILE]  the yield locus of each preshear level\n",
      "cofsweep"};
  app.set_version_flag("--version", std::string("cofsweep ") + COFSWEEP_VERSION);
  app.require_subcommand(1);
  std::map<CLI::App*, Runner> runners;
  auto add_command = [&](Runner r) { runners[app.get_subcommands({}).back()] = std::move(r); };
  add_command(add_run_command(app, hooks));
  for (auto add : {add_case_command, add_summary_command, add_merge_command,
                   add_plot_command, add_params_command, add_export_mesh_command,
                   add_measured_command, add_mesh_command, add_import_command,
                   add_locus_command}) {
    add_command(add(app));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const InputError& e) {
      std::cerr << "cofsweep: error: " << e.what() << "\n";
      return 2;
    } catch (const shear::InvalidCase& e) {  // found only when the case starts (e.g. the fill does not fit)
      std::cerr << "cofsweep: error: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "cofsweep: error: " << e.what() << "\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace cofsweep::app
