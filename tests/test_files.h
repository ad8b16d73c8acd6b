// Small file helpers shared by the tests that run the cofsweep binary.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cofsweep::test {

// The whole content of a file ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace cofsweep::test
