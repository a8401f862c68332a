// Unusual but legitimate input, built in code: importer variants (OBJ line continuations, byte
// order marks and CR-only line ends, PLY triangle strips and their join triangles, capitalised
// or one-line ASCII STL, binary STL headers that say "solid") and meshes the builder must handle
// in reasonable time (a vertex of very high valence).
#include "common/corner_table.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "pm_test_util.h"
#include "temp_dir.h"

namespace pm {
namespace {

using test::TempDir;

// A binary STL of `count` triangles (each in the plane z = t) with the given 80-byte header.
std::string binary_stl(const std::string& header, uint32_t claimed, uint32_t count) {
  std::string s = header + std::string(80 - header.size(), ' ');
  s.append(reinterpret_cast<const char*>(&claimed), 4);
  for (uint32_t t = 0; t < count; ++t) {
    const float tri[12] = {0, 0, 1, 0, 0, float(t), 1, 0, float(t), 0, 1, float(t)};
    s.append(reinterpret_cast<const char*>(tri), sizeof tri);
    s.append(2, '\0');  // attribute byte count
  }
  return s;
}

// Two cones joined at their rims: apexes 0 and n + 1 of valence n, and an n-gon rim whose
// triangles are long thin slivers when n is large. Closed and manifold.
Mesh bicone(uint32_t n) {
  Mesh m;
  m.positions = {0, 0, 1};
  for (uint32_t i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    m.positions.insert(m.positions.end(), {float(std::cos(a)), float(std::sin(a)), 0});
  }
  m.positions.insert(m.positions.end(), {0, 0, -1});
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t a = 1 + i, b = 1 + (i + 1) % n;
    m.indices.insert(m.indices.end(), {0, a, b, n + 1, b, a});
  }
  return m;
}

// Twice the signed area of triangle t in the xy plane: its sign is its winding.
float winding_xy(const Mesh& m, uint32_t t) {
  const float* a = &m.positions[3 * m.indices[3 * t]];
  const float* b = &m.positions[3 * m.indices[3 * t + 1]];
  const float* c = &m.positions[3 * m.indices[3 * t + 2]];
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

// Six vertices zigzagging along x (bottom, top, bottom, ...), the natural order of one strip.
constexpr float kZigzag[6][3] = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {2, 0, 0}, {2, 1, 0}};

// One strip over the zigzag, then after a -1 a strip that opens with a repeated index: a
// degenerate triangle, kept for clean_mesh to drop and count, that counts for the alternation.
const std::vector<int64_t> kStrips = {0, 1, 2, 3, 4, 5, -1, 2, 2, 3, 4};
const std::vector<uint32_t> kStripTriangles = {0, 1, 2, 2, 1, 3, 2, 3, 4, 4, 3, 5,
                                               2, 2, 3, 3, 2, 4};

std::string ply_strip_header(const std::string& format, const std::string& index_type) {
  return "ply\nformat " + format +
         " 1.0\ncomment zipper output\nelement vertex 6\nproperty float x\nproperty float y\n"
         "property float z\nelement tristrips 1\nproperty list int " +
         index_type + " vertex_indices\nend_header\n";
}

std::string ascii_strip_ply(const std::vector<int64_t>& strip) {
  std::string s = ply_strip_header("ascii", "int");
  // Appended piece by piece: "x" + to_string() makes GCC 12 warn falsely (-Wrestrict).
  for (const auto& v : kZigzag) {
    for (float c : v) {
      s += std::to_string(int(c));
      s += ' ';
    }
    s += '\n';
  }
  s += std::to_string(strip.size());
  for (int64_t i : strip) {
    s += ' ';
    s += std::to_string(i);
  }
  return s + "\n";
}

// Appends the 4 bytes of v in the given byte order.
void put32(std::string* s, uint32_t v, bool big_endian) {
  for (int i = 0; i < 4; ++i) s->push_back(char(v >> (big_endian ? 24 - 8 * i : 8 * i)));
}

std::string binary_strip_ply(const std::vector<int64_t>& strip, bool big_endian, bool uint_list) {
  std::string s = ply_strip_header(big_endian ? "binary_big_endian" : "binary_little_endian",
                                   uint_list ? "uint" : "int");
  for (const auto& v : kZigzag) {
    for (float c : v) {
      uint32_t bits;
      std::memcpy(&bits, &c, 4);
      put32(&s, bits, big_endian);
    }
  }
  put32(&s, uint32_t(strip.size()), big_endian);
  for (int64_t i : strip) put32(&s, uint32_t(i), big_endian);  // -1 as 0xffffffff
  return s;
}

// ---- importers ----

TEST(MeshVarietyTest, ObjLineContinuationJoinsLines) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(
      dir.write("c.obj", "v 0 \\\n 0 0\r\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 \\  \r\n 3\nf 2 4 3\n"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}));
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
  // Errors after a continued line still name the right line.
  const Result<Mesh> bad = read_mesh(dir.write("d.obj", "v 0 0 \\\n0\nv 1 0 x\n"));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line 3"), std::string::npos) << bad.status().message();
  // A backslash inside a line is not a continuation.
  EXPECT_FALSE(read_mesh(dir.write("e.obj", "v 0 \\ 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")).is_ok());
}

TEST(MeshVarietyTest, ObjByteOrderMarkIsSkipped) {
  TempDir dir;
  // Read as part of the first keyword, the mark used to drop vertex 1 and shift every index.
  const Result<Mesh> r =
      read_mesh(dir.write("bom.obj", "\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2}));
}

TEST(MeshVarietyTest, AsciiStlKeywordsInCapitals) {
  TempDir dir;
  const std::string facet =
      "FACET NORMAL 0 0 1\n OUTER LOOP\n  VERTEX 0 0 0\n  VERTEX 1 0 0\n  VERTEX 0 1 0\n"
      " ENDLOOP\nENDFACET\n";
  for (const std::string& bom : {std::string(), std::string("\xEF\xBB\xBF")}) {
    const Result<Mesh> r =
        read_mesh(dir.write("u.stl", bom + "SOLID PART\n" + facet + facet + "ENDSOLID PART\n"));
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    EXPECT_EQ(r->face_count(), 2u);
    EXPECT_EQ(r->positions[3], 1.0f);
  }
}

TEST(MeshVarietyTest, ObjCrOnlyAndMixedLineEnds) {
  TempDir dir;
  const std::vector<float> square = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
  const std::vector<uint32_t> two = {0, 1, 2, 1, 3, 2};
  // Old Mac tools end lines with a lone CR; read as blanks, the file was one `v` line.
  const Result<Mesh> mac =
      read_mesh(dir.write("mac.obj", "v 0 0 0\rv 1 0 0\rv 0 1 0\rv 1 1 0\rf 1 2 3\rf 2 4 3\r"));
  ASSERT_TRUE(mac.is_ok()) << mac.status().message();
  EXPECT_EQ(mac->positions, square);
  EXPECT_EQ(mac->indices, two);
  // All three line ends in one file, and a continuation ended by a CR.
  const Result<Mesh> mixed = read_mesh(dir.write(
      "mixed.obj", "# x\r\nv 0 0 0\rv 1 0 0\nv 0 1 0\r\nv 1 1 0\rf 1 2 \\\r3\r\nf 2 4 3"));
  ASSERT_TRUE(mixed.is_ok()) << mixed.status().message();
  EXPECT_EQ(mixed->positions, square);
  EXPECT_EQ(mixed->indices, two);
  // Line numbers count "\r\n" once and a lone "\r" once.
  const Result<Mesh> bad =
      read_mesh(dir.write("bad.obj", "v 0 0 0\r\nv 1 0 0\rv 0 1 0\n\rv 0 1 x\r"));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line 5: bad vertex coordinate 'x'"), std::string::npos)
      << bad.status().message();
}

TEST(MeshVarietyTest, PlyHeaderWithCrLfAndCrOnlyBody) {
  TempDir dir;
  // An ASCII PLY written with CRLF header lines and CR-only data lines.
  std::string s =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\n"
      "property float y\r\nproperty float z\r\nelement face 1\r\n"
      "property list uchar int vertex_indices\r\nend_header\r\n"
      "0 0 0\r1 0 0\r0 1 0\r3 0 1 2\r";
  const Result<Mesh> r = read_mesh(dir.write("cr.ply", s));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2}));
  s.replace(s.find("1 0 0\r"), 5, "1 y 0");
  const Result<Mesh> bad = read_mesh(dir.write("bad.ply", s));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line 11: bad number 'y' in vertex 1"), std::string::npos)
      << bad.status().message();
}

TEST(MeshVarietyTest, PlyTriangleStripsKeepOneWinding) {
  TempDir dir;
  const Result<Mesh> one = read_mesh(dir.write("one.ply", ascii_strip_ply({0, 1, 2, 3, 4, 5})));
  ASSERT_TRUE(one.is_ok()) << one.status().message();
  ASSERT_EQ(one->face_count(), 4u);
  EXPECT_EQ(one->vertex_count(), 6u);
  EXPECT_EQ(one->positions[3 * 5], 2.0f);
  EXPECT_EQ(one->positions[3 * 5 + 1], 1.0f);
  // Without the flip on odd triangles, every other one would face the other way.
  for (uint32_t t = 0; t < 4; ++t) EXPECT_LT(winding_xy(*one, t), 0.0f) << "triangle " << t;
}

TEST(MeshVarietyTest, PlyTriangleStripsAsciiAndBinary) {
  TempDir dir;
  struct Case {
    std::string name, bytes;
  };
  const Case cases[] = {{"ascii", ascii_strip_ply(kStrips)},
                        {"le_int", binary_strip_ply(kStrips, false, false)},
                        {"le_uint", binary_strip_ply(kStrips, false, true)},
                        {"be_int", binary_strip_ply(kStrips, true, false)},
                        {"be_uint", binary_strip_ply(kStrips, true, true)}};
  for (const Case& c : cases) {
    const Result<Mesh> r = read_mesh(dir.write(c.name + ".ply", c.bytes));
    ASSERT_TRUE(r.is_ok()) << c.name << ": " << r.status().message();
    EXPECT_EQ(r->indices, kStripTriangles) << c.name;
    EXPECT_EQ(r->positions[3 * 3], 1.0f) << c.name;
    EXPECT_EQ(r->positions[3 * 3 + 1], 1.0f) << c.name;
    // The clean-up drops and counts the degenerate triangle; (3, 2, 4) repeats (2, 3, 4).
    CleanReport report;
    const Result<Mesh> cleaned = clean_mesh(*r, &report);
    ASSERT_TRUE(cleaned.is_ok()) << c.name << ": " << cleaned.status().message();
    EXPECT_EQ(report.input_faces, 6u) << c.name;
    EXPECT_EQ(report.degenerate_faces, 1u) << c.name;
    EXPECT_EQ(report.duplicate_faces, 1u) << c.name;
    EXPECT_EQ(report.output_faces, 4u) << c.name;
  }
  // Two list items: each starts a strip, as after a -1.
  std::string items = ascii_strip_ply({0, 1, 2, 3, 4, 5});
  items.replace(items.find("tristrips 1"), 11, "tristrips 2");
  items += "4 2 2 3 4\n";
  const Result<Mesh> two = read_mesh(dir.write("items.ply", items));
  ASSERT_TRUE(two.is_ok()) << two.status().message();
  EXPECT_EQ(two->indices, kStripTriangles);
  // Strips and faces in one file: both are kept.
  std::string both = ascii_strip_ply({0, 1, 2});
  both.replace(both.find("end_header"), 0,
               "element face 1\nproperty list uchar int vertex_indices\n");
  both += "3 3 4 5\n";
  const Result<Mesh> r = read_mesh(dir.write("both.ply", both));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
}

TEST(MeshVarietyTest, PlyTriangleStripJoinsReachTheCleanReport) {
  TempDir dir;
  // The zigzag as two strips, (0 1 2 3) and (2 3 4 5), joined into one by repeating the end of
  // the first and the start of the second: four join triangles with a repeated index.
  const std::vector<int64_t> joined = {0, 1, 2, 3, 3, 2, 2, 3, 4, 5};
  for (const auto& [name, bytes] :
       {std::pair{std::string("join.ply"), ascii_strip_ply(joined)},
        std::pair{std::string("join_be.ply"), binary_strip_ply(joined, true, false)}}) {
    const Result<Mesh> r = read_mesh(dir.write(name, bytes));
    ASSERT_TRUE(r.is_ok()) << name << ": " << r.status().message();
    // Every triangle of the strip is in the mesh, the join triangles included.
    EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 2, 1, 3, 2, 3, 3, 3, 3, 2, 3, 2, 2, 2,
                                                 2, 3, 2, 3, 4, 4, 3, 5}))
        << name;
    CleanReport report;
    const Result<Mesh> cleaned = clean_mesh(*r, &report);
    ASSERT_TRUE(cleaned.is_ok()) << name << ": " << cleaned.status().message();
    EXPECT_EQ(report.input_faces, 8u) << name;
    EXPECT_EQ(report.degenerate_faces, 4u) << name;
    EXPECT_EQ(report.duplicate_faces, 0u) << name;
    EXPECT_EQ(report.flipped_faces, 0u) << name;
    EXPECT_EQ(report.output_faces, 4u) << name;
    // What is left is the single strip's mesh, all in the winding of the first triangle.
    EXPECT_EQ(cleaned->indices, (std::vector<uint32_t>{0, 1, 2, 2, 1, 3, 2, 3, 4, 4, 3, 5}))
        << name;
    for (uint32_t t = 0; t < cleaned->face_count(); ++t) {
      EXPECT_LT(winding_xy(*cleaned, t), 0.0f) << name << " triangle " << t;
    }
  }
  // A strip of nothing but repeated indices imports, and the clean-up finds no face in it.
  const Result<Mesh> flat = read_mesh(dir.write("flat.ply", ascii_strip_ply({4, 4, 4, 4})));
  ASSERT_TRUE(flat.is_ok()) << flat.status().message();
  EXPECT_EQ(flat->face_count(), 2u);
  CleanReport report;
  EXPECT_FALSE(clean_mesh(*flat, &report).is_ok());
  EXPECT_EQ(report.degenerate_faces, 2u);
}

TEST(MeshVarietyTest, PlyTriangleStripBadIndexNamesFileAndElement) {
  TempDir dir;
  const auto expect_error = [&](const std::string& name, const std::string& bytes,
                                const std::string& text) {
    const std::string path = dir.write(name, bytes);
    const Result<Mesh> r = read_mesh(path);
    ASSERT_FALSE(r.is_ok()) << name;
    EXPECT_NE(r.status().message().find(path), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  };
  expect_error("big.ply", ascii_strip_ply({0, 1, 2, -1, 3, 6, 4}),
               "line 17: tristrips 0 has out-of-range vertex index 6 (the file has 6 vertices)");
  expect_error("neg.ply", ascii_strip_ply({0, 1, 2, -2}),
               "tristrips 0 has out-of-range vertex index -2");
  expect_error("neg.ply", ascii_strip_ply({0, 1, 2, -2}), "only -1, which ends a strip");
  // Binary: the byte offset of the bad index (header, 72 bytes of positions, count, 2 indices).
  const std::string le = binary_strip_ply({0, 1, 7}, false, false);
  expect_error(
      "big_le.ply", le,
      "at byte " + std::to_string(le.size() - 4) + ": tristrips 0 has out-of-range vertex index 7");
  expect_error("neg_be.ply", binary_strip_ply({0, -3, 1}, true, false),
               "tristrips 0 has out-of-range vertex index -3");
  // In a uint list only the bits of -1 end a strip; 2^32-2 is an index like any other.
  expect_error("uint.ply", binary_strip_ply({0, 1, 0xfffffffe}, false, true),
               "out-of-range vertex index 4294967294");
  // A list that claims more indices than the bytes left is truncated, not allocated.
  std::string lying = binary_strip_ply({0, 1, 2}, false, false);
  lying.replace(lying.size() - 16, 4, std::string("\xff\xff\xff\x7f", 4));
  expect_error("lying.ply", lying, "ends inside tristrips 0");
  // A strip element without an index list is an error, not an empty mesh.
  std::string no_list = ascii_strip_ply({0, 1, 2});
  no_list.replace(no_list.find("vertex_indices"), 14, "indices");
  expect_error("no_list.ply", no_list, "tristrips element has no 'vertex_indices'");
}

TEST(MeshVarietyTest, AsciiStlOnOneLineOrWrappedAnywhere) {
  TempDir dir;
  const std::string facet =
      "facet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 vertex 0 1 0 endloop endfacet ";
  const Result<Mesh> one = read_mesh(dir.write("one.stl", "solid x " + facet + "endsolid x"));
  ASSERT_TRUE(one.is_ok()) << one.status().message();
  EXPECT_EQ(one->face_count(), 1u);
  EXPECT_EQ(one->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  // Two solids on one line, with a name of several words.
  const Result<Mesh> two =
      read_mesh(dir.write("two.stl", "solid part one " + facet + "endsolid part one solid b " +
                                         facet + facet + "endsolid b\n"));
  ASSERT_TRUE(two.is_ok()) << two.status().message();
  EXPECT_EQ(two->face_count(), 3u);
  // Tokens wrapped anywhere, a facet without a normal, and CR-only line ends.
  const Result<Mesh> wrapped = read_mesh(dir.write(
      "wrapped.stl",
      "solid w\rfacet normal\r0 0\r1 outer\rloop vertex 0\r0 0 vertex 1 0 0\rvertex\r0\r2 0\r"
      "endloop endfacet\rfacet outer loop vertex 5 5 5 vertex 6 5 5 vertex 5 6 5 endloop\r"
      "endfacet\rendsolid w\r"));
  ASSERT_TRUE(wrapped.is_ok()) << wrapped.status().message();
  EXPECT_EQ(wrapped->face_count(), 2u);
  EXPECT_EQ(wrapped->positions[7], 2.0f);
  EXPECT_EQ(wrapped->positions[12], 6.0f);
  // Errors name the line of the bad token.
  const Result<Mesh> bad =
      read_mesh(dir.write("bad.stl",
                          "solid x facet normal 0 0 1 outer loop vertex 0 0 0\n"
                          "vertex 1 0 0 vertex\n0 q 0 endloop endfacet endsolid\n"));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line 3: bad vertex coordinate 'q'"), std::string::npos)
      << bad.status().message();
  const Result<Mesh> stray = read_mesh(dir.write("stray.stl", "solid x " + facet + "junk"));
  ASSERT_FALSE(stray.is_ok());
  EXPECT_NE(stray.status().message().find("line 1: unexpected 'junk'"), std::string::npos)
      << stray.status().message();
}

TEST(MeshVarietyTest, PlyHeaderOfLoneCarriageReturns) {
  TempDir dir;
  // The original PLY description ends header lines with CR. The body here starts with byte 0x0A
  // (vertex 0's x is the float with bits 0x0000000a), which must not be taken for a CRLF's LF.
  std::string s =
      "ply \rformat binary_little_endian 1.0\relement vertex 3\rproperty float x\r"
      "property float y\rproperty float z\relement face 1\r"
      "property list uchar int vertex_indices\rend_header\r";
  const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  for (int i = 0; i < 9; ++i) put32(&s, i == 0 ? 0x0a : std::bit_cast<uint32_t>(xyz[i]), false);
  s += char(3);
  for (uint32_t i : {0, 1, 2}) put32(&s, i, false);
  const Result<Mesh> r = read_mesh(dir.write("cr_bin.ply", s));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(std::bit_cast<uint32_t>(r->positions[0]), 0x0au);
  EXPECT_EQ(r->positions[3], 1.0f);
  EXPECT_EQ(r->positions[7], 1.0f);
}

TEST(MeshVarietyTest, ObjCommentAfterFaceCorners) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("c.obj",
                                             "v 0 0 0 # origin\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                             "f 1 2 3 # first\nf 2 4 3 #second\n"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2}));
  // Before the third corner, the comment leaves the face too small.
  const Result<Mesh> bad = read_mesh(dir.write("d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 #3\n"));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line 4: face 0 has 2 vertices"), std::string::npos)
      << bad.status().message();
}

TEST(MeshVarietyTest, AsciiStlPaddedWithNulsAndBadBytesQuotedSafely) {
  TempDir dir;
  const std::string solid =
      "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
      "endloop\nendfacet\nendsolid x\n";
  const Result<Mesh> padded = read_mesh(dir.write("pad.stl", solid + std::string(16, '\0')));
  ASSERT_TRUE(padded.is_ok()) << padded.status().message();
  EXPECT_EQ(padded->face_count(), 1u);
  EXPECT_EQ(padded->positions[3], 1.0f);
  // A stray control byte is shown escaped, not written raw to the log.
  const Result<Mesh> bad = read_mesh(dir.write("bad.stl", solid + "\x1b[2J\n"));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line 10: unexpected '\\x1b[2J'"), std::string::npos)
      << bad.status().message();
}

TEST(MeshVarietyTest, BinaryStlSayingSolidIsBinaryEvenIfSizeIsOff) {
  TempDir dir;
  // Padding after the triangles: read as binary, not as text (which found "no faces").
  const Result<Mesh> padded =
      read_mesh(dir.write("p.stl", binary_stl("solid exported", 2, 2) + std::string(3, '\0')));
  ASSERT_TRUE(padded.is_ok()) << padded.status().message();
  EXPECT_EQ(padded->face_count(), 2u);
  EXPECT_EQ(padded->positions[17], 1.0f);
  // Cut short: the error says so in binary terms.
  const std::string whole = binary_stl("solid exported", 5, 5);
  const Result<Mesh> cut = read_mesh(dir.write("c.stl", whole.substr(0, whole.size() - 20)));
  ASSERT_FALSE(cut.is_ok());
  EXPECT_NE(cut.status().message().find("claims 5 triangles"), std::string::npos)
      << cut.status().message();
}

// A writer that streams the triangles and cannot seek back leaves the count at 0: the count is
// then taken from the size, if whole triangles follow (as admesh does). This read as "no faces".
TEST(MeshVarietyTest, BinaryStlWithZeroCountTakesCountFromSize) {
  TempDir dir;
  for (const std::string header : {"streamed", "solid streamed"}) {
    const Result<Mesh> r = read_mesh(dir.write("z.stl", binary_stl(header, 0, 3)));
    ASSERT_TRUE(r.is_ok()) << header << ": " << r.status().message();
    EXPECT_EQ(r->face_count(), 3u);
    EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1,
                                                1, 0, 0, 2, 1, 0, 2, 0, 1, 2}));
  }
  // Not whole triangles after a count of 0, or no triangles at all: still no faces.
  for (const std::string& bytes : {binary_stl("x", 0, 3) + "\n", binary_stl("x", 0, 0)}) {
    const Result<Mesh> r = read_mesh(dir.write("n.stl", bytes));
    ASSERT_FALSE(r.is_ok());
    EXPECT_NE(r.status().message().find("no faces"), std::string::npos) << r.status().message();
  }
}

// Some writers leave out the `solid` line: a file that begins with `facet` is text. It was read
// as binary, and failed with a triangle count made of the text's bytes 80..83.
TEST(MeshVarietyTest, AsciiStlWithoutSolidLine) {
  TempDir dir;
  const std::string facet =
      "facet normal 0 0 1\n  outer loop\n    vertex 0 0 0\n    vertex 1 0 0\n"
      "    vertex 0 1 0\n  endloop\nendfacet\n";
  for (const std::string prefix : {"", "\n  ", "\xEF\xBB\xBF", "FACET"}) {
    // "FACET": the first keyword in capitals, as some CAD tools write it.
    const std::string text =
        prefix == "FACET" ? prefix + facet.substr(5) + facet : prefix + facet + facet;
    const Result<Mesh> r = read_mesh(dir.write("nosolid.stl", text));
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    EXPECT_EQ(r->face_count(), 2u);
    EXPECT_EQ(r->positions[3], 1.0f);
  }
  // A word that only begins with "facet" is no keyword: binary, and too short for its count.
  const Result<Mesh> word = read_mesh(dir.write("word.stl", "facetious " + facet + facet));
  ASSERT_FALSE(word.is_ok());
  EXPECT_NE(word.status().message().find("binary STL"), std::string::npos)
      << word.status().message();
}

// ---- high valence ----

TEST(MeshVarietyTest, OppositesOfHighValenceFanAreFoundQuickly) {
  const Mesh m = bicone(100000);
  std::vector<uint32_t> opposite;
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(build_opposites(m.indices, m.vertex_count(), opposite));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // Scanning the apexes' 100000 half-edges for each of their edges took minutes.
  EXPECT_LT(seconds, 10.0);
  for (uint32_t c = 0; c < opposite.size(); ++c) {
    ASSERT_NE(opposite[c], kInvalidIndex) << c;  // closed
    ASSERT_EQ(opposite[opposite[c]], c);
    ASSERT_EQ(m.indices[next_corner(c)], m.indices[prev_corner(opposite[c])]);
  }
  // A repeated directed edge at the apex (in a searched, not scanned, group) is still refused.
  std::vector<uint32_t> twice = m.indices;
  twice.insert(twice.end(), {0, 1, 2});
  EXPECT_FALSE(build_opposites(twice, m.vertex_count(), opposite));
}

TEST(MeshVarietyTest, FanOfSliversSimplifiesAndReconstructs) {
  // Each rim collapse leaves slivers a little less thin than the ones it replaces, but still
  // below the builder's needle threshold: they were refused, so nothing simplified, and every
  // apex edge was tried in turn at the cost of walking its 20000 faces.
  const Mesh mesh = bicone(20000);
  Result<Quantizer> q = fit_quantizer(mesh, kDefaultQuantBits);
  ASSERT_TRUE(q.is_ok());
  const QuantizedMesh grid = quantize(mesh, *q);
  Result<ProgressiveMesh> pm = build_progressive_mesh(grid, *q, BuildOptions{});
  ASSERT_TRUE(pm.is_ok()) << pm.status().message();
  EXPECT_LT(pm->base_faces(), 100u);
  LodMesh lod;
  ASSERT_TRUE(lod.reset(pm->base).is_ok());
  for (const VertexSplit& s : pm->vsplits) ASSERT_TRUE(lod.refine(s).is_ok());
  EXPECT_EQ(test::triangle_keys(lod.to_mesh()), test::triangle_keys(grid));
}

}  // namespace
}  // namespace pm
