// The OFF reader (common/mesh_io_off.cpp), through read_mesh() and, for every prefix of a file,
// through parse_off() directly.
#include "common/mesh_io.h"

#include <gtest/gtest.h>

#include <charconv>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "common/mesh_io_internal.h"
#include "common/peak_rss.h"
#include "temp_dir.h"
#include "test_meshes.h"

namespace pm {
namespace {

using test::TempDir;

// The unit cube as Princeton's benchmark writes it: 8 vertices, 6 quads, edge count 0.
constexpr const char* kCubeVertices =
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n";
constexpr const char* kCubeFaces =
    "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
const std::vector<float> kCubePositions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,
                                           0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1};
// The quads fan-triangulated from their first corner, as the OBJ reader does.
const std::vector<uint32_t> kCubeIndices = {0, 3, 2, 0, 2, 1, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                            1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};

std::string cube_off() { return std::string("OFF\n8 6 0\n") + kCubeVertices + kCubeFaces; }

Result<Mesh> read_off(const TempDir& dir, const std::string& bytes) {
  return read_mesh(dir.write("m.off", bytes));
}

// Expects reading `bytes` as a .off file to fail with `code` and a message containing `what`.
void expect_off_error(const std::string& bytes, StatusCode code, const std::string& what) {
  TempDir dir;
  const Result<Mesh> r = read_off(dir, bytes);
  ASSERT_FALSE(r.is_ok()) << "read without error: " << bytes.substr(0, 80);
  EXPECT_EQ(r.status().code(), code) << r.status().message();
  EXPECT_NE(r.status().message().find(what), std::string::npos)
      << "expected '" << what << "' in: " << r.status().message();
}

// Writes a mesh as OFF, with shortest round-trip floats.
std::string to_off(const Mesh& m) {
  std::string out = "OFF\n" + std::to_string(m.vertex_count()) + " " +
                    std::to_string(m.face_count()) + " 0\n";
  char buf[32];
  for (size_t i = 0; i < m.positions.size(); ++i) {
    out.append(buf, std::to_chars(buf, buf + sizeof buf, m.positions[i]).ptr);
    out += i % 3 == 2 ? '\n' : ' ';
  }
  for (size_t t = 0; t < m.face_count(); ++t) {
    out += "3 " + std::to_string(m.indices[3 * t]) + " " + std::to_string(m.indices[3 * t + 1]) +
           " " + std::to_string(m.indices[3 * t + 2]) + "\n";
  }
  return out;
}

TEST(MeshIoOffTest, ReadsCube) {
  TempDir dir;
  const Result<Mesh> r = read_off(dir, cube_off());
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 8u);
  EXPECT_EQ(r->face_count(), 12u);
  EXPECT_EQ(r->positions, kCubePositions);
  EXPECT_EQ(r->indices, kCubeIndices);
}

TEST(MeshIoOffTest, ExtensionIsCaseInsensitive) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("CUBE.OFF", cube_off()));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, kCubePositions);
}

// COFF: RGBA after each vertex (integers or floats), and a colour after each face's indices.
TEST(MeshIoOffTest, ReadsCoffWithColors) {
  TempDir dir;
  const Result<Mesh> r = read_off(
      dir, "COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n"
           "0 1 0.5 0.1 0.2 0.3 1.0\n3 0 1 2 255 255 255\n3 0 2 3 0.5 0.5 0.5 1\n");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5f}));
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(r->ignored, (std::vector<std::string>{"colors"}));
}

// The other prefixes: normals (NOFF), texture coordinates (STOFF), all of them, and nOFF with
// its dimension line; the extra values are ignored.
TEST(MeshIoOffTest, ReadsPrefixedKeywords) {
  TempDir dir;
  const std::string faces = "3 0 1 2\n";
  const struct {
    const char* header;
    const char* extra;  // after x y z of each vertex
  } kCases[] = {{"NOFF\n3 1 0\n", " 0 0 1"},
                {"STOFF\n3 1 0\n", " 0.5 0.25"},
                {"STCNOFF\n3 1 0\n", " 0 0 1 1 0 0 1 0.5 0.25"},
                {"nOFF\n3\n3 1 0\n", ""},
                {"CNOFF 3 1 3\n", " 0 0 1 0.1 0.2 0.3 1"}};
  for (const auto& c : kCases) {
    const std::string v = c.extra;
    const Result<Mesh> r =
        read_off(dir, c.header + ("0 0 0" + v + "\n2 0 0" + v + "\n0 3 0" + v + "\n") + faces);
    ASSERT_TRUE(r.is_ok()) << c.header << r.status().message();
    EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 2, 0, 0, 0, 3, 0})) << c.header;
    EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2})) << c.header;
  }
}

// ModelNet40 writes the counts glued to the keyword; others put them on its line, or leave the
// keyword out (Geomview makes it optional) or the edge count.
TEST(MeshIoOffTest, ReadsModelNetGluedHeaderAndOtherCountLayouts) {
  TempDir dir;
  for (const std::string header : {"OFF8 6 0\n", "OFF 8 6 0\n", "8 6 0\n", "OFF\n8 6\n",
                                   "OFF\n8\n6 0\n", "OFF\r\n8 6 0\r\n"}) {
    const Result<Mesh> r = read_off(dir, header + kCubeVertices + kCubeFaces);
    ASSERT_TRUE(r.is_ok()) << header << ": " << r.status().message();
    EXPECT_EQ(r->positions, kCubePositions) << header;
    EXPECT_EQ(r->indices, kCubeIndices) << header;
  }
}

TEST(MeshIoOffTest, SkipsCommentsAndBlankLines) {
  TempDir dir;
  const Result<Mesh> r = read_off(
      dir,
      "# written by hand\n\nOFF # the keyword\n# counts next\n  3 1 0  \n\n"
      "0 0 0 # first\n# between vertices\n\t\n1 0 0#glued\n0 1 0\n# faces\n\n3 2 1 0 # last\n\n");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{2, 1, 0}));
}

// Quads and larger polygons are fan-triangulated from their first corner.
TEST(MeshIoOffTest, PolygonsAreFanTriangulated) {
  TempDir dir;
  const Result<Mesh> r =
      read_off(dir, "OFF\n6 2 0\n0 0 0\n1 0 0\n2 1 0\n1 2 0\n0 1 0\n5 5 5\n"
                    "5 0 1 2 3 4\n4 5 4 3 2\n");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->indices,
            (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4, 5, 4, 3, 5, 3, 2}));
}

// The header claims two faces, the file has one: truncated, at the line of the last face.
TEST(MeshIoOffTest, TruncatedFaceListNamesLine) {
  expect_off_error("OFF\n3 2 0\n0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n"
                   "0.000000 1.000000 0.000000\n3 0 1 2\n",
                   StatusCode::kTruncated, "line 6: the file ends after 1 of the 2 faces");
  expect_off_error("OFF\n3 1 0\n0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n",
                   StatusCode::kTruncated, "line 4: the file ends after 2 of the 3 vertices");
}

TEST(MeshIoOffTest, OutOfRangeIndexIsError) {
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", StatusCode::kParseError,
                   "line 6: face 0 has out-of-range vertex index 3 (3 vertices)");
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", StatusCode::kParseError,
                   "out-of-range vertex index -1");
}

TEST(MeshIoOffTest, MalformedLinesNameTheLine) {
  // Long enough that the counts fit in the bytes left (6 per vertex line and 8 per face line).
  const std::string v = "0.0 0.0 0.0\n1.0 0.0 0.0\n0.0 1.0 0.0\n";
  expect_off_error("OFF\n3 1 0\n0.0 0.0\n1.0 0.0 0.0\n0.0 1.0 0.0\n3 0 1 2\n",
                   StatusCode::kParseError,
                   "line 3: vertex 0 has 2 coordinates, needs 3");
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", StatusCode::kParseError,
                   "line 4: bad coordinate 'x' of vertex 1");
  expect_off_error("OFF\n3 1 0\n" + v + "4 0 1 2\n", StatusCode::kParseError,
                   "line 6: face 0 has 3 of its 4 vertex indices");
  expect_off_error("OFF\n3 1 0\n" + v + "2 0 1\n", StatusCode::kParseError,
                   "line 6: face 0 has 2 vertices, needs at least 3");
  expect_off_error("OFF\n3 1 0\n" + v + "3 0 1.5 2\n", StatusCode::kParseError,
                   "line 6: bad vertex index '1.5' in face 0");
  expect_off_error("OFF\nx 1 0\n" + v, StatusCode::kParseError, "line 2: bad vertex count 'x'");
  expect_off_error("OFF\n3\n", StatusCode::kTruncated, "before its face count");
  expect_off_error("ply\nformat ascii 1.0\n", StatusCode::kParseError,
                   "line 1: not an OFF file: it begins with 'ply'");
  expect_off_error("XOFF\n3 1 0\n" + v, StatusCode::kParseError, "unknown OFF header keyword");
  // A corner count far beyond the line ends with the line, without a loop over the count.
  expect_off_error("OFF\n3 1 0\n" + v + "99999999999999999 0 1 2\n", StatusCode::kParseError,
                   "has 3 of its 99999999999999999 vertex indices");
}

// Binary OFF as Geomview writes it: big-endian int32 and float32 words after the keyword line.
class BinaryOff {
 public:
  explicit BinaryOff(const std::string& keyword) : bytes_(keyword + " BINARY\n") {}
  BinaryOff& i(int32_t v) { return word(uint32_t(v)); }
  BinaryOff& f(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    return word(u);
  }
  std::string str() const { return bytes_; }

 private:
  BinaryOff& word(uint32_t u) {
    for (int k = 3; k >= 0; --k) bytes_ += char((u >> (8 * k)) & 0xff);
    return *this;
  }
  std::string bytes_;
};

// The cube in binary OFF; `extra` floats after each vertex's x y z (normal, colour ...), and
// each face with `colours` colour floats.
std::string binary_cube(const std::string& keyword, int extra, int colours) {
  BinaryOff b(keyword);
  b.i(8).i(6).i(12);
  for (size_t v = 0; v < 8; ++v) {
    for (int c = 0; c < 3; ++c) b.f(kCubePositions[3 * v + c]);
    for (int k = 0; k < extra; ++k) b.f(0.5f);
  }
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                           {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : quads) {
    b.i(4).i(q[0]).i(q[1]).i(q[2]).i(q[3]).i(colours);
    for (int k = 0; k < colours; ++k) b.f(0.25f);
  }
  return b.str();
}

TEST(MeshIoOffTest, ReadsBinaryOff) {
  TempDir dir;
  // Plain, with face colours, and with the per-vertex extras of N (3), C (4), NC and STCN (9).
  const struct {
    const char* keyword;
    int extra, colours;
  } cases[] = {{"OFF", 0, 0}, {"OFF", 0, 3}, {"NOFF", 3, 0}, {"COFF", 4, 4}, {"CNOFF", 7, 1},
               {"STCNOFF", 9, 0}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.keyword);
    const Result<Mesh> m = read_off(dir, binary_cube(c.keyword, c.extra, c.colours));
    ASSERT_TRUE(m.is_ok()) << m.status().message();
    EXPECT_EQ(m->positions, kCubePositions);
    EXPECT_EQ(m->indices, kCubeIndices);
  }
}

TEST(MeshIoOffTest, BadBinaryOffSaysWhatAndWhere) {
  // The header: counts cut short, negative, or more than the bytes hold (before allocating).
  expect_off_error(BinaryOff("OFF").i(8).str(), StatusCode::kTruncated,
                   "byte 15: the binary OFF header ends before its face count");
  expect_off_error(BinaryOff("OFF").i(-1).i(1).i(0).str(), StatusCode::kParseError,
                   "byte 11: negative vertex count -1");
  expect_off_error(BinaryOff("OFF").i(2000000000).i(1).i(0).str(), StatusCode::kTruncated,
                   "claims 2000000000 vertices and 1 faces, which take at least 12 and 20 bytes");
  // Faces: too few corners, a corner count past the end, an index out of range, bad colours.
  std::string cube = binary_cube("OFF", 0, 0);
  const size_t first_face = 11 + 12 + 8 * 12;
  auto with_word = [&](size_t at, int32_t v) {
    std::string b = cube;
    for (int k = 3; k >= 0; --k) b[at + size_t(3 - k)] = char((uint32_t(v) >> (8 * k)) & 0xff);
    return b;
  };
  expect_off_error(with_word(first_face, 2), StatusCode::kParseError,
                   "byte " + std::to_string(first_face) + ": face 0 has 2 vertices, needs at least 3");
  expect_off_error(with_word(first_face, 1000000), StatusCode::kTruncated,
                   "face 0 claims 1000000 vertices, more than the bytes left");
  expect_off_error(with_word(first_face + 4, 8), StatusCode::kParseError,
                   "face 0 has out-of-range vertex index 8 (8 vertices)");
  expect_off_error(with_word(first_face + 20, 5), StatusCode::kParseError,
                   "face 0 has a bad colour count 5");
  // NaN coordinates are caught as in every format.
  std::string nan = cube;
  for (int k = 0; k < 4; ++k) nan[23 + size_t(k)] = char(k == 0 ? 0x7f : k == 1 ? 0xc0 : 0);
  expect_off_error(nan, StatusCode::kParseError, "NaN or Inf");
}

// Every prefix of a binary file is rejected cleanly: a binary file has no optional line end.
TEST(MeshIoOffTest, EveryBinaryTruncationIsRejected) {
  const std::string file = binary_cube("COFF", 4, 3);
  ASSERT_TRUE(mesh_io::parse_off(file).is_ok());
  for (size_t n = 0; n < file.size(); ++n) {
    const std::vector<char> prefix(file.begin(), file.begin() + n);  // own buffer, for ASan
    const Result<Mesh> r = mesh_io::parse_off(std::string_view(prefix.data(), prefix.size()));
    EXPECT_FALSE(r.is_ok()) << "prefix " << n << " gives " << r->face_count() << " faces";
  }
}

TEST(MeshIoOffTest, UnsupportedVariantsAreRefused) {
  expect_off_error("4OFF\n3 1 0\n0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n", StatusCode::kUnsupported,
                   "4D homogeneous vertices (4OFF) are not supported");
  expect_off_error(std::string("nOFF BINARY\n") + std::string(40, '\0'), StatusCode::kUnsupported,
                   "binary nOFF files are not supported");
  expect_off_error("nOFF\n4\n3 1 0\n", StatusCode::kUnsupported,
                   "nOFF with 4-dimensional vertices is not supported");
}

// A 20-byte file that claims 2 billion vertices fails at the header, before any allocation; so
// does one that claims 50 million (600 MB of floats, which would be allocatable).
TEST(MeshIoOffTest, HugeCountsFailFastWithoutAllocating) {
  const uint64_t rss_before = peak_rss_bytes();
  expect_off_error("OFF\n2000000000 1 0\n", StatusCode::kTruncated,
                   "line 2: the header claims 2000000000 vertices and 1 faces");
  expect_off_error("OFF\n50000000 1 0\n0 0 0\n", StatusCode::kTruncated,
                   "claims 50000000 vertices");
  expect_off_error("OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", StatusCode::kTruncated,
                   "claims 3 vertices and 4000000000 faces");
  expect_off_error("OFF\n99999999999 1 0\n", StatusCode::kUnsupported, "more than 2^32-1");
  expect_off_error("OFF\n1 99999999999999999999999 0\n", StatusCode::kParseError,
                   "bad face count");
  EXPECT_LT(peak_rss_bytes(), rss_before + (100u << 20)) << "the reader allocated from a count";
}

TEST(MeshIoOffTest, EmptyFileIsError) {
  expect_off_error("", StatusCode::kParseError, "the file is empty (0 bytes)");
  expect_off_error("\n  \n# nothing\n", StatusCode::kParseError, "no OFF header");
  expect_off_error("OFF\n", StatusCode::kTruncated, "before its vertex count");
  expect_off_error("OFF\n0 0 0\n", StatusCode::kParseError, "no faces");
}

// Every prefix of a file is rejected cleanly, except the whole file and the one without its
// final line end.
TEST(MeshIoOffTest, EveryTruncationIsRejected) {
  const std::string file = "COFF\n4 2 0\n0 0 0 1 0 0\n1 0 0 0 1 0\n1 1 0.5 0 0 1\n0 1 0 1 1 1\n"
                           "3 0 1 2\n3 0 2 3\n";
  for (size_t n = 0; n + 1 < file.size(); ++n) {
    const std::vector<char> prefix(file.begin(), file.begin() + n);  // own buffer, for ASan
    const Result<Mesh> r = mesh_io::parse_off(std::string_view(prefix.data(), prefix.size()));
    EXPECT_FALSE(r.is_ok()) << "prefix " << n << " gives " << r->face_count() << " faces";
  }
  for (const size_t n : {file.size() - 1, file.size()}) {
    const Result<Mesh> r = mesh_io::parse_off(file.substr(0, n));
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    EXPECT_EQ(r->face_count(), 2u);
  }
}

// A real mesh written as OFF reads back to the same mesh as from its PLY.
TEST(MeshIoOffTest, SampleRoundTripsThroughOff) {
  const Result<Mesh> ply = read_mesh(test::sample_path());
  ASSERT_TRUE(ply.is_ok()) << ply.status().message();
  TempDir dir;
  const Result<Mesh> off = read_off(dir, to_off(*ply));
  ASSERT_TRUE(off.is_ok()) << off.status().message();
  EXPECT_EQ(off->positions, ply->positions);
  EXPECT_EQ(off->indices, ply->indices);
  // And as binary OFF.
  BinaryOff b("OFF");
  b.i(int32_t(ply->vertex_count())).i(int32_t(ply->face_count())).i(0);
  for (const float x : ply->positions) b.f(x);
  for (size_t t = 0; t < ply->face_count(); ++t) {
    b.i(3).i(int32_t(ply->indices[3 * t])).i(int32_t(ply->indices[3 * t + 1]));
    b.i(int32_t(ply->indices[3 * t + 2])).i(0);
  }
  const Result<Mesh> binary = read_off(dir, b.str());
  ASSERT_TRUE(binary.is_ok()) << binary.status().message();
  EXPECT_EQ(binary->positions, ply->positions);
  EXPECT_EQ(binary->indices, ply->indices);
}

}  // namespace
}  // namespace pm
