#include "app/summary_table.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "observe/grouping.h"
#include "observe/shear_curve.h"
#include "observe/statistics.h"
#include "store/archive.h"
#include "store/sweep_archive.h"

namespace cofsweep::app {

namespace {

double ratio(const store::CaseRow& r) { return observe::stress_ratio(r.tau_steady_pa, r.sigma_steady_pa); }

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Shortest text that reads back as the same double: full precision, and integers (seed,
// counts) without a fraction.
std::string csv_number(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : "nan";
}

// A quoted CSV field (RFC 4180): a quote inside is doubled.
std::string csv_text(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

void print_summary_csv(std::ostream& out, const std::string& path) {
  const store::ArchiveReader reader(path);
  const auto& columns = reader.layout().parameter_columns;
  out << "case_id,status";
  for (const auto& c : columns) out << "," << c;
  out << ",n_particles,steps,tau_peak_pa,tau_steady_pa,sigma_steady_pa,tau_over_sigma,force_ratio_steady,wall_s,"
         "steady,force_ratio_drift,force_ratio_drift_se,lid_drift_dp,inertial_number,message\n";
  for (const auto& r : reader.rows()) {
    // The case id quoted: it is text ("000042"), not the number 42.
    out << csv_text(r.case_id) << "," << store::status_name(r.status);
    for (std::size_t c = 0; c < columns.size(); ++c) {
      out << ","
          << (reader.layout().is_text(c) ? csv_text(c < r.texts.size() ? r.texts[c] : std::string())
                                         : csv_number(c < r.parameters.size() ? r.parameters[c] : 0.0));
    }
    out << "," << r.n_particles << "," << r.steps;
    for (double v : {r.tau_peak_pa, r.tau_steady_pa, r.sigma_steady_pa, ratio(r), r.force_ratio_steady, r.wall_s}) {
      out << "," << csv_number(v);
    }
    out << "," << (r.steady ? 1 : 0);
    for (double v : {r.force_ratio_drift, r.force_ratio_drift_se, r.lid_drift_dp, r.inertial_number}) {
      out << "," << csv_number(v);
    }
    out << "," << csv_text(r.message) << "\n";
  }
}

void print_summary_table(std::ostream& out, const std::string& path) {
  const store::ArchiveReader reader(path);
  const auto& columns = reader.layout().parameter_columns;
  const auto& rows = reader.rows();
  // The swept axes are the columns that vary; the seed is listed but not grouped on.
  // Text columns (a rolling model, ...) grouped by their names.
  const std::vector<std::vector<double>> values = store::parameter_keys(reader.layout(), rows);
  const std::vector<std::size_t> varying = observe::varying_columns(columns, values);
  std::size_t seed_column = columns.size();
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c] == "seed") seed_column = c;
  }
  std::size_t done = 0, failed = 0, running = 0;
  for (const auto& r : rows) {
    done += r.status == store::CaseStatus::Done;
    failed += r.status == store::CaseStatus::Failed;
    running += r.status == store::CaseStatus::Running;
  }
  out << path << ": " << rows.size() << " cases (" << done << " done, " << failed << " failed, " << running
      << " running, " << rows.size() - done - failed - running << " pending); " << reader.creator() << ", created "
      << reader.created_utc() << "\n";
  if (!varying.empty()) {
    out << "swept:";
    for (std::size_t c : varying) out << " " << columns[c];
    out << "\n";
  }
  char line[512];
  std::snprintf(line, sizeof line, "%-8s %-8s", "case", "status");
  out << line;
  for (std::size_t c : varying) {
    std::snprintf(line, sizeof line, " %12s", columns[c].c_str());
    out << line;
  }
  // F_s/F_n first: it needs no sheared area, while tau/sigma divides by an overlap that
  // shrinks as the rings separate (docs/physics.md section 6).
  // The drift of F_s/F_n across the steady window with its standard error, in %: a case
  // is not steady where it is shown to exceed 5 % (docs/physics.md section 5.3).
  std::snprintf(line, sizeof line, " %10s %9s %10s %10s %8s %8s %8s %12s %7s %8s\n", "seed", "particles", "tau_peak",
                "tau_steady", "sigma", "Fs/Fn", "tau/sig", "drift %", "steady", "wall_s");
  out << line;
  for (const observe::Group& group : observe::group_rows(values, varying)) {
    std::vector<double> ratios, tau_ratios;
    std::size_t unsteady = 0;
    for (const std::size_t member : group.members) {
      const store::CaseRow* r = &rows[member];
      std::snprintf(line, sizeof line, "%-8s %-8s", r->case_id.c_str(), store::status_name(r->status));
      out << line;
      for (std::size_t c : varying) {
        std::snprintf(line, sizeof line, " %12s", store::parameter_text(reader.layout(), *r, c).c_str());
        out << line;
      }
      const double seed = seed_column < columns.size() ? r->parameters[seed_column] : 0.0;
      if (r->status == store::CaseStatus::Done) {
        const std::string drift =
            std::isfinite(r->force_ratio_drift_se)
                ? fmt("%+.1f", 100 * r->force_ratio_drift) + "+-" + fmt("%.1f", 100 * r->force_ratio_drift_se)
                : fmt("%+.1f", 100 * r->force_ratio_drift);
        std::snprintf(line, sizeof line, " %10.0f %9lld %10.1f %10.1f %8.1f %8.4f %8.4f %12s %7s %8.1f\n", seed,
                      static_cast<long long>(r->n_particles), r->tau_peak_pa, r->tau_steady_pa, r->sigma_steady_pa,
                      r->force_ratio_steady, ratio(*r), drift.c_str(), r->steady ? "yes" : "NO", r->wall_s);
        ratios.push_back(r->force_ratio_steady);
        tau_ratios.push_back(ratio(*r));
        unsteady += !r->steady;
      } else {
        std::snprintf(line, sizeof line, " %10.0f\n", seed);
      }
      out << line;
    }
    if (ratios.size() > 1) {
      const observe::SampleStatistics s = observe::sample_statistics(ratios);
      const observe::SampleStatistics t = observe::sample_statistics(tau_ratios);
      out << "         mean over " << ratios.size() << " seeds: F_s/F_n " << fmt("%.4f", s.mean) << " +- "
          << fmt("%.4f", s.sd) << ", tau/sigma " << fmt("%.4f", t.mean) << " +- " << fmt("%.4f", t.sd)
          << (unsteady ? " (" + std::to_string(unsteady) + " not steady)" : std::string()) << "\n";
    }
  }
  for (const auto& r : rows) {
    if (r.status == store::CaseStatus::Failed) out << "failed " << r.case_id << ": " << r.message << "\n";
  }
  const std::size_t journaled = store::count_journal_records(path, rows);
  if (journaled > 0) {
    out << "note: " << journaled << " more results are in " << path
        << ".journal (left by a run that was killed); cofsweep run --resume applies them\n";
  }
}

}  // namespace cofsweep::app
