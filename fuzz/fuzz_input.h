// Shared by the libFuzzer targets: the readers take file names, so each input is written
// to a file in /dev/shm (memory) first.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace cofsweep::fuzz {

inline std::string write_input(const std::uint8_t* data, std::size_t size, const char* extension) {
  const std::string path = "/dev/shm/cofsweep-fuzz-" + std::to_string(::getpid()) + extension;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return path;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}

}  // namespace cofsweep::fuzz
