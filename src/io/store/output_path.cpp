#include "store/output_path.h"

#include <sys/statvfs.h>
#include <unistd.h>

#include <cstdio>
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

std::string free_space_note(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path parent = fs::absolute(path, ec).parent_path();
  const std::string folder = parent.empty() ? std::string(".") : parent.string();
  struct statvfs fs_info {};
  if (::statvfs(folder.c_str(), &fs_info) != 0) return "";
  const double free_bytes = static_cast<double>(fs_info.f_bavail) * static_cast<double>(fs_info.f_frsize);
  char amount[32];
  if (free_bytes < 1e6)
    std::snprintf(amount, sizeof amount, "%.0f kB", free_bytes / 1e3);
  else if (free_bytes < 1e9)
    std::snprintf(amount, sizeof amount, "%.1f MB", free_bytes / 1e6);
  else
    std::snprintf(amount, sizeof amount, "%.1f GB", free_bytes / 1e9);
  // Full: less room than one more commit of a large case needs (an archive's metadata
  // grows in 1 MB blocks).
  constexpr double kFull = 16e6;
  return free_bytes < kFull ? "the disk holding '" + folder + "' is full: " + amount + " free"
                            : "'" + folder + "' has " + amount + " free";
}

}  // namespace cofsweep::store
