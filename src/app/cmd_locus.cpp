// `cofsweep locus`: the yield locus of each preshear level of a measured file, as a table
// and as JSON (docs/formats.md, docs/measured-data.md).
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string_view>

#include "app/commands.h"
#include "common/input_error.h"
#include "common/text_file.h"
#include "measured/measured_csv.h"
#include "measured/rheocompass.h"
#include "observe/yield_locus.h"
#include "store/archive.h"
#include "store/output_path.h"

namespace cofsweep::app {
namespace {

// Shortest text that reads back as the same double; null for undefined.
std::string json_number(std::optional<double> v) {
  if (!v || !std::isfinite(*v)) return "null";
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, *v);
  return ec == std::errc() ? std::string(buf, end) : "null";
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

bool is_hdf5_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, sizeof magic);
  return in.gcount() == 8 && std::string(magic, 8) == "\x89HDF\r\n\x1a\n";
}

enum class InputKind { Measured, Archive, Instrument };

// By the content: HDF5's signature, a cofsweep-measured CSV's leading '#' metadata (the
// `# cofsweep-measured: N` magic; RheoCompass files never start with '#'), else a
// RheoCompass file (UTF-8 or UTF-16), whatever the names' extensions.
InputKind input_kind(const std::string& path) {
  if (is_hdf5_file(path)) return InputKind::Archive;
  std::ifstream in(path, std::ios::binary);
  std::string start(64, '\0');
  in.read(start.data(), static_cast<std::streamsize>(start.size()));
  start.resize(static_cast<std::size_t>(in.gcount()));
  std::string_view s = start;
  if (s.starts_with("\xEF\xBB\xBF")) s.remove_prefix(3);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n'))
    s.remove_prefix(1);
  const std::string_view first_line = s.substr(0, s.find('\n'));
  const bool csv_header = first_line.find("normal_stress_pa") != std::string_view::npos;  // a CSV without its magic
  return s.starts_with("#") || csv_header ? InputKind::Measured : InputKind::Instrument;
}

// The simulated cases of an archive that have shear-to-failure stages, one level each.
// Shear stresses are the annular-equivalent F_s/F_n times sigma (docs/fit.md,
// "Features"): the area-free force ratio of the translational cell, as a rotational
// tester measures tau/sigma on a constant area.
std::vector<observe::LevelLocus> simulated_loci(const std::string& path) {
  const store::ArchiveReader reader(path);
  std::vector<observe::LevelLocus> loci;
  for (const auto& row : reader.rows()) {
    if (row.status != store::CaseStatus::Done) continue;
    const auto points = reader.read_yield_points(row.case_id);
    if (points.empty()) continue;
    const observe::StressPoint preshear{row.sigma_steady_pa, row.force_ratio_steady * row.sigma_steady_pa};
    std::vector<observe::StressPoint> failure;
    for (const auto& y : points) failure.push_back({y.sigma_pa, y.force_ratio * y.sigma_pa});
    loci.push_back({row.case_id, observe::evaluate_yield_locus(preshear, failure)});
  }
  if (loci.empty()) throw InputError(path, 0, "no done case with shear-to-failure stages (failure.normal_stresses_pa)");
  return loci;
}

std::map<std::string, std::string> instrument_values(const measured::MeasuredData& data, const std::string& test);

// The instrument's own numbers of a level, null where it gives none (NaN, '-', "infinite" ff_c).
std::string instrument_json(const std::map<std::string, std::string>& values) {
  std::string out = "{";
  for (const auto& [key, text] : values) {
    if (key == "yield_points_pa") {  // "s:t,s:t": the yield points the instrument evaluated
      std::string pairs;
      std::size_t pos = 0;
      while (pos < text.size()) {
        const std::size_t comma = std::min(text.find(',', pos), text.size());
        const std::string item = text.substr(pos, comma - pos);
        const std::size_t colon = item.find(':');
        double sigma = 0, tau = 0;
        if (colon != std::string::npos) {
          std::from_chars(item.data(), item.data() + colon, sigma);
          std::from_chars(item.data() + colon + 1, item.data() + item.size(), tau);
          pairs += (pairs.empty() ? "[" : ", [") + json_number(sigma) + ", " + json_number(tau) + "]";
        }
        pos = comma + 1;
      }
      out += (out.size() == 1 ? "" : ", ") + json_string(key) + ": [" + pairs + "]";
      continue;
    }
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    const bool number = ec == std::errc() && end == text.data() + text.size() && std::isfinite(v);
    out += (out.size() == 1 ? "" : ", ") + json_string(key) + ": " + (number ? json_number(v) : "null");
  }
  return out + "}";
}

std::string loci_json(const measured::MeasuredData& data, const std::vector<observe::LevelLocus>& loci) {
  std::string out = "{\"levels\": [";
  for (std::size_t k = 0; k < loci.size(); ++k) {
    const observe::YieldLocus& l = loci[k].locus;
    const auto pre = l.preshear;
    out += k == 0 ? "\n" : ",\n";
    out += "  {\"test\": " + json_string(loci[k].test);
    out += ", \"sigma_pre_pa\": " + json_number(pre ? std::optional(pre->sigma_pa) : std::nullopt);
    out += ", \"tau_pre_pa\": " + json_number(pre ? std::optional(pre->tau_pa) : std::nullopt);
    out += ", \"points\": [";
    for (std::size_t i = 0; i < l.points.size(); ++i) {
      out += (i == 0 ? "[" : ", [") + json_number(l.points[i].sigma_pa) + ", " + json_number(l.points[i].tau_pa) + "]";
    }
    out += "], \"phi_lin_deg\": " + json_number(l.phi_lin_deg);
    out += ", \"cohesion_pa\": " + json_number(l.cohesion_pa);
    out += ", \"tensile_strength_pa\": " + json_number(l.tensile_strength_pa);
    out += ", \"sigma_c_pa\": " + json_number(l.sigma_c_pa);
    out += ", \"sigma_1_pa\": " + json_number(l.sigma_1_pa);
    out += ", \"ff_c\": " + json_number(l.ff_c);
    out += ", \"phi_e_deg\": " + json_number(l.phi_e_deg);
    out += ", \"phi_sf_deg\": " + json_number(l.phi_sf_deg);
    out += std::string(", \"intercept_clamped\": ") + (l.intercept_clamped ? "true" : "false");
    out += std::string(", \"circle_at_preshear_sigma\": ") + (l.circle_at_preshear_sigma ? "true" : "false");
    if (const auto instrument = instrument_values(data, loci[k].test); !instrument.empty()) {
      out += ", \"instrument\": " + instrument_json(instrument);
    }
    out += "}";
  }
  return out + "\n]}\n";
}

// "sigma_p_pa=8978 tau_p_pa=2921 ..." as `cofsweep import` keeps the instrument's results.
std::map<std::string, std::string> instrument_values(const measured::MeasuredData& data, const std::string& test) {
  std::map<std::string, std::string> values;
  const auto it = data.metadata.find("instrument_level_" + test);
  if (it == data.metadata.end()) return values;
  std::size_t pos = 0;
  const std::string& s = it->second;
  while (pos < s.size()) {
    const std::size_t space = std::min(s.find(' ', pos), s.size());
    const std::string item = s.substr(pos, space - pos);
    if (const std::size_t eq = item.find('='); eq != std::string::npos)
      values[item.substr(0, eq)] = item.substr(eq + 1);
    pos = space + 1;
  }
  return values;
}

std::string shown(std::optional<double> v, const char* format, const char* undefined = "-") {
  if (!v) return undefined;
  char buf[64];
  std::snprintf(buf, sizeof buf, format, *v);
  return buf;
}

void print_table(const std::string& path, const measured::MeasuredData& data,
                 const std::vector<observe::LevelLocus>& loci) {
  std::cout << path << ": " << loci.size() << " preshear level" << (loci.size() == 1 ? "" : "s") << "\n";
  for (std::size_t k = 0; k < loci.size(); ++k) {
    const observe::YieldLocus& l = loci[k].locus;
    const auto instrument = instrument_values(data, loci[k].test);
    const bool compare = !instrument.empty();
    std::cout << "\nlevel " << k + 1 << " (test " << loci[k].test << ")\n";
    std::printf("  %-22s %14s%s\n", "", "cofsweep", compare ? "      instrument" : "");
    auto row = [&](const char* label, const std::string& ours, const char* key) {
      std::string theirs;
      if (compare) {
        const auto it = instrument.find(key);
        theirs = it == instrument.end() ? "-" : it->second;
      }
      std::printf("  %-22s %14s%s%s\n", label, ours.c_str(), compare ? "  " : "",
                  compare ? (std::string(14 - std::min<std::size_t>(14, theirs.size()), ' ') + theirs).c_str() : "");
    };
    const auto pre = l.preshear;
    row("sigma_pre (Pa)", shown(pre ? std::optional(pre->sigma_pa) : std::nullopt, "%.1f", "no preshear"),
        "sigma_p_pa");
    row("tau_pre (Pa)", shown(pre ? std::optional(pre->tau_pa) : std::nullopt, "%.1f", "no preshear"), "tau_p_pa");
    row("phi_lin (deg)", shown(l.phi_lin_deg, "%.2f"), "phi_lin_deg");
    row(l.intercept_clamped ? "c (Pa, fit < 0)" : "c (Pa)", shown(l.cohesion_pa, "%.1f"), "c_pa");
    row("sigma_t (Pa)", shown(l.tensile_strength_pa, "%.1f"), "sigma_t_pa");
    row("sigma_c (Pa)", shown(l.sigma_c_pa, "%.1f"), "sigma_c_pa");
    row(l.circle_at_preshear_sigma ? "sigma_1 (Pa, tangent)" : "sigma_1 (Pa)", shown(l.sigma_1_pa, "%.1f"),
        "sigma_1_pa");
    row("ff_c", l.ff_c ? shown(l.ff_c, "%.2f") : (l.cohesion_pa && *l.cohesion_pa == 0.0 ? "infinite" : "-"), "ff_c");
    row("phi_e (deg)", shown(l.phi_e_deg, "%.2f"), "phi_e_deg");
    row("phi_sf (deg)", shown(l.phi_sf_deg, "%.2f"), "phi_sf_deg");
    // The bed the instrument measured the level on (cofsweep computes neither).
    if (instrument.contains("rho_b_kg_m3")) row("rho_b (kg/m3)", "-", "rho_b_kg_m3");
    if (instrument.contains("sample_height_m")) row("sample height (m)", "-", "sample_height_m");
    std::cout << "  shear-to-failure points (sigma_S, tau_y in Pa):";
    for (std::size_t i = 0; i < l.points.size(); ++i) {
      std::printf("%s(%.1f, %.1f)", i % 4 == 0 ? "\n    " : "  ", l.points[i].sigma_pa, l.points[i].tau_pa);
    }
    std::cout << (l.points.empty() ? " none\n" : "\n");
    if (const auto it = instrument.find("yield_points_pa"); it != instrument.end()) {
      std::string shown_points = it->second;
      for (char& ch : shown_points) ch = ch == ',' ? ' ' : ch;
      std::cout << "  the instrument's own yield points (sigma:tau in Pa): " << shown_points << "\n";
    }
  }
}

}  // namespace

Runner add_locus_command(CLI::App& app) {
  struct Options {
    std::vector<std::string> inputs;
    std::string json;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand(
      "locus",
      "The yield locus of each preshear level (each test) of a measured CSV, as shear testers evaluate it\n"
      "(Schulze; ASTM D6773) with the conventions that reproduce the RheoCompass 'Yield locus function':\n"
      "preshear point (mean of the preshear intervals' steady ends), failure points (largest shear stress of\n"
      "each shear-to-failure interval), least-squares locus phi_lin and c, sigma_t, sigma_c, the Mohr circle of\n"
      "steady flow (sigma_1, phi_e), ff_c and phi_sf. The instrument's own numbers, where the import kept them,\n"
      "are shown beside. '-' (JSON null): undefined.\n"
      "RheoCompass files (interval exports, analysis texts) are read directly, as cofsweep import reads them:\n"
      "  cofsweep locus export.csv analysis.txt\n"
      "On an archive, each done case with shear-to-failure stages (failure.normal_stresses_pa) is one level, its\n"
      "stresses the annular equivalent F_s/F_n x sigma.\n"
      "  Example: cofsweep locus beads-measured.csv --json beads-locus.json   (docs/measured-data.md)");
  c->add_option("measured", o->inputs,
                "measured data (CSV, cofsweep-measured version 1, 2 or 3), an archive whose cases ran shear to\n"
                "failure, or RheoCompass files as cofsweep import takes them (interval exports, analysis texts),\n"
                "read directly; told apart by their content, not their names")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--json", o->json, "also write the levels as JSON to this file (null where undefined)");
  return [o] {
    if (!o->json.empty()) store::check_output_path(o->json);
    const std::string& first = o->inputs.front();
    const InputKind kind = input_kind(first);
    if (kind != InputKind::Instrument && o->inputs.size() > 1) {
      throw InputError(o->inputs[1], 0,
                       std::string("a second input after ") +
                           (kind == InputKind::Archive ? "an archive" : "a measured CSV") + " " + first +
                           "; only RheoCompass files are read several at once");
    }
    for (const std::string& path : o->inputs) {
      if (kind == InputKind::Instrument && input_kind(path) != InputKind::Instrument) {
        throw InputError(path, 1, "a measured CSV or an archive among RheoCompass files; give it alone");
      }
    }
    const bool archive = kind == InputKind::Archive;
    const measured::MeasuredData data = kind == InputKind::Archive ? measured::MeasuredData{}
                                        : kind == InputKind::Measured
                                            ? measured::read_measured_csv(first)
                                            : measured::import_rheocompass(o->inputs, measured::ImportOptions{});
    const std::vector<observe::LevelLocus> loci = archive ? simulated_loci(first) : observe::yield_loci(data);
    if (!o->json.empty()) write_text_atomically(o->json, loci_json(data, loci));
    std::string shown_path = first;
    for (std::size_t k = 1; k < o->inputs.size(); ++k) shown_path += " + " + o->inputs[k];
    print_table(shown_path, data, loci);
    if (kind == InputKind::Instrument) {
      std::cout << "\n(read directly from the instrument's files; phases: " << data.metadata.at("phase_source")
                << ")\n";
      if (const auto note = data.metadata.find("note"); note != data.metadata.end()) {
        std::cout << "note: " << note->second << "\n";
      }
    }
    if (!o->json.empty()) std::cout << "\nwritten " << o->json << "\n";
    return 0;
  };
}

}  // namespace cofsweep::app
