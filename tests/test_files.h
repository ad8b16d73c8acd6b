// File and command helpers shared by the tests: one temporary folder per test, the
// whole content of a file, and running the cofsweep binary in a folder.
#pragma once

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cofsweep::test {

namespace fs = std::filesystem;

// The whole content of a file ("" if it cannot be read).
inline std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A folder of its own, <tmp>/cofsweep-<suite>-<test>-<pid> (or a given name), created
// empty and removed with everything in it at the end: tests that ctest runs side by
// side never share files.
class TempDir {
 public:
  TempDir() : TempDir(current_test_name()) {}
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() / ("cofsweep-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  [[nodiscard]] const fs::path& path() const { return path_; }
  [[nodiscard]] std::string string() const { return path_.string(); }
  [[nodiscard]] fs::path operator/(const std::string& name) const { return path_ / name; }
  // Writes `text` (bytes as they are) into the folder; returns the file's path.
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name, std::ios::binary) << text;
    return (path_ / name).string();
  }

 private:
  static std::string current_test_name() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "-" + info->name() : "tests";
    for (char& c : name) {
      if (c == '/') c = '_';  // parametrised tests
    }
    return name;
  }
  fs::path path_;
};

struct CommandResult {
  int exit_code;
  std::string out, err;
};

// Runs `binary args` through the shell in `dir`, stdout and stderr captured.
inline CommandResult run_in(const fs::path& dir, const std::string& binary, const std::string& args) {
  const std::string out = (dir / "stdout").string(), err = (dir / "stderr").string();
  const std::string command = "cd '" + dir.string() + "' && '" + binary + "' " + args + " >'" + out + "' 2>'" + err + "'";
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

#ifdef COFSWEEP_BINARY
// A test that runs the cofsweep command line in a folder of its own.
class CommandTest : public ::testing::Test {
 protected:
  CommandResult run(const std::string& args) const { return run_in(dir_.path(), COFSWEEP_BINARY, args); }
  std::string write(const std::string& name, const std::string& text) const { return dir_.write(name, text); }
  TempDir dir_;
};
#endif

}  // namespace cofsweep::test
