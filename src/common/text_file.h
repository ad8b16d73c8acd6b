// Writing a text file so that no reader ever sees half of it.
#pragma once

#include <string>

namespace cofsweep {

// `text` into a temporary file beside `path`, then renamed over it (std::runtime_error
// naming `path` and the reason when either fails; the temporary file is removed).
void write_text_atomically(const std::string& path, const std::string& text);

}  // namespace cofsweep
