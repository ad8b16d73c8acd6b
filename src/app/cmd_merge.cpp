// `cofsweep merge`: the shard archives of a job array into one archive.
#include <CLI/CLI.hpp>

#include <iostream>

#include "app/commands.h"
#include "app/summary_table.h"
#include "store/archive.h"

namespace cofsweep::app {

Runner add_merge_command(CLI::App& app) {
  struct Options {
    std::vector<std::string> inputs;
    std::string output;
    bool force = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand("merge",
                                   "Combine the archives of the shards of one sweep (cofsweep run --shard K/N, e.g. a\n"
                                   "Slurm job array) into one archive. The shards must come from the same config.");
  c->add_option("inputs", o->inputs, "shard archives")->required()->check(CLI::ExistingFile);
  c->add_option("-o,--output", o->output, "merged archive")->required();
  c->add_flag("--force", o->force, "replace an existing output");
  return [o] {
    store::merge_archives(o->output, o->inputs, o->force);
    print_summary_table(std::cout, o->output);
    return 0;
  };
}

}  // namespace cofsweep::app
