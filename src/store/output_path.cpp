#include "store/output_path.h"

#include <unistd.h>

#include <filesystem>

#include "common/input_error.h"

namespace cofsweep::store {

void check_output_path(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) throw InputError("output", 0, "the output path is empty");
  const fs::path parent = fs::path(path).parent_path();
  const fs::path folder = parent.empty() ? fs::path(".") : parent;
  std::error_code ec;
  if (!fs::exists(folder, ec))
    throw InputError(path, 0, "cannot write here: the folder '" + folder.string() + "' does not exist");
  if (!fs::is_directory(folder, ec))
    throw InputError(path, 0, "cannot write here: '" + folder.string() + "' is not a folder");
  if (::access(folder.c_str(), W_OK) != 0) {
    throw InputError(path, 0, "cannot write here: no permission to create files in '" + folder.string() + "'");
  }
  if (fs::is_directory(path, ec)) throw InputError(path, 0, "is a folder; give a file name");
}

}  // namespace cofsweep::store
