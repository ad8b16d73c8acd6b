#include "config/stl.h"
#include "test_files.h"

#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <string_view>

#include "dem/mesh.h"
#include "common/input_error.h"

namespace {

namespace fs = std::filesystem;
using cofsweep::dem::TriangleMesh;
using cofsweep::dem::TriangleSoup;
using cofsweep::dem::Vec3;
using cofsweep::InputError;
using cofsweep::config::read_stl;
using cofsweep::config::write_stl_ascii;

using Triangle = std::array<Vec3, 3>;

// Edges used by exactly one triangle once corners within the tolerance are welded (what
// `cofsweep inspect` reports for a mesh).
std::size_t open_edges(const TriangleSoup& triangles, double weld_tolerance_m) {
  return TriangleMesh("test", triangles, weld_tolerance_m).boundary_edge_count();
}

class StlTest : public ::testing::Test {
 protected:

  std::string write(const std::string& name, const std::string& bytes) const { return dir_.write(name, bytes); }

  // Reads `path` expecting an InputError on `line` whose message names the file and
  // line and contains every one of `words`.
  static void expect_error(const std::string& path, long line, std::initializer_list<std::string_view> words) {
    try {
      read_stl(path);
      ADD_FAILURE() << path << ": expected an InputError";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_EQ(e.line(), line) << message;
      EXPECT_EQ(e.file(), path);
      const std::string prefix = path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": ";
      EXPECT_EQ(message.rfind(prefix, 0), 0U) << "message does not start with '" << prefix << "': " << message;
      for (const std::string_view w : words) {
        EXPECT_NE(message.find(w), std::string::npos) << "'" << w << "' missing from: " << message;
      }
    }
  }

  cofsweep::test::TempDir dir_;
};

void append_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFFU);
}
void append_float(std::string& out, float v) { append_u32(out, std::bit_cast<std::uint32_t>(v)); }

struct FloatTriangle {
  std::array<float, 9> corners;  // x0 y0 z0 x1 y1 z1 x2 y2 z2
};

std::string binary_stl(const std::string& header_text, std::uint32_t stated_count,
                       const std::vector<FloatTriangle>& facets, float normal_component = 0.0F,
                       std::uint16_t attribute = 0) {
  std::string out = header_text.substr(0, 80);
  out.resize(80, '\0');
  append_u32(out, stated_count);
  for (const auto& f : facets) {
    for (int k = 0; k < 3; ++k) append_float(out, normal_component);
    for (const float c : f.corners) append_float(out, c);
    out += static_cast<char>(attribute & 0xFFU);
    out += static_cast<char>(attribute >> 8);
  }
  return out;
}

std::string facet_text(const Triangle& t) {
  std::string s = "  facet normal 0 0 1\n    outer loop\n";
  for (const Vec3& p : t) {
    s += "      vertex " + std::to_string(p.x) + " " + std::to_string(p.y) + " " + std::to_string(p.z) + "\n";
  }
  return s + "    endloop\n  endfacet\n";
}

// The cube [0, size_m]^3 as 12 outward-facing triangles.
TriangleSoup cube(double size_m) {
  auto p = [size_m](int x, int y, int z) { return Vec3(x * size_m, y * size_m, z * size_m); };
  const std::array<std::array<Vec3, 4>, 6> quads = {{
      {p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0)},  // z = 0
      {p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1)},  // z = 1
      {p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1)},  // y = 0
      {p(0, 1, 0), p(0, 1, 1), p(1, 1, 1), p(1, 1, 0)},  // y = 1
      {p(0, 0, 0), p(0, 0, 1), p(0, 1, 1), p(0, 1, 0)},  // x = 0
      {p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1)},  // x = 1
  }};
  TriangleSoup soup;
  for (const auto& q : quads) {
    soup.push_back({q[0], q[1], q[2]});
    soup.push_back({q[0], q[2], q[3]});
  }
  return soup;
}

void expect_same_point(const Vec3& actual, double x, double y, double z) {
  EXPECT_EQ(actual.x, x);
  EXPECT_EQ(actual.y, y);
  EXPECT_EQ(actual.z, z);
}

TEST_F(StlTest, ReadsBinaryEvenWhenTheHeaderStartsWithSolid) {
  const std::vector<FloatTriangle> facets = {
      {{0.0F, 0.0F, 0.0F, 1.0F, 0.0F, 0.0F, 0.0F, 1.0F, 0.0F}},
      {{0.5F, -0.25F, 2.0F, 1.5F, 0.75F, 2.0F, -1.25F, 0.125F, 3.0F}},
  };
  // NaN normals and a non-zero attribute must be ignored.
  const std::string path = write("two.stl", binary_stl("solid exported by some CAD tool", 2, facets,
                                                       std::numeric_limits<float>::quiet_NaN(), 0xBEEF));
  const TriangleSoup soup = read_stl(path);
  ASSERT_EQ(soup.size(), 2U);
  expect_same_point(soup[0][0], 0.0, 0.0, 0.0);
  expect_same_point(soup[0][1], 1.0, 0.0, 0.0);
  expect_same_point(soup[0][2], 0.0, 1.0, 0.0);
  expect_same_point(soup[1][0], 0.5, -0.25, 2.0);
  expect_same_point(soup[1][1], 1.5, 0.75, 2.0);
  expect_same_point(soup[1][2], -1.25, 0.125, 3.0);
}

TEST_F(StlTest, ReadsAsciiFacets) {
  const std::string path = write("two.stl",
                                 "solid two facets\r\n"
                                 "facet normal 0 0 1\r\n"
                                 "  outer loop\r\n"
                                 "    vertex 0 0 0\r\n"
                                 "    vertex 1e-3 0 0\r\n"
                                 "    vertex 0 +2.5e-3 -0.5\r\n"
                                 "  endloop\r\n"
                                 "endfacet\r\n"
                                 "facet normal nan nan nan\n"
                                 "outer loop vertex 1 2 3 vertex 4 5 6 vertex 7 8 10 endloop endfacet\n"
                                 "endsolid two facets\n");
  const TriangleSoup soup = read_stl(path);
  ASSERT_EQ(soup.size(), 2U);
  expect_same_point(soup[0][0], 0.0, 0.0, 0.0);
  expect_same_point(soup[0][1], 1e-3, 0.0, 0.0);
  expect_same_point(soup[0][2], 0.0, 2.5e-3, -0.5);
  expect_same_point(soup[1][0], 1.0, 2.0, 3.0);
  expect_same_point(soup[1][1], 4.0, 5.0, 6.0);
  expect_same_point(soup[1][2], 7.0, 8.0, 10.0);
}

TEST_F(StlTest, ReadsUppercaseKeywordsAndConcatenatedSolids) {
  const Triangle a = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  const Triangle b = {Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 1, 1)};
  const std::string path = write("upper.stl",
                                 "\xEF\xBB\xBFSOLID A\nFACET NORMAL 0 0 1\nOUTER LOOP\nVERTEX 0 0 0\nVERTEX 1 0 0\n"
                                 "VERTEX 0 1 0\nENDLOOP\nENDFACET\nENDSOLID A\nsolid b\n" +
                                     facet_text(b) + "endsolid b\n");
  const TriangleSoup soup = read_stl(path);
  ASSERT_EQ(soup.size(), 2U);
  expect_same_point(soup[0][1], a[1].x, a[1].y, a[1].z);
  expect_same_point(soup[1][0], b[0].x, b[0].y, b[0].z);
}

TEST_F(StlTest, AsciiRoundTripIsExactAndTheCubeIsClosed) {
  TriangleSoup original = cube(0.1);
  original[3][1].x = 0.1 / 3.0;  // a value with all 17 digits, to check the round trip
  const std::string path = (dir_ / "cube.stl").string();
  write_stl_ascii(path, "cube", original);
  const TriangleSoup soup = read_stl(path);
  ASSERT_EQ(soup.size(), 12U);
  for (std::size_t t = 0; t < soup.size(); ++t)
    for (int v = 0; v < 3; ++v) expect_same_point(soup[t][v], original[t][v].x, original[t][v].y, original[t][v].z);

  const TriangleSoup closed = cube(0.1);
  EXPECT_EQ(open_edges(closed, 1e-9), 0U);
  TriangleSoup open = closed;
  open.erase(open.begin() + 5);
  EXPECT_EQ(open_edges(open, 1e-9), 3U);

  const std::string open_path = (dir_ / "open.stl").string();
  write_stl_ascii(open_path, "open cube", open);
  EXPECT_EQ(open_edges(read_stl(open_path), 1e-9), 3U);
}

TEST_F(StlTest, OpenEdgesWeldCornersWithinTheTolerance) {
  TriangleSoup noisy = cube(0.01);
  std::mt19937 generator(42);
  std::uniform_real_distribution<double> noise_m(-1e-9, 1e-9);
  for (auto& t : noisy)
    for (Vec3& p : t) p += Vec3(noise_m(generator), noise_m(generator), noise_m(generator));
  EXPECT_EQ(open_edges(noisy, 1e-6), 0U);
  EXPECT_EQ(open_edges(noisy, 1e-13), 36U);  // nothing welds: every edge is open

  const TriangleSoup one = {{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}};
  EXPECT_EQ(open_edges(one, 1e-9), 3U);
  const TriangleSoup two = {{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)},
                            {Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)}};
  EXPECT_EQ(open_edges(two, 1e-9), 4U);
  EXPECT_THROW(open_edges(one, 0.0), std::invalid_argument);
  EXPECT_THROW(open_edges(one, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

TEST_F(StlTest, RejectsMissingFileAndDirectory) {
  expect_error((dir_ / "no-such.stl").string(), 0, {"cannot open file"});
  expect_error(dir_.string(), 0, {"is a directory"});
}

TEST_F(StlTest, RejectsEmptyFile) { expect_error(write("empty.stl", ""), 0, {"empty file"}); }

TEST_F(StlTest, RejectsTruncatedBinaryNamingBothSizes) {
  const std::vector<FloatTriangle> facets = {{{0, 0, 0, 1, 0, 0, 0, 1, 0}}, {{0, 0, 1, 1, 0, 1, 0, 1, 1}}};
  std::string bytes = binary_stl("binary", 2, facets);
  ASSERT_EQ(bytes.size(), 184U);
  bytes.resize(150);
  expect_error(write("truncated.stl", bytes), 0, {"truncated", "states 2 triangles", "184 bytes", "has 150 bytes"});

  // A binary header that starts with "solid" must still be reported as truncated binary.
  std::string solid_bytes = binary_stl("solid part", 3, facets);
  expect_error(write("truncated-solid.stl", solid_bytes), 0, {"truncated", "states 3 triangles", "234 bytes", "184"});
}

TEST_F(StlTest, RejectsShortFileThatIsNeitherFlavour) {
  expect_error(write("short.stl", "hello world\n"), 0, {"not an STL file", "12 bytes", "'solid'"});
}

TEST_F(StlTest, RejectsAsciiSyntaxErrorsWithTheLine) {
  expect_error(write("outer.stl",
                     "solid s\n"
                     "facet normal 0 0 1\n"
                     "outr loop\n"),
               3, {"expected keyword 'outer', got 'outr'"});
  expect_error(write("eof.stl", "solid s\n" + facet_text({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)})), 8,
               {"expected keyword 'facet' or 'endsolid', got end of file"});
  expect_error(write("four.stl",
                     "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                     "vertex 1 1 0\nendloop\nendfacet\nendsolid s\n"),
               7, {"expected keyword 'endloop', got 'vertex'"});
  expect_error(
      write("short-vertex.stl", "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\nvertex 0 1 0\n"), 6,
      {"facet 1, vertex 2: coordinate 'vertex' is not a number"});
  expect_error(write("after.stl",
                     "solid s\n" + facet_text({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}) + "endsolid s\ngarbage\n"),
               10, {"expected keyword 'solid' or end of file, got 'garbage'"});
  expect_error(write("normal.stl", "solid s\nfacet normal 0 zero 1\n"), 2,
               {"facet 1: normal component 'zero' is not a number"});
}

TEST_F(StlTest, RejectsBadAsciiCoordinates) {
  const std::string head = "solid s\n" + facet_text({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}) +
                           "facet normal 0 0 1\nouter loop\nvertex 0 0 0\n";  // facet 2 starts on line 9
  const std::string tail = "\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n";
  expect_error(write("abc.stl", head + "vertex 1 abc 0" + tail), 12,
               {"facet 2, vertex 2: coordinate 'abc'", "not a number"});
  expect_error(write("suffix.stl", head + "vertex 1.0x 0 0" + tail), 12, {"'1.0x' is not a number"});
  expect_error(write("inf.stl", head + "vertex 1 0 inf" + tail), 12,
               {"facet 2, vertex 2: coordinate 'inf' is not finite"});
  expect_error(write("nan.stl", head + "vertex nan 0 0" + tail), 12, {"'nan' is not finite"});
  expect_error(write("huge.stl", head + "vertex 1e999 0 0" + tail), 12, {"'1e999' is not finite"});
}

TEST_F(StlTest, RejectsDegenerateFacetsWithTheFacetNumber) {
  const std::string first = "solid s\n" + facet_text({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)});
  expect_error(write("equal.stl", first + facet_text({Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(1, 1, 1)}) + "endsolid s\n"),
               9, {"facet 2 is degenerate", "zero area", "corners 2 and 3 are equal"});
  expect_error(
      write("collinear.stl",
            "solid s\n" + facet_text({Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.2, 0.4, 0.6)}) + "endsolid s\n"),
      2, {"facet 1 is degenerate", "collinear"});

  const std::vector<FloatTriangle> binary_facets = {{{0, 0, 0, 1, 0, 0, 0, 1, 0}}, {{0, 0, 0, 1, 1, 1, 2, 2, 2}}};
  expect_error(write("collinear-binary.stl", binary_stl("binary", 2, binary_facets)), 0,
               {"facet 2 is degenerate", "collinear"});
  const std::vector<FloatTriangle> equal_facets = {{{5, 5, 5, 5, 5, 5, 0, 1, 0}}};
  expect_error(write("equal-binary.stl", binary_stl("binary", 1, equal_facets)), 0,
               {"facet 1 is degenerate", "corners 1 and 2 are equal"});
}

TEST_F(StlTest, RejectsNonFiniteBinaryCoordinate) {
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<FloatTriangle> facets = {{{0, 0, 0, 1, 0, 0, 0, 1, 0}}, {{0, 0, 0, 1, 0, 0, 0, inf, 0}}};
  expect_error(write("inf-binary.stl", binary_stl("binary", 2, facets)), 0, {"facet 2, vertex 3", "not finite"});
}

TEST_F(StlTest, RejectsZeroTriangles) {
  expect_error(write("none.stl", "solid nothing\nendsolid nothing\n"), 2, {"zero triangles"});
  expect_error(write("none-binary.stl", binary_stl("binary", 0, {})), 0, {"zero triangles"});
}

TEST_F(StlTest, WriteToMissingDirectoryThrowsInputError) {
  const std::string path = (dir_ / "no-such-dir" / "cube.stl").string();
  try {
    write_stl_ascii(path, "cube", cube(1.0));
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open file for writing"), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), path);
  }
}

}  // namespace
