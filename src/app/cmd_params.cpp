// `cofsweep params`: the config schema, for people (table) and as a TOML template.
#include <CLI/CLI.hpp>

#include <iomanip>
#include <iostream>

#include "app/commands.h"
#include "config/schema.h"

namespace cofsweep::app {

Runner add_params_command(CLI::App& app) {
  auto as_toml = std::make_shared<bool>(false);
  CLI::App* c = app.add_subcommand("params",
                                   "List every config key with its short name (for --set), unit, default, allowed range\n"
                                   "and meaning; --toml prints a complete config with the defaults instead.");
  c->add_flag("--toml", *as_toml, "print the defaults as a TOML config");
  return [as_toml] {
    if (*as_toml) {
      std::cout << "# cofsweep case config with every key at its default (cofsweep params --toml)\n"
                << config::to_toml(shear::CaseParameters{});
      return 0;
    }
    for (const auto& s : config::case_schema()) {
      std::cout << s.key;
      if (!s.alias.empty()) std::cout << " (" << s.alias << ")";
      std::cout << "\n    " << s.type_name();
      if (!s.unit.empty() && s.unit != "1") std::cout << ", " << s.unit;
      std::cout << ", default " << s.default_text();
      if (s.type == config::ParamType::Real || s.type == config::ParamType::Integer) std::cout << ", range " << s.range.describe();
      std::cout << "\n    " << s.help << "\n";
    }
    return 0;
  };
}

}  // namespace cofsweep::app
