#include "common/edit_distance.h"
#include "app/cli.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <stdexcept>
#include <string_view>

#include "app/commands.h"
#include "common/input_error.h"
#include "dem/world.h"
#include "shear/protocol.h"

#ifndef COFSWEEP_VERSION
#define COFSWEEP_VERSION "unknown"
#endif

namespace cofsweep::app {

namespace {

constexpr const char* kExitCodes =
    "Exit codes: 0 done; 1 a case failed, or an output could not be written (disk full, ...);\n"
    "2 bad input (arguments, config, input files): nothing was run or written; 3 interrupted (SIGTERM, Ctrl-C):\n"
    "continue with --resume.";


// The first argument names the subcommand (the top level has flags only). A name that
// is none of them is refused here, with the nearest one, instead of CLI11's "A
// subcommand is required".
std::string unknown_command_message(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return {};
  const std::string given = argv[1];
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
  if (std::find(names.begin(), names.end(), given) != names.end()) return {};
  std::string nearest;
  std::size_t best = given.size() / 2 + 2;  // a near miss, not any word
  for (const auto& name : names) {
    const std::size_t d = name.rfind(given, 0) == 0 ? 1 : edit_distance(given, name);  // a prefix counts as near
    if (d < best) best = d, nearest = name;
  }
  std::string list;
  for (const auto& name : names) list += (list.empty() ? "" : ", ") + name;
  return "unknown command '" + given + "'" + (nearest.empty() ? "" : "; did you mean '" + nearest + "'?") +
         " (commands: " + list + ")";
}

// Everything printed to stdout must have arrived: `summary --csv > /dev/full` or a
// closed pipe is an error, not a silent success.
int checked_stdout(int code) {
  errno = 0;
  std::cout.flush();
  const bool failed = std::fflush(stdout) != 0 || std::ferror(stdout) || !std::cout;
  if (!failed) return code;
  const int err = errno;
  std::cerr << "cofsweep: error: cannot write to standard output" << (err ? std::string(": ") + std::strerror(err) : "")
            << "\n";
  return code == 0 ? 1 : code;
}

}  // namespace

ensemble::RunOptions adaptive_run_options(const std::string& output, bool resume, bool force, bool quiet,
                                          const RunHooks& hooks, ensemble::CaseSource* source) {
  ensemble::RunOptions options;
  options.output = output;
  options.resume = resume;
  options.force = force;
  options.quiet = quiet;
  options.execute = hooks.execute;
  options.commit_written = hooks.commit_written;
  options.source = source;
  return options;
}

void add_snapshot_options(CLI::App& command, bool& snapshots, double& every_mm) {
  CLI::Option* flag = command.add_flag(
      "--snapshots", snapshots,
      "also write ParaView snapshots of the particles and meshes at each phase's end: VTU files\n"
      "and a PVD per case in ARCHIVE-STEM.snapshots/ (open CASE_ID.pvd; docs/formats.md)");
  command.add_option("--snapshot-every-mm", every_mm, "with --snapshots: also one every MM mm of ring displacement during the shear")
      ->check(CLI::PositiveNumber)
      ->needs(flag)
      ->type_name("MM");
}

CLI::Option* add_set_option(CLI::App& command, std::vector<std::string>& overrides, const std::string& help) {
  // One KEY=VALUE per --set (repeat it for more): a list would swallow the config file
  // that follows it on the command line.
  return command.add_option("--set", overrides, help)
      ->allow_extra_args(false)
      ->option_text("KEY=VALUE");  // without CLI11's "..." of a list
}

int run_cli(int argc, char** argv, const RunHooks& hooks) {
  CLI::App app{
      "cofsweep: the coefficient of friction of a granular material from DEM simulations of a shear tester,\n"
      "fitted to measured shear-test data.\n\n"
      "  mpirun -n 3 --oversubscribe cofsweep run [SWEEP.toml]   a sweep (built-in quick default without one)\n"
      "  mpirun -n 3 --oversubscribe cofsweep fit --measured lab.csv --config CASE.toml -o fit.h5\n"
      "                                             fit mu (and more) to measured shear tests, with an interval\n"
      "  cofsweep case CONFIG.toml -o case.h5        one DEM shear test (no MPI needed)\n"
      "  cofsweep params                            every config key with unit, default, range and help\n"
      "  cofsweep summary archive.h5                table of the cases in an archive\n"
      "  cofsweep merge -o all.h5 shard*.h5         combine the archives of a job array\n"
      "  cofsweep plot archive.h5 [--measured x.csv] -o plot.svg   stress curves and steady values\n"
      "  cofsweep export-mesh [CONFIG.toml] -o DIR  the generated cell as STL files\n"
      "  cofsweep measured data.csv / mesh cup.stl   check an input file and show what it holds\n"
      "  cofsweep import EXPORT... -o measured.csv --particle-diameter D   RheoCompass exports as measured CSV\n"
      "  cofsweep locus measured.csv [--json FILE]  the yield locus of each preshear level (also of an archive)\n"
      "  cofsweep export-measured case.h5 -o m.csv  simulated cases as a measured file (--noise: synthetic truth)\n",
      "cofsweep"};
  // The contact loop's code path (dem/world.h): a wrong COFSWEEP_SIMD is bad input.
  const char* contact_loop = nullptr;
  try {
    contact_loop = dem::contact_loop_code_path();
  } catch (const std::invalid_argument& e) {
    std::cerr << "cofsweep: error: " << e.what() << "\n";
    return 2;
  }
  app.set_version_flag("-V,--version", std::string("cofsweep ") + COFSWEEP_VERSION + " (contact loop: " +
                                           contact_loop + "; COFSWEEP_SIMD=default forces the baseline)");
  app.require_subcommand(1);
  std::map<CLI::App*, Runner> runners;
  auto add_command = [&](Runner r) { runners[app.get_subcommands({}).back()] = std::move(r); };
  add_command(add_run_command(app, hooks));
  add_command(add_fit_command(app, hooks));
  add_command(add_diagnose_command(app, hooks));
  for (auto add : {add_case_command, add_summary_command, add_merge_command,
                   add_plot_command, add_params_command, add_export_mesh_command,
                   add_measured_command, add_mesh_command, add_import_command,
                   add_locus_command, add_export_measured_command}) {
    add_command(add(app));
  }
  app.footer(kExitCodes);  // after the subcommands, which would inherit it
  if (const std::string unknown = unknown_command_message(app, argc, argv); !unknown.empty()) {
    std::cerr << "cofsweep: error: " << unknown << "\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return checked_stdout(app.exit(e));
  } catch (const CLI::CallForAllHelp& e) {
    return checked_stdout(app.exit(e));
  } catch (const CLI::CallForVersion& e) {
    return checked_stdout(app.exit(e));
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return checked_stdout(run());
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
