// `cofsweep import`: Anton Paar RheoCompass exports into one cofsweep-measured CSV.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>
#include <set>

#include "app/commands.h"
#include "common/input_error.h"
#include "measured/measured_csv.h"
#include "measured/rheocompass.h"
#include "store/output_path.h"

namespace cofsweep::app {

Runner add_import_command(CLI::App& app) {
  struct Options {
    std::vector<std::string> exports;
    std::string output;
    double particle_diameter_m = 0.0;
    std::string name;
    bool force = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand(
      "import",
      "Convert Anton Paar RheoCompass exports of a powder shear cell into one cofsweep-measured CSV (version 3,\n"
      "docs/formats.md): interval exports (UTF-8 or UTF-16, tab-separated 'Interval and data points:' blocks) and\n"
      "'Yield locus function' analysis texts. One test per preshear level, every sample with its interval; the\n"
      "phase of an interval from the analysis that goes with the export (it names the export's test), otherwise\n"
      "from the interval pattern; an analysis alone gives its own points. An export of several tests gives each\n"
      "level a test '<Test>/level k'. NaN, 'infinite' or '-' where the instrument has no value: samples left out\n"
      "and counted, its results kept as 'none'. Provenance and the instrument's own results (with the bulk\n"
      "density) go into the metadata. The particle diameter is optional. Anything not understood: exit 2 naming\n"
      "file and line, nothing written.\n"
      "  Example: cofsweep import 'beads.csv' 'beads.txt' --particle-diameter 0.0005 -o beads-measured.csv\n"
      "  (docs/measured-data.md)");
  c->add_option("exports", o->exports, "interval exports and analysis texts")->required()->check(CLI::ExistingFile);
  c->add_option("-o,--output", o->output, "measured CSV to write")->required();
  c->add_option("--particle-diameter", o->particle_diameter_m,
                "particle diameter (m), which the exports do not hold; goes into the metadata. Optional: a yield\n"
                "locus does not need it; cofsweep fit then takes the config's particles.diameter_m")
      ->check(CLI::PositiveNumber);
  c->add_option("--name", o->name, "the data's name in the metadata (default: the export's test name)");
  c->add_flag("--force", o->force, "overwrite an existing output file");
  return [o] {
    if (!o->force && std::filesystem::exists(o->output)) {
      throw InputError(o->output, 0, "exists; --force to overwrite it");
    }
    store::check_output_path(o->output);
    const measured::MeasuredData data =
        measured::import_rheocompass(o->exports, measured::ImportOptions{o->particle_diameter_m, o->name});
    measured::write_measured_csv(o->output, data);
    std::set<std::string> levels;
    std::size_t preshear = 0, shear = 0, samples = 0;
    for (const auto& run : data.tests) {
      levels.insert(run.id);
      (run.phase == "preshear" ? preshear : shear) += 1;
      samples += run.samples.size();
    }
    std::cout << "written " << o->output << ": " << levels.size() << " preshear level(s), " << preshear
              << " preshear and " << shear << " shear-to-failure intervals, " << samples << " samples\n"
              << "  phases: " << data.metadata.at("phase_source") << "\n";
    if (const auto note = data.metadata.find("note"); note != data.metadata.end()) {
      std::cout << "  note: " << note->second << "\n";
    }
    return 0;
  };
}

}  // namespace cofsweep::app
