// `cofsweep summary`: the cases of an archive as a table (or CSV).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "io/archive.h"

namespace cofsweep::app {

namespace {

struct SummaryOptions {
  std::string archive;
  bool csv = false;
};

int run_summary(const SummaryOptions& o) {
  const io::ArchiveReader reader(o.archive);
  const auto& columns = reader.layout().parameter_columns;
  const auto& rows = reader.rows();
  if (o.csv) {
    std::cout << "case_id,status";
    for (const auto& c : columns) std::cout << "," << c;
    std::cout << ",n_particles,steps,tau_peak_pa,tau_steady_pa,sigma_steady_pa,tau_over_sigma,force_ratio_steady,wall_s,"
                 "message\n";
    for (const auto& r : rows) {
      std::cout << r.case_id << "," << io::status_name(r.status);
      for (double v : r.parameters) std::cout << "," << v;
      const double ratio = r.sigma_steady_pa != 0 ? r.tau_steady_pa / r.sigma_steady_pa : 0.0;
      std::cout << "," << r.n_particles << "," << r.steps << "," << r.tau_peak_pa << "," << r.tau_steady_pa << ","
                << r.sigma_steady_pa << "," << ratio << "," << r.force_ratio_steady << "," << r.wall_s << ",\""
                << r.message << "\"\n";
    }
    return 0;
  }
  std::cout << o.archive << ": " << rows.size() << " cases, " << reader.creator() << ", created " << reader.created_utc()
            << "\n";
  std::printf("%-8s %-8s", "case", "status");
  for (const auto& c : columns) std::printf(" %12s", c.c_str());
  std::printf(" %9s %10s %10s %10s %8s %8s\n", "particles", "tau_peak", "tau_steady", "sigma", "tau/sig", "wall_s");
  for (const auto& r : rows) {
    std::printf("%-8s %-8s", r.case_id.c_str(), io::status_name(r.status));
    for (double v : r.parameters) std::printf(" %12.6g", v);
    const double ratio = r.sigma_steady_pa != 0 ? r.tau_steady_pa / r.sigma_steady_pa : 0.0;
    std::printf(" %9lld %10.1f %10.1f %10.1f %8.4f %8.1f\n", static_cast<long long>(r.n_particles), r.tau_peak_pa,
                r.tau_steady_pa, r.sigma_steady_pa, ratio, r.wall_s);
  }
  for (const auto& r : rows) {
    if (r.status == io::CaseStatus::Failed) std::cout << "failed " << r.case_id << ": " << r.message << "\n";
  }
  return 0;
}

}  // namespace

Runner add_summary_command(CLI::App& app) {
  auto o = std::make_shared<SummaryOptions>();
  CLI::App* c = app.add_subcommand("summary", "Show the cases of an archive: parameters, status, results, wall time.");
  c->add_option("archive", o->archive, "archive (HDF5)")->required();
  c->add_flag("--csv", o->csv, "comma-separated output for scripts");
  return [o] { return run_summary(*o); };
}

}  // namespace cofsweep::app
