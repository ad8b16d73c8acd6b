#include "config/stl.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "common/input_error.h"

namespace cofsweep::config {
namespace {

using dem::TriangleSoup;
using dem::Vec3;

constexpr std::size_t kBinaryHeaderBytes = 80;
constexpr std::size_t kBinaryPreambleBytes = 84;  // header + uint32 triangle count
constexpr std::size_t kBinaryFacetBytes = 50;     // 12 float32 + uint16 attribute

// A facet is degenerate when twice its area is below this fraction of its longest edge
// squared, i.e. its height is ~1e-10 of its length: collinear up to double rounding.
constexpr double kRelativeAreaTolerance = 1e-10;

std::string read_whole_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, 0, "is a directory, not an STL file");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw InputError(path, 0, std::string("cannot open file: ") + (err != 0 ? std::strerror(err) : "unknown error"));
  }
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path, 0, "cannot determine the file size");
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (!in.read(bytes.data(), size)) throw InputError(path, 0, "read error");
  return bytes;
}

std::uint32_t read_le32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

float read_le_float(const unsigned char* p) { return std::bit_cast<float>(read_le32(p)); }

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

bool equals_ignoring_case(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

bool same_point(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// Empty if fine, else why the facet has zero area.
std::string degeneracy_of(const std::array<Vec3, 3>& t) {
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    if (same_point(t[i], t[j])) {
      return "zero area: corners " + std::to_string(std::min(i, j) + 1) + " and " + std::to_string(std::max(i, j) + 1) +
             " are equal";
    }
  }
  const Vec3 e01 = t[1] - t[0], e02 = t[2] - t[0], e12 = t[2] - t[1];
  const double longest2 = std::max({norm2(e01), norm2(e02), norm2(e12)});
  if (!(norm(cross(e01, e02)) > kRelativeAreaTolerance * longest2)) return "zero area: the corners are collinear";
  return {};
}

// Binary float data is full of control bytes (zeros above all); an ASCII STL has none.
bool looks_like_text(std::string_view bytes) {
  return std::none_of(bytes.begin(), bytes.end(), [](char ch) {
    const auto c = static_cast<unsigned char>(ch);
    return c < 0x20 && !is_space(ch);
  });
}

std::string_view strip_bom(std::string_view s) { return s.starts_with("\xEF\xBB\xBF") ? s.substr(3) : s; }

bool starts_with_solid_keyword(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size() && is_space(text[i])) ++i;
  if (text.size() - i < 5 || !equals_ignoring_case(text.substr(i, 5), "solid")) return false;
  return text.size() - i == 5 || is_space(text[i + 5]);
}

TriangleSoup parse_binary(const std::string& path, std::string_view bytes) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::uint32_t count = read_le32(data + kBinaryHeaderBytes);
  if (count == 0) throw InputError(path, 0, "binary STL has zero triangles");
  TriangleSoup triangles;
  triangles.reserve(count);
  for (std::uint32_t f = 0; f < count; ++f) {
    // Skip the stored normal (12 bytes): the mesh recomputes it from the corners.
    const unsigned char* corner = data + kBinaryPreambleBytes + std::size_t{f} * kBinaryFacetBytes + 12;
    std::array<Vec3, 3> t;
    for (int v = 0; v < 3; ++v, corner += 12) {
      const float x = read_le_float(corner), y = read_le_float(corner + 4), z = read_le_float(corner + 8);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        throw InputError(path, 0,
                         "facet " + std::to_string(f + 1) + ", vertex " + std::to_string(v + 1) +
                             ": coordinate is not finite (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                             std::to_string(z) + ")");
      }
      t[v] = Vec3(x, y, z);
    }
    if (const std::string why = degeneracy_of(t); !why.empty()) {
      throw InputError(path, 0, "facet " + std::to_string(f + 1) + " is degenerate (" + why + ")");
    }
    triangles.push_back(t);
  }
  return triangles;
}

class AsciiStlParser {
 public:
  AsciiStlParser(const std::string& path, std::string_view text) : path_(path), text_(text) {}

  TriangleSoup parse() {
    TriangleSoup triangles;
    expect("solid");
    skip_rest_of_line();  // the solid's name
    for (;;) {
      const Token t = next();
      if (t.text.empty()) fail(t, "expected keyword 'facet' or 'endsolid'");
      if (equals_ignoring_case(t.text, "endsolid")) {
        skip_rest_of_line();
        const Token after = next();
        if (after.text.empty()) {
          if (triangles.empty()) throw InputError(path_, t.line, "ASCII STL has zero triangles");
          return triangles;
        }
        // Several solids in one file are concatenated into one soup.
        if (!equals_ignoring_case(after.text, "solid")) fail(after, "expected keyword 'solid' or end of file");
        skip_rest_of_line();
        continue;
      }
      if (!equals_ignoring_case(t.text, "facet")) fail(t, "expected keyword 'facet' or 'endsolid'");
      triangles.push_back(parse_facet(triangles.size() + 1, t.line));
    }
  }

 private:
  struct Token {
    std::string_view text;  // empty at end of input
    long line;
  };

  Token next() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    // End of input is reported on the last line that holds a token, not past the final newline.
    if (pos_ == text_.size()) return {{}, last_token_line_};
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    last_token_line_ = line_;
    return {text_.substr(start, pos_ - start), line_};
  }

  void skip_rest_of_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  }

  [[noreturn]] void fail(const Token& t, const std::string& expected) const {
    std::string got = "end of file";
    if (!t.text.empty()) {
      constexpr std::size_t kMaxShown = 40;
      got = "'" + std::string(t.text.substr(0, kMaxShown)) + (t.text.size() > kMaxShown ? "...'" : "'");
    }
    throw InputError(path_, t.line, expected + ", got " + got);
  }

  void expect(std::string_view keyword) {
    const Token t = next();
    if (!equals_ignoring_case(t.text, keyword)) fail(t, "expected keyword '" + std::string(keyword) + "'");
  }

  // A number token; non-finite values pass only if allow_non_finite (the ignored normal).
  double number(const std::string& what, bool allow_non_finite) {
    const Token t = next();
    if (t.text.empty()) fail(t, "expected " + what);
    std::string_view s = t.text;
    if (s.size() > 1 && s[0] == '+' && s[1] != '-') s.remove_prefix(1);
    double value = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    const std::string shown(t.text.substr(0, 40));
    if (end != s.data() + s.size() || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
      throw InputError(path_, t.line, what + " '" + shown + "' is not a number");
    }
    if (!allow_non_finite && (ec == std::errc::result_out_of_range || !std::isfinite(value))) {
      throw InputError(path_, t.line, what + " '" + shown + "' is not finite");
    }
    return value;
  }

  std::array<Vec3, 3> parse_facet(std::size_t facet_number, long facet_line) {
    const std::string facet = "facet " + std::to_string(facet_number);
    expect("normal");
    for (int k = 0; k < 3; ++k) number(facet + ": normal component", true);
    expect("outer");
    expect("loop");
    std::array<Vec3, 3> t;
    for (int v = 0; v < 3; ++v) {
      expect("vertex");
      const std::string what = facet + ", vertex " + std::to_string(v + 1) + ": coordinate";
      const double x = number(what, false);
      const double y = number(what, false);
      const double z = number(what, false);
      t[v] = Vec3(x, y, z);
    }
    expect("endloop");
    expect("endfacet");
    if (const std::string why = degeneracy_of(t); !why.empty()) {
      throw InputError(path_, facet_line, facet + " is degenerate (" + why + ")");
    }
    return t;
  }

  const std::string& path_;
  std::string_view text_;
  std::size_t pos_ = 0;
  long line_ = 1;
  long last_token_line_ = 1;
};

std::string format_double(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  return ec == std::errc() ? std::string(buf, end) : std::string("0");
}

std::string triangles_text(std::uint64_t n) { return std::to_string(n) + (n == 1 ? " triangle" : " triangles"); }

}  // namespace

TriangleSoup read_stl(const std::string& path) {
  const std::string bytes = read_whole_file(path);
  if (bytes.empty()) throw InputError(path, 0, "empty file");
  const std::size_t size = bytes.size();

  std::uint64_t stated_triangles = 0;
  std::uint64_t stated_bytes = 0;
  if (size >= kBinaryPreambleBytes) {
    stated_triangles = read_le32(reinterpret_cast<const unsigned char*>(bytes.data()) + kBinaryHeaderBytes);
    stated_bytes = kBinaryPreambleBytes + kBinaryFacetBytes * stated_triangles;
    if (stated_bytes == size) return parse_binary(path, bytes);
  }

  const std::string_view text = strip_bom(bytes);
  if (starts_with_solid_keyword(text) && looks_like_text(text)) return AsciiStlParser(path, text).parse();

  if (size >= kBinaryPreambleBytes) {
    const std::uint64_t whole = (size - kBinaryPreambleBytes) / kBinaryFacetBytes;
    throw InputError(path, 0,
                     "truncated or corrupt binary STL: the header states " + triangles_text(stated_triangles) +
                         " (84 + 50 * " + std::to_string(stated_triangles) + " = " + std::to_string(stated_bytes) +
                         " bytes) but the file has " + std::to_string(size) + " bytes (room for " +
                         triangles_text(whole) + ")");
  }
  throw InputError(path, 0,
                   "not an STL file: " + std::to_string(size) +
                       " bytes is shorter than the 84-byte binary header and the text does not start with 'solid'");
}

void write_stl_ascii(const std::string& path, const std::string& solid_name, const TriangleSoup& triangles) {
  std::string name = solid_name;
  std::replace_if(
      name.begin(), name.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');

  std::string out;
  out.reserve(64 + triangles.size() * 256);
  auto append_xyz = [&out](const Vec3& p) {
    out += format_double(p.x);
    out += ' ';
    out += format_double(p.y);
    out += ' ';
    out += format_double(p.z);
    out += '\n';
  };
  out += "solid " + name + "\n";
  for (const auto& t : triangles) {
    Vec3 n = cross(t[1] - t[0], t[2] - t[0]);
    const double length = norm(n);
    n = (length > 0.0 && std::isfinite(length)) ? n / length : Vec3();
    out += "  facet normal ";
    append_xyz(n);
    out += "    outer loop\n";
    for (const Vec3& p : t) {
      out += "      vertex ";
      append_xyz(p);
    }
    out += "    endloop\n  endfacet\n";
  }
  out += "endsolid " + name + "\n";

  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) {
    const int err = errno;
    throw InputError(path, 0,
                     std::string("cannot open file for writing: ") + (err != 0 ? std::strerror(err) : "unknown error"));
  }
  file.write(out.data(), static_cast<std::streamsize>(out.size()));
  file.close();
  if (!file) throw InputError(path, 0, "write error (disk full?)");
}

}  // namespace cofsweep::config
