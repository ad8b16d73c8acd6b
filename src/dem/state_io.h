// A binary stream of a simulation's state, for checkpoints: the state of a world (and of
// what drives it) written at one step and read back bit for bit, so that a run continued
// from it is the run that was never stopped. Values are stored as their bytes (the
// machine's own representation: a checkpoint is read back by the same build on the same
// kind of machine, not exchanged).
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace cofsweep::dem {

class StateWriter {
 public:
  template <class T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  template <class T>
  void put(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    put(static_cast<std::uint64_t>(values.size()));
    if (!values.empty()) bytes_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
  }
  void put_tag(const char (&tag)[5]) { bytes_.append(tag, 4); }  // marks a section
  [[nodiscard]] const std::string& bytes() const { return bytes_; }
  std::string take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

// Reads what a StateWriter wrote, in the same order; a short or mismatched stream
// throws std::runtime_error (a truncated or foreign checkpoint file).
class StateReader {
 public:
  explicit StateReader(const std::string& bytes) : bytes_(bytes) {}
  template <class T>
  void get(T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof value);
    std::memcpy(&value, bytes_.data() + at_, sizeof value);
    at_ += sizeof value;
  }
  template <class T>
  void get(std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    std::uint64_t n = 0;
    get(n);
    if (n > (bytes_.size() - at_) / (sizeof(T) ? sizeof(T) : 1))
      throw std::runtime_error("simulation state: truncated");
    values.resize(n);
    if (n > 0) std::memcpy(values.data(), bytes_.data() + at_, n * sizeof(T));  // data() may be null when empty
    at_ += n * sizeof(T);
  }
  void expect_tag(const char (&tag)[5]) {
    need(4);
    if (bytes_.compare(at_, 4, tag, 4) != 0) {
      throw std::runtime_error(std::string("simulation state: expected section '") + tag + "'");
    }
    at_ += 4;
  }
  [[nodiscard]] bool at_end() const { return at_ == bytes_.size(); }

 private:
  void need(std::size_t n) const {
    if (bytes_.size() - at_ < n) throw std::runtime_error("simulation state: truncated");
  }
  const std::string& bytes_;
  std::size_t at_ = 0;
};

// A fingerprint of the byte layout of the records a checkpoint stores as raw bytes: the
// size and alignment of each record type and the offset and size of each member, mixed
// (FNV-1a). Builds that lay the records out alike give the same number; a member added,
// removed, resized or moved changes it, and a checkpoint of another layout is not read
// back (shear/protocol.cpp: the case starts again). Not a hash of the source or of the
// git commit: a change of the code that keeps the layout keeps the number.
class LayoutFingerprint {
 public:
  template <class T>
  LayoutFingerprint& type() {
    return mix(sizeof(T)).mix(alignof(T));
  }
  LayoutFingerprint& member(std::size_t offset, std::size_t size) { return mix(offset).mix(size); }
  LayoutFingerprint& mix(std::uint64_t v) {
    for (int b = 0; b < 8; ++b) {
      hash_ ^= (v >> (8 * b)) & 0xffu;
      hash_ *= 0x100000001b3ull;
    }
    return *this;
  }
  [[nodiscard]] std::uint64_t value() const { return hash_; }

 private:
  std::uint64_t hash_ = 0xcbf29ce484222325ull;
};

}  // namespace cofsweep::dem
