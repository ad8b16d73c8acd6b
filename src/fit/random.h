// Reproducible randomness: std::mt19937_64 is specified bit for bit by the standard;
// the standard's distributions are not, so the conversion to [0, 1) is our own.
#pragma once

#include <cstdint>
#include <random>

namespace cofsweep::fit {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)

 private:
  std::mt19937_64 engine_;
};

// A seed from a base seed and a few counters (splitmix64 finaliser per word), so that
// every decision draws a stream of its own.
inline std::uint64_t mix_seed(std::uint64_t seed, std::initializer_list<std::uint64_t> words) {
  std::uint64_t h = seed;
  for (const std::uint64_t w : words) {
    h += 0x9e3779b97f4a7c15ULL + w;
    h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ULL;
    h = (h ^ (h >> 27)) * 0x94d049bb133111ebULL;
    h ^= h >> 31;
  }
  return h;
}

}  // namespace cofsweep::fit
