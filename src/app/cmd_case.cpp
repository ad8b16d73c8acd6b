// `cofsweep case`: one shear test, no MPI, written as a one-case archive.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <unistd.h>

#include "app/commands.h"
#include "app/report.h"
#include "config/sweep_config.h"
#include "store/archive.h"
#include "store/output_path.h"
#include "store/snapshots.h"
#include "config/case_config.h"
#include "common/input_error.h"

namespace cofsweep::app {

namespace {

struct CaseOptions {
  std::string config;
  std::vector<std::string> overrides;
  std::string output = "case.h5";
  bool force = false;
  bool quiet = false;
  bool snapshots = false;
  double snapshot_every_mm = 0;
};

int run_case(const CaseOptions& o) {
  const config::CaseConfig config = config::load_case_config(o.config, o.overrides);
  if (std::filesystem::exists(o.output) && !o.force) {
    throw InputError(o.output, 0, "exists already; use --force to replace it");
  }
  store::check_output_path(o.output);
  const std::string source = o.config.empty() ? "built-in default" : o.config;
  std::string config_text = "# cofsweep case, from " + source + "\n";
  for (const auto& s : o.overrides) config_text += "# --set " + s + "\n";
  config_text += config::to_toml(config.parameters);

  // Snapshots: the folder is made (and checked) before the case runs.
  std::optional<store::SnapshotWriter> snapshots;
  if (o.snapshots) {
    const std::string folder = store::snapshot_folder(o.output);
    store::prepare_snapshot_folder(folder);
    snapshots.emplace(folder, config::case_id(0));
  }

  ProgressPrinter progress("case", o.quiet);
  shear::CaseResult result;
  try {
    const auto report = [&](const shear::Progress& p) { progress.update(p); };
    result = snapshots ? shear::run_shear_test(config.parameters, report, snapshots->phase_hook(),
                                               snapshots->shear_watch(1e-3 * o.snapshot_every_mm))
                       : shear::run_shear_test(config.parameters, report);
  } catch (const shear::CaseFailure& e) {
    progress.finish();
    std::cerr << "cofsweep: case failed: " << e.what() << "\n";
    return 1;
  }
  progress.finish();

  // Written under a temporary name and renamed: a reader never sees half a file.
  const std::string partial = o.output + ".partial-" + std::to_string(::getpid());
  try {
    const store::ArchiveLayout layout = store::standard_layout();
    store::CaseRow row;
    row.case_id = config::case_id(0);
    store::set_parameters(row, layout, config.parameters);
    store::set_result_scalars(row, result);
    auto writer = store::ArchiveWriter::create(partial, config_text, layout, {row}, true);
    writer.write_case(0, row, config.parameters, result);
    writer.close();
    std::filesystem::rename(partial, o.output);
  } catch (...) {
    std::filesystem::remove(partial);
    throw;
  }
  print_case_report(std::cout, config::case_id(0), result);
  std::cout << "written " << o.output << "\n";
  if (snapshots) std::cout << "written " << snapshots->count() << " snapshots, " << snapshots->collection_path() << "\n";
  return 0;
}

}  // namespace

Runner add_case_command(CLI::App& app) {
  auto o = std::make_shared<CaseOptions>();
  CLI::App* c = app.add_subcommand(
      "case",
      "Run one DEM shear test (fill and settle, consolidate with the servo lid, shear) and write it as a\n"
      "one-case archive. Without CONFIG the built-in default (the LIGGGHTS reference cell) runs.\n"
      "Example: cofsweep case configs/liggghts-reference.toml --set mu=0.1 --set sigma_pre_pa=1000 -o a.h5");
  c->add_option("config", o->config, "case config (TOML); `cofsweep params` lists the keys")->check(CLI::ExistingFile);
  add_set_option(*c, o->overrides,
                 "override a parameter: key=value (full key or short name such as mu); repeat --set for more");
  c->add_option("-o,--output", o->output, "archive to write")->capture_default_str();
  c->add_flag("--force", o->force, "replace an existing output file");
  c->add_flag("-q,--quiet", o->quiet, "no progress on stderr");
  add_snapshot_options(*c, o->snapshots, o->snapshot_every_mm);
  return [o] { return run_case(*o); };
}

}  // namespace cofsweep::app
