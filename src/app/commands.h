// The subcommands of the cofsweep command line. Each registers its options on a CLI11
// app and returns the function that runs it (exit code: 0 ok, 1 a case failed,
// 2 bad input).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "app/cli.h"
#include "ensemble/runner.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI
namespace boost::mpi {
class communicator;
}  // namespace boost::mpi
namespace cofsweep::plot {
struct PlotPanel;
}  // namespace cofsweep::plot

namespace cofsweep::app {

using Runner = std::function<int()>;

// `--set KEY=VALUE`, one assignment per occurrence, into `overrides`.
CLI::Option* add_set_option(CLI::App& command, std::vector<std::string>& overrides, const std::string& help);

// Runs `body` on every rank inside the MPI environment, ended with the launcher (a rank
// whose mpirun dies ends too): bad input is exit code 2, reported by rank 0; any other
// error ends the whole job (exit code 1), since the other ranks wait for this one.
int run_under_mpi(const std::function<int(const boost::mpi::communicator&)>& body);

// The options of an adaptive run (fit, diagnose): its archive and flags, the test hooks,
// and the case source (given on rank 0 only; null on the workers).
ensemble::RunOptions adaptive_run_options(const std::string& output, bool resume, bool force, bool quiet,
                                          const RunHooks& hooks, ensemble::CaseSource* source);

// `--snapshots` and `--snapshot-every-mm MM` (case and run; docs/formats.md, "Snapshots").
void add_snapshot_options(CLI::App& command, bool& snapshots, double& every_mm);

// The figures of a diagnosis (an archive's /diagnosis group; none without one): the
// standardized residuals of the base and the chosen model per feature, the measured and
// fitted stresses of both, and each screened candidate's step shift, scaled to its best
// against the base model's residuals (its signature against the misfit).
std::vector<plot::PlotPanel> diagnosis_panels(const std::string& archive, const std::string& prefix);

Runner add_case_command(CLI::App& app);
Runner add_params_command(CLI::App& app);
Runner add_summary_command(CLI::App& app);
Runner add_export_mesh_command(CLI::App& app);
Runner add_run_command(CLI::App& app, const RunHooks& hooks);
Runner add_fit_command(CLI::App& app, const RunHooks& hooks);
Runner add_diagnose_command(CLI::App& app, const RunHooks& hooks);
Runner add_merge_command(CLI::App& app);
Runner add_plot_command(CLI::App& app);
Runner add_measured_command(CLI::App& app);
Runner add_mesh_command(CLI::App& app);
Runner add_import_command(CLI::App& app);
Runner add_locus_command(CLI::App& app);
Runner add_export_measured_command(CLI::App& app);

}  // namespace cofsweep::app
