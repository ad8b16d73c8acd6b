// `cofsweep summary`: the cases of an archive as a table (or CSV).
#include <CLI/CLI.hpp>

#include <iostream>

#include "app/commands.h"
#include "app/summary_table.h"

namespace cofsweep::app {

Runner add_summary_command(CLI::App& app) {
  struct Options {
    std::string archive;
    bool csv = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand(
      "summary",
      "Show the cases of an archive: the swept parameters, status, particles, tau_peak, tau_steady, sigma_steady,\n"
      "tau/sigma and wall time, grouped by the swept axes with the mean over seeds, failed cases with their reasons.\n"
      "Works on the archive of a killed run too.");
  c->add_option("archive", o->archive, "archive (HDF5)")->required();
  c->add_flag("--csv", o->csv, "every column, comma-separated, for scripts");
  return [o] {
    if (o->csv) print_summary_csv(std::cout, o->archive);
    else print_summary_table(std::cout, o->archive);
    return 0;
  };
}

}  // namespace cofsweep::app
