// Output paths are checked before any work is done, so that a sweep or a case does not
// run for minutes to find at the end that its output cannot be written.
#pragma once

#include <string>

namespace cofsweep::store {

// Throws InputError naming `path` if its folder does not exist, is not a folder or is
// not writable, or if `path` itself is a folder.
void check_output_path(const std::string& path);

// For a write into `path` that failed: how much room its file system has, and whether
// that makes it full ("the disk holding 'DIR' is full: 12 kB free"), else "'DIR' has
// 3.2 GB free". Empty if that cannot be told.
std::string free_space_note(const std::string& path);

}  // namespace cofsweep::store
