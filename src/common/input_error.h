// The one error type for bad user input (config, --set, measured CSV, STL, archive):
// it carries the file and line so that every message reads "file:line: what is wrong".
// The command line turns it into exit code 2 with nothing written.
#pragma once

#include <stdexcept>
#include <string>

namespace cofsweep {

class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, long line, const std::string& what)
      : std::runtime_error(compose(file, line, what)), file_(file), line_(line), reason_(what) {}

  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] long line() const { return line_; }  // 0: no line (whole file or a command-line value)
  [[nodiscard]] const std::string& reason() const { return reason_; }  // the message without file and line

 private:
  static std::string compose(const std::string& file, long line, const std::string& what) {
    // Appended piece by piece: GCC 12 warns (-Wrestrict) on chained operator+ here.
    std::string s = file;
    if (line > 0) s.append(":").append(std::to_string(line));
    if (s.empty()) return what;
    s.append(": ").append(what);
    return s;
  }
  std::string file_;
  long line_;
  std::string reason_;
};

}  // namespace cofsweep
