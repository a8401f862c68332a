#include "common/mesh_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "common/mesh_clean.h"
#include "draco/compression/encode.h"
#include "draco/mesh/triangle_soup_mesh_builder.h"
#include "temp_dir.h"
#include "test_meshes.h"

namespace pm {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

// Appends binary values in a chosen byte order.
class Bytes {
 public:
  explicit Bytes(bool big_endian = false) : big_endian_(big_endian) {}
  template <typename T>
  Bytes& put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big_endian_) std::reverse(b, b + sizeof(T));
    s_.append(b, sizeof(T));
    return *this;
  }
  Bytes& raw(const std::string& s) {
    s_ += s;
    return *this;
  }
  const std::string& str() const { return s_; }

 private:
  bool big_endian_;
  std::string s_;
};

// A mesh with the tetrahedron's corners and a quad (two triangles), floats that need all digits.
Mesh awkward_mesh() {
  Mesh m = test::tetrahedron();
  m.positions[0] = 0.1f;
  m.positions[4] = -1.0e-7f;
  m.positions[8] = 123456.789f;
  return m;
}

void expect_same_mesh(const Mesh& a, const Mesh& b) {
  EXPECT_EQ(a.positions, b.positions);  // exact: the writers keep every bit
  EXPECT_EQ(a.indices, b.indices);
}

// Expects read_mesh(path) to fail with a message that names the file and contains `what`.
void expect_error(const std::string& path, const std::string& what) {
  const Result<Mesh> r = read_mesh(path);
  ASSERT_FALSE(r.is_ok()) << path << " was read without error";
  const std::string& msg = r.status().message();
  EXPECT_EQ(msg.rfind(path, 0), 0u) << "message does not start with the path: " << msg;
  EXPECT_NE(msg.find(what), std::string::npos) << "expected '" << what << "' in: " << msg;
}

const char kPlyXyzHeader[] = "property float x\nproperty float y\nproperty float z\n";

// The header of an ASCII PLY with float x y z vertices and int-indexed faces.
std::string ascii_ply_header(int vertices, int faces) {
  return "ply\nformat ascii 1.0\nelement vertex " + std::to_string(vertices) + "\n" +
         kPlyXyzHeader + "element face " + std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

std::string binary_ply(bool big_endian) {
  Bytes b(big_endian);
  b.raw(std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
        " 1.0\ncomment extra properties of several types, to be skipped\n"
        "element vertex 4\nproperty double x\nproperty uchar red\nproperty double y\n"
        "property double z\nproperty list uchar float junk\n"
        "element face 2\nproperty int flags\nproperty list ushort uint vertex_index\n"
        "element edge 1\nproperty int a\nproperty int b\nend_header\n");
  const double xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5}};
  for (int v = 0; v < 4; ++v) {
    b.put(xyz[v][0]).put(uint8_t(200)).put(xyz[v][1]).put(xyz[v][2]);
    b.put(uint8_t(v));  // junk list of v floats
    for (int k = 0; k < v; ++k) b.put(float(k));
  }
  b.put(int32_t(7)).put(uint16_t(4)).put(0u).put(1u).put(2u).put(3u);  // a quad
  b.put(int32_t(7)).put(uint16_t(3)).put(0u).put(2u).put(1u);
  b.put(int32_t(0)).put(int32_t(1));  // the edge element
  return b.str();
}

void expect_binary_ply_mesh(const Mesh& m) {
  ASSERT_EQ(m.vertex_count(), 4u);
  EXPECT_EQ(m.positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5f}));
  EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 2, 1}));
}

// The positions of one triangle, as 9 little-endian floats (36 bytes), and the glTF mesh,
// accessor and view that read them from buffer 0.
std::string triangle_bin() {
  Bytes bin;
  const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  for (float f : pos) bin.put(f);
  return bin.str();
}
constexpr const char* kTriangleGltfMesh = R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
    "bufferViews":[{"buffer":0,"byteLength":36}],)";

// A GLB with one triangle mesh used by two nodes: one translated, one mirrored in x.
// `primitive` is the primitive's members after its indices (attributes other than POSITION are
// never read, so they may name any accessor).
std::string two_instance_glb(const std::string& primitive = R"("attributes":{"POSITION":0})") {
  Bytes bin;
  bin.raw(triangle_bin());
  bin.put(uint16_t(0)).put(uint16_t(1)).put(uint16_t(2)).put(uint16_t(0));  // pad to 4
  std::string json = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"children":[1,2]},{"mesh":0,"translation":[10,0,0]},{"mesh":0,"scale":[-1,1,1]}],
    "meshes":[{"primitives":[{"indices":1,)" + primitive + R"(}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"},
                 {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],
    "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},
                   {"buffer":0,"byteOffset":36,"byteLength":6}],
    "buffers":[{"byteLength":44}]})";
  while (json.size() % 4 != 0) json += ' ';
  Bytes glb;
  glb.put(0x46546C67u).put(2u).put(uint32_t(12 + 8 + json.size() + 8 + bin.str().size()));
  glb.put(uint32_t(json.size())).put(0x4E4F534Au).raw(json);
  glb.put(uint32_t(bin.str().size())).put(0x004E4942u).raw(bin.str());
  return glb.str();
}

// ---- round trips ----

TEST(MeshIoTest, PlyRoundTripIsExact) {
  TempDir dir;
  const Mesh m = awkward_mesh();
  const std::string path = dir.path("m.ply");
  ASSERT_TRUE(write_mesh(path, m).is_ok());
  const Result<Mesh> r = read_mesh(path);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_same_mesh(m, *r);
}

TEST(MeshIoTest, ObjRoundTripIsExact) {
  TempDir dir;
  const Mesh m = awkward_mesh();
  const std::string path = dir.path("m.obj");
  ASSERT_TRUE(write_mesh(path, m).is_ok());
  const Result<Mesh> r = read_mesh(path);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_same_mesh(m, *r);
}

TEST(MeshIoTest, RoundTripOfLargerMeshKeepsOrder) {
  TempDir dir;
  const Mesh m = test::uv_sphere(20, 30);
  for (const char* name : {"s.ply", "s.obj"}) {
    ASSERT_TRUE(write_mesh(dir.path(name), m).is_ok());
    const Result<Mesh> r = read_mesh(dir.path(name));
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    expect_same_mesh(m, *r);
  }
}

// The writers go through a 1 MiB block buffer: a mesh of several blocks comes back whole.
TEST(MeshIoTest, RoundTripOfMeshLargerThanTheWriteBlocks) {
  TempDir dir;
  const Mesh m = test::uv_sphere(400, 400);
  ASSERT_GT(13 * size_t(m.face_count()), size_t(3) << 20);
  for (const char* name : {"big.ply", "big.obj"}) {
    ASSERT_TRUE(write_mesh(dir.path(name), m).is_ok());
    const Result<Mesh> r = read_mesh(dir.path(name));
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    expect_same_mesh(m, *r);
  }
  // Binary PLY: the header, 12 bytes a vertex, 13 a face, nothing else.
  const std::string header_end = "end_header\n";
  std::ifstream in(dir.path("big.ply"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t body = bytes.find(header_end) + header_end.size();
  EXPECT_EQ(bytes.size() - body, 12 * size_t(m.vertex_count()) + 13 * size_t(m.face_count()));
}

// A write that fails part-way (a full disk) is an error, not a silently short file.
TEST(MeshIoTest, WriteToAFullDiskFails) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  TempDir dir;
  const std::string path = dir.path("full.ply");
  fs::create_symlink("/dev/full", path);
  const Status s = write_mesh(path, test::uv_sphere(100, 100));
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_NE(s.message().find("full.ply"), std::string::npos) << s.message();
}

TEST(MeshIoTest, WriteRejectsUnknownExtensionAndBadPath) {
  TempDir dir;
  const Mesh m = test::tetrahedron();
  const Status s = write_mesh(dir.path("m.stl"), m);
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("extension"), std::string::npos) << s.message();
  const Status t = write_mesh(dir.path("no/such/dir/m.ply"), m);
  EXPECT_EQ(t.code(), StatusCode::kIoError);
  EXPECT_NE(t.message().find("no/such/dir/m.ply"), std::string::npos) << t.message();
  Mesh bad = m;
  bad.indices[0] = 99;
  EXPECT_FALSE(write_mesh(dir.path("bad.ply"), bad).is_ok());
}

// ---- each format ----

TEST(MeshIoTest, ReadsAsciiPlyWithExtraPropertiesAndElements) {
  TempDir dir;
  const std::string path =
      dir.write("a.ply",
                "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 4\r\n"
                "property float x\r\nproperty float y\r\nproperty float nx\r\nproperty float z\r\n"
                "property uchar red\r\nelement face 2\r\nproperty list uchar int vertex_indices\r\n"
                "property float quality\r\nelement material 1\r\nproperty int id\r\nend_header\r\n"
                "0 0 9 0 255\r\n1 0 9 0 255\r\n1 1 9 0 255\r\n0 1 9 +2.5e-1 255\r\n"
                "4 0 1 2 3 0.5\r\n3 3 2\r\n 1 1.0\r\n7\r\n");
  const Result<Mesh> r = read_mesh(path);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.25f}));
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 3, 2, 1}));
  // What was skipped is named for the build summary: by kind where the name is a usual one.
  EXPECT_EQ(r->ignored, (std::vector<std::string>{"colors", "element 'material'", "face property 'quality'",
                                                  "normals"}));
}

// A file's own names in the summary stay short and printable, and the list bounded.
TEST(MeshIoTest, IgnoredListIsBoundedWhateverTheFileNames) {
  TempDir dir;
  std::string header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                       "property float z\nproperty float " + std::string(200, 'q') + "\nproperty float a\x01" "b\n";
  for (int i = 0; i < 30; ++i) header += "property float extra" + std::to_string(i) + "\n";
  header += "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  std::string body;
  for (int v = 0; v < 3; ++v) {
    body += std::to_string(v == 1) + " " + std::to_string(v == 2) + " 0";
    for (int i = 0; i < 32; ++i) body += " 0";
    body += "\n";
  }
  const Result<Mesh> r = read_mesh(dir.write("many.ply", header + body + "3 0 1 2\n"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  ASSERT_EQ(r->ignored.size(), 12u);
  EXPECT_EQ(r->ignored.back(), "21 more");
  for (const std::string& what : r->ignored) {
    EXPECT_LE(what.size(), 48u) << what;
    for (char c : what) EXPECT_TRUE(c >= 0x20 && c < 0x7F) << what;
  }
  EXPECT_EQ(r->ignored[0], "vertex property 'a?b'");
}

TEST(MeshIoTest, ReadsBinaryLittleEndianPly) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("le.ply", binary_ply(false)));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_binary_ply_mesh(*r);
}

TEST(MeshIoTest, ReadsBinaryBigEndianPly) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("be.ply", binary_ply(true)));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_binary_ply_mesh(*r);
}

TEST(MeshIoTest, ExtensionIsCaseInsensitive) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("UPPER.PLY", binary_ply(false)));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  expect_binary_ply_mesh(*r);
}

TEST(MeshIoTest, ReadsObjWithQuadsSlashesAndNegativeIndices) {
  TempDir dir;
  const std::string path = dir.write(
      "q.obj",
      "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\n"
      "vt 0 0\nvt 1 0\nvn 0 0 1\ng group\nusemtl m\ns off\n"
      "f 1/1/1 2/2/1 3/1/1 4/2/1\r\n"  // quad, v/vt/vn
      "f 1//1 3//1 2//1\n"             // v//vn
      "f 1/1 2/2 4/1\n"                // v/vt
      "  f -4 -3 -1  \n"               // relative: vertices 1, 2, 4
      "v 5 5 5\nf -1 1 2\n"            // relative to the vertices read so far
      "l 1 2\n");
  const Result<Mesh> r = read_mesh(path);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 5u);
  EXPECT_EQ(r->indices,
            (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 2, 1, 0, 1, 3, 0, 1, 3, 4, 0, 1}));
  EXPECT_EQ(r->positions[14], 5.0f);
  // vt, vn, the colour of `v 0 1 0 0.5 0.5 0.5` (not the w of `v 1 1 0 1.0`), mtllib/usemtl.
  EXPECT_EQ(r->ignored, (std::vector<std::string>{"colors", "materials", "normals", "texture coordinates"}));
  const Result<Mesh> plain = read_mesh(dir.write("p.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0 1\nf 1 2 3\n"));
  ASSERT_TRUE(plain.is_ok()) << plain.status().message();
  EXPECT_TRUE(plain->ignored.empty());
}

TEST(MeshIoTest, ReadsAsciiStl) {
  TempDir dir;
  const std::string path =
      dir.write("a.stl",
                "solid thing\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n"
                "      vertex 1 0 0\n      vertex 0 1 0\n    endloop\n  endfacet\n"
                "  facet normal 0 0 1\n    outer loop\n      vertex 1 0 0\n      vertex 1 1 0\n"
                "      vertex 0 1 0\n    endloop\n  endfacet\nendsolid thing\n");
  const Result<Mesh> r = read_mesh(path);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 6u);  // a soup: 3 corners per triangle
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(r->positions[9], 1.0f);
  EXPECT_EQ(r->positions[13], 1.0f);
}

std::string binary_stl(const std::string& header80, uint32_t claimed, int actual) {
  Bytes b;
  b.raw(header80 + std::string(80 - header80.size(), ' ')).put(claimed);
  for (int t = 0; t < actual; ++t) {
    const float tri[12] = {0, 0, 1, 0, 0, float(t), 1, 0, float(t), 0, 1, float(t)};
    for (float f : tri) b.put(f);
    b.put(uint16_t(0));
  }
  return b.str();
}

TEST(MeshIoTest, ReadsBinaryStlEvenIfHeaderSaysSolid) {
  TempDir dir;
  for (const char* header : {"binary", "solid but binary"}) {
    const Result<Mesh> r = read_mesh(dir.write("b.stl", binary_stl(header, 2, 2)));
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    EXPECT_EQ(r->vertex_count(), 6u);
    EXPECT_EQ(r->face_count(), 2u);
    EXPECT_EQ(r->positions,
              (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1}));
  }
}

TEST(MeshIoTest, ReadsGlbWithNodeTransforms) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("t.glb", two_instance_glb()));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{10, 0, 0, 11, 0, 0, 10, 1, 0,   // translated
                                              0, 0, 0, -1, 0, 0, 0, 1, 0}));  // mirrored
  // The mirrored copy has its winding flipped back so it still faces the same way.
  EXPECT_EQ(r->indices, (std::vector<uint32_t>{0, 1, 2, 3, 5, 4}));
  EXPECT_TRUE(r->ignored.empty());
}

TEST(MeshIoTest, GltfAttributesBesidesPositionAreNamedAsIgnored) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write(
      "a.glb", two_instance_glb(R"("attributes":{"POSITION":0,"NORMAL":0,"TEXCOORD_0":0,"TEXCOORD_1":0,)"
                                R"("COLOR_0":0,"TANGENT":0,"JOINTS_0":0,"_BATCHID":0},"material":0)")));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 6u);
  EXPECT_EQ(r->ignored, (std::vector<std::string>{"attribute '_BATCHID'", "colors", "materials", "normals",
                                                  "skinning weights", "tangents", "texture coordinates"}));
}

TEST(MeshIoTest, GltfBufferUrisCannotLeaveTheFilesFolder) {
  TempDir dir;
  dir.write("inside.bin", triangle_bin());
  const std::string body = kTriangleGltfMesh;
  for (const std::string uri : {"../inside.bin", "/etc/passwd", "sub/../../inside.bin",
                                "%2E%2E/inside.bin"}) {
    const Result<Mesh> r = read_mesh(dir.write(
        "t.gltf", R"({"asset":{"version":"2.0"},)" + body + R"("buffers":[{"byteLength":36,"uri":")" +
                      uri + R"("}]})"));
    ASSERT_FALSE(r.is_ok()) << uri;
    EXPECT_NE(r.status().message().find("relative path"), std::string::npos) << r.status().message();
  }
  const Result<Mesh> ok = read_mesh(dir.write(
      "t.gltf", R"({"asset":{"version":"2.0"},)" + body +
                    R"("buffers":[{"byteLength":36,"uri":"inside.bin"}]})"));
  EXPECT_TRUE(ok.is_ok()) << ok.status().message();
}

TEST(MeshIoTest, ReadsGltfWithDataUriAndExternalBuffer) {
  TempDir dir;
  // Buffer: three float VEC3 corners, fan mode without indices, and a stride of 16.
  Bytes bin;
  const float pos[] = {0, 0, 0, 9, 1, 0, 0, 9, 1, 1, 0, 9, 0, 1, 0, 9};
  for (float f : pos) bin.put(f);
  dir.write("quad data.bin", bin.str());
  const std::string body = R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":6}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}],
    "bufferViews":[{"buffer":0,"byteLength":64,"byteStride":16}],)";
  const Result<Mesh> ext = read_mesh(
      dir.write("ext.gltf", R"({"asset":{"version":"2.0"},)" + body +
                                R"("buffers":[{"byteLength":64,"uri":"quad%20data.bin"}]})"));
  ASSERT_TRUE(ext.is_ok()) << ext.status().message();
  EXPECT_EQ(ext->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}));
  EXPECT_EQ(ext->indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));

  // The same buffer as base64.
  static const char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string b64;
  const std::string& s = bin.str();
  for (size_t i = 0; i < s.size(); i += 3) {
    uint32_t n = uint32_t(uint8_t(s[i])) << 16;
    if (i + 1 < s.size()) n |= uint32_t(uint8_t(s[i + 1])) << 8;
    if (i + 2 < s.size()) n |= uint8_t(s[i + 2]);
    b64 += kB64[n >> 18];
    b64 += kB64[(n >> 12) & 63];
    b64 += i + 1 < s.size() ? kB64[(n >> 6) & 63] : '=';
    b64 += i + 2 < s.size() ? kB64[n & 63] : '=';
  }
  const Result<Mesh> data = read_mesh(
      dir.write("data.gltf",
                R"({"asset":{"version":"2.0"},)" + body +
                    R"("buffers":[{"byteLength":64,"uri":"data:application/octet-stream;base64,)" +
                    b64 + R"("}]})"));
  ASSERT_TRUE(data.is_ok()) << data.status().message();
  expect_same_mesh(*ext, *data);
}

// A required extension that changes the geometry must be refused by name: read without it,
// EXT_meshopt_compression failed with a misleading message about a buffer without a uri, and
// EXT_mesh_gpu_instancing silently kept one instance of many. Material, texture and light
// extensions change no position or triangle, so files that require them still load.
TEST(MeshIoTest, GltfRequiredExtensionsThatChangeGeometryAreRefused) {
  TempDir dir;
  dir.write("tri.bin", triangle_bin());
  auto gltf = [](const std::string& required, const std::string& extra_buffer) {
    return R"({"asset":{"version":"2.0"},"extensionsUsed":)" + required +
           R"(,"extensionsRequired":)" + required + "," + kTriangleGltfMesh +
           R"("buffers":[{"byteLength":36,"uri":"tri.bin"})" + extra_buffer + "]}";
  };
  // As gltfpack -cc writes it: the uncompressed views live in a fallback buffer with no uri.
  expect_error(dir.write("meshopt.gltf",
                         gltf(R"(["EXT_meshopt_compression"])",
                              R"(,{"byteLength":36,"extensions":{"EXT_meshopt_compression":)"
                              R"({"fallback":true}}})")),
               "requires extension 'EXT_meshopt_compression'");
  expect_error(dir.write("instancing.gltf", gltf(R"(["EXT_mesh_gpu_instancing"])", "")),
               "requires extension 'EXT_mesh_gpu_instancing', which is not supported");
  expect_error(dir.write("bad.gltf", gltf(R"("KHR_mesh_quantization")", "")),
               "'extensionsRequired' is not an array");
  for (const std::string required :
       {R"([])", R"(["KHR_mesh_quantization"])", R"(["KHR_draco_mesh_compression"])",
        R"(["KHR_materials_unlit","KHR_texture_transform","KHR_texture_basisu"])"}) {
    const Result<Mesh> ok = read_mesh(dir.write("ok.gltf", gltf(required, "")));
    ASSERT_TRUE(ok.is_ok()) << required << ": " << ok.status().message();
    EXPECT_EQ(ok->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  }
}

TEST(MeshIoTest, ReadsDracoCompressedGlb) {
  // Encode a tetrahedron with Draco's encoder and wrap it as KHR_draco_mesh_compression.
  const Mesh tet = test::tetrahedron();
  draco::TriangleSoupMeshBuilder builder;
  builder.Start(int(tet.face_count()));
  const int pos_att =
      builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  for (uint32_t f = 0; f < tet.face_count(); ++f) {
    const float* p[3];
    for (int k = 0; k < 3; ++k) p[k] = &tet.positions[3 * tet.indices[3 * f + k]];
    builder.SetAttributeValuesForFace(pos_att, draco::FaceIndex(f), p[0], p[1], p[2]);
  }
  std::unique_ptr<draco::Mesh> dm = builder.Finalize();
  ASSERT_TRUE(dm);
  draco::Encoder encoder;
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 14);
  draco::EncoderBuffer encoded;
  ASSERT_TRUE(encoder.EncodeMeshToBuffer(*dm, &encoded).ok());
  const uint32_t unique_id = dm->GetNamedAttribute(draco::GeometryAttribute::POSITION)->unique_id();

  std::string bin(encoded.data(), encoded.size());
  while (bin.size() % 4 != 0) bin += '\0';
  std::string json =
      R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],
      "meshes":[{"primitives":[{"attributes":{"POSITION":0},"extensions":{
        "KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":)" +
      std::to_string(unique_id) + R"(}}}}]}],
      "accessors":[{"componentType":5126,"count":4,"type":"VEC3"}],
      "bufferViews":[{"buffer":0,"byteLength":)" +
      std::to_string(encoded.size()) + R"(}],
      "buffers":[{"byteLength":)" +
      std::to_string(bin.size()) + "}]}";
  while (json.size() % 4 != 0) json += ' ';
  Bytes glb;
  glb.put(0x46546C67u).put(2u).put(uint32_t(28 + json.size() + bin.size()));
  glb.put(uint32_t(json.size())).put(0x4E4F534Au).raw(json);
  glb.put(uint32_t(bin.size())).put(0x004E4942u).raw(bin);

  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("d.glb", glb.str()));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->face_count(), 4u);
  // Draco may reorder and merge corners; every corner must still be a tetrahedron vertex.
  for (uint32_t v = 0; v < r->vertex_count(); ++v) {
    float sum = 0;
    for (int c = 0; c < 3; ++c) sum += std::abs(r->positions[3 * v + c]);
    EXPECT_NEAR(sum, std::round(sum), 1e-3f) << "vertex " << v;
  }
}

TEST(MeshIoTest, ReadsBundledSample) {
  const Result<Mesh> r = read_mesh(test::sample_path());
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 1839u);
  EXPECT_EQ(r->face_count(), 3674u);
}

TEST(MeshIoTest, ReadsCorpusWithKnownCounts) {
  if (test::corpus_dir().empty()) GTEST_SKIP() << "PMSTREAM_TEST_MESHES is not set";
  // Counts as listed in the corpus README (positions = `v` lines for OBJ).
  const std::map<std::string, std::pair<uint32_t, uint32_t>> kCounts = {
      {"3holes.ply", {3596, 7200}},
      {"bunny-lowres.ply", {1839, 3674}},
      {"bunny.ply", {35947, 69451}},
      {"cow.ply", {2903, 5804}},
      {"cube.obj", {8, 12}},
      {"cube.ply", {8, 12}},
      {"fandisk.ply", {6475, 12946}},
      {"fertility.ply", {4494, 9000}},
      {"homer.ply", {6002, 12000}},
      {"kitten.ply", {12623, 25246}},
      {"knot-1m.ply", {500000, 1000000}},
      {"planexy.ply", {25, 32}},
      {"spot.obj", {2930, 5856}},
      {"suzanne.ply", {507, 968}},
      {"teapot.ply", {3644, 6320}},
      {"torus.ply", {768, 1536}},
      {"truck.ply", {2956, 4770}}};
  const std::vector<std::string> files = test::corpus_files(/*include_large=*/true);
  ASSERT_FALSE(files.empty()) << "no mesh files in " << test::corpus_dir();
  for (const std::string& file : files) {
    const Result<Mesh> r = read_mesh(file);
    ASSERT_TRUE(r.is_ok()) << r.status().message();
    const auto it = kCounts.find(fs::path(file).filename().string());
    if (it == kCounts.end()) continue;  // a file added to the corpus later: readable is enough
    EXPECT_EQ(r->vertex_count(), it->second.first) << file;
    EXPECT_EQ(r->face_count(), it->second.second) << file;
  }
}

// ---- errors ----

TEST(MeshIoTest, MissingFileIsError) {
  TempDir dir;
  expect_error(dir.path("nothere.ply"), "cannot open");
}

TEST(MeshIoTest, UnknownExtensionIsError) {
  TempDir dir;
  expect_error(dir.write("m.3ds", "OFF\n"), "unknown mesh file extension");
  expect_error(dir.write("noext", "x"), "unknown mesh file extension");
}

TEST(MeshIoTest, HugePlyCountInSmallFileIsError) {
  TempDir dir;
  const std::string path = dir.write(
      "huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\n" +
                      std::string(kPlyXyzHeader) +
                      "element face 1\nproperty list uchar int vertex_indices\nend_header\n" +
                      std::string(1000, '\0'));
  expect_error(path, "claims 2147483648 'vertex' items");
  const std::string faces = dir.write(
      "faces.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + std::string(kPlyXyzHeader) +
                       "element face 4000000000\nproperty list uchar int vertex_indices\n"
                       "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  expect_error(faces, "claims 4000000000 'face' items");
}

TEST(MeshIoTest, EveryTruncationOfBinaryFilesIsRejected) {
  TempDir dir;
  Mesh m = test::grid_plane(2);
  ASSERT_TRUE(write_mesh(dir.path("full.ply"), m).is_ok());
  std::ifstream in(dir.path("full.ply"), std::ios::binary);
  const std::string ply((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::map<std::string, std::string> files = {{".ply", ply},
                                                    {".stl", binary_stl("x", 3, 3)},
                                                    {".glb", two_instance_glb()},
                                                    {"_be.ply", binary_ply(true)}};
  for (const auto& [ext, bytes] : files) {
    for (size_t n = 0; n < bytes.size(); ++n) {
      const std::string path = dir.write("prefix" + ext, bytes.substr(0, n));
      const Result<Mesh> r = read_mesh(path);
      EXPECT_FALSE(r.is_ok()) << ext << " prefix " << n << " of " << bytes.size();
      if (!r.is_ok()) {
        EXPECT_EQ(r.status().message().rfind(path, 0), 0u) << r.status().message();
      }
    }
    EXPECT_TRUE(read_mesh(dir.write("whole" + ext, bytes)).is_ok()) << ext;
  }
}

TEST(MeshIoTest, TruncatedDataSaysWhere) {
  TempDir dir;
  std::string be = binary_ply(true);
  be.resize(be.size() - 10);  // cut inside face 1's index list
  expect_error(dir.write("cut.ply", be), "ends inside face 1 (which starts at byte");
  expect_error(dir.write("cut.stl", binary_stl("x", 5, 4)), "claims 5 triangles");
  expect_error(dir.write("cut_a.ply",
                         "ply\nformat ascii 1.0\nelement vertex 3\n" + std::string(kPlyXyzHeader) +
                             "element face 1\nproperty list uchar int "
                             "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n"),
               "ends inside face 0");
  expect_error(dir.write("cut.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"),
               "ends inside facet 0");
}

TEST(MeshIoTest, MalformedPlyHeaderNamesLine) {
  TempDir dir;
  expect_error(dir.write("a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty flot x\n"),
               "line 4: unknown property type 'flot'");
  expect_error(dir.write("b.ply", "ply\nformat ascii 1.0\nelement vertex -3\n"),
               "line 3: malformed element line");
  expect_error(dir.write("c.ply", "ply\nformat ascii 1.0\nelement vertex 1\n"), "no 'end_header'");
  expect_error(dir.write("d.ply", "plx\n"), "does not begin with 'ply'");
  expect_error(dir.write("e.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n"),
               "line 2: unknown PLY format");
  expect_error(dir.write("f.ply",
                         "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                         "element face 0\nproperty list uchar int vertex_indices\n"
                         "end_header\n0\n"),
               "no scalar property 'y'");
}

TEST(MeshIoTest, MalformedPlyBodyNamesLine) {
  TempDir dir;
  expect_error(
      dir.write("a.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + std::string(kPlyXyzHeader) +
                             "element face 1\nproperty list uchar int vertex_indices\n"
                             "end_header\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"),
      "line 11: bad number 'zero' in vertex 1");
}

TEST(MeshIoTest, MalformedObjLineNamesLine) {
  TempDir dir;
  expect_error(dir.write("a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 x\nf 1 2 3\n"),
               "line 3: bad vertex coordinate 'x'");
  expect_error(dir.write("b.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2/x a\n"),
               "line 5: bad face vertex 'a' in face 1");
  expect_error(dir.write("c.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n"), "line 3: face 0 has 2 vertices");
  expect_error(dir.write("d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
               "line 4: bad face vertex '0'");
}

TEST(MeshIoTest, MalformedStlNamesLine) {
  TempDir dir;
  expect_error(dir.write("a.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"),
               "line 4: bad vertex coordinate ''");
  expect_error(dir.write("b.stl",
                         "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
                         "vertex 1 0 0\nendloop\nendfacet\nendsolid\n"),
               "line 6: facet 0 has 2 vertices");
  expect_error(dir.write("c.stl", "solid x\nfoo\n"), "line 2: unexpected 'foo'");
}

TEST(MeshIoTest, OutOfRangeIndexNamesFaceAndIndex) {
  TempDir dir;
  const std::string head = ascii_ply_header(3, 2) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  expect_error(dir.write("a.ply", head + "3 0 1 3\n"),
               "line 14: face 1 has out-of-range vertex index 3 (the file has 3 vertices)");
  expect_error(dir.write("n.ply", head + "3 0 -1 2\n"), "face 1 has out-of-range vertex index -1");
  Bytes b;
  b.raw("ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + std::string(kPlyXyzHeader) +
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n");
  for (int i = 0; i < 9; ++i) b.put(float(i));
  b.put(uint8_t(3)).put(int32_t(0)).put(int32_t(7)).put(int32_t(1));
  expect_error(dir.write("b.ply", b.str()), "face 0 has out-of-range vertex index 7");
  expect_error(dir.write("c.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n"),
               "line 5: face 1 has out-of-range vertex index 4 (the file has 3 vertices)");
  expect_error(dir.write("d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n"),
               "line 4: face 0 has out-of-range vertex index -4");
}

TEST(MeshIoTest, ForwardReferencedObjVerticesAreAccepted) {
  TempDir dir;
  const Result<Mesh> r = read_mesh(dir.write("f.obj", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->face_count(), 1u);
}

TEST(MeshIoTest, NanOrInfCoordinateNamesVertex) {
  TempDir dir;
  expect_error(dir.write("a.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n"),
               "vertex 1 has a NaN or Inf coordinate");
  expect_error(
      dir.write("b.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + std::string(kPlyXyzHeader) +
                             "element face 1\nproperty list uchar int vertex_indices\n"
                             "end_header\n0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n"),
      "vertex 2 has a NaN or Inf coordinate");
  Bytes stl;
  stl.raw(std::string(80, ' ')).put(1u);
  for (int i = 0; i < 12; ++i) stl.put(i == 7 ? INFINITY : 0.0f);
  stl.put(uint16_t(0));
  expect_error(dir.write("c.stl", stl.str()), "vertex 1 has a NaN or Inf coordinate");
}

// Organized point-cloud meshes (PCL writes one vertex per depth-image pixel) hold NaN for the
// pixels without a measurement, which no face uses. Such a file used to be refused whole.
TEST(MeshIoTest, NanInVertexNoFaceUsesIsNotAnError) {
  TempDir dir;
  const std::string ply = ascii_ply_header(5, 1) +
                          "nan nan nan\n0 0 0\n1 0 0\ninf 0 -inf\n0 1 0\n3 1 2 4\n";
  const Result<Mesh> r = read_mesh(dir.write("organized.ply", ply));
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 5u);
  CleanReport report;
  const Result<Mesh> clean = clean_mesh(*r, &report);
  ASSERT_TRUE(clean.is_ok()) << clean.status().message();
  EXPECT_EQ(clean->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  EXPECT_EQ(report.unreferenced_vertices, 2u);
  // A face that uses the NaN vertex is still an error, naming it.
  expect_error(dir.write("used.obj", "v 0 0 0\nv 1 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 4\nf 1 3 4\n"),
               "vertex 2 has a NaN or Inf coordinate");
}

TEST(MeshIoTest, FileWithNoFacesIsError) {
  TempDir dir;
  expect_error(dir.write("a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "no faces");
  expect_error(dir.write("empty.obj", ""), "the file is empty");
  expect_error(
      dir.write("b.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + std::string(kPlyXyzHeader) +
                             "element face 0\nproperty list uchar int vertex_indices\n"
                             "end_header\n0 0 0\n1 0 0\n0 1 0\n"),
      "no faces");
  expect_error(dir.write("c.ply", "ply\nformat ascii 1.0\nelement vertex 0\n" +
                                      std::string(kPlyXyzHeader) + "end_header\n"),
               "no face element");
  expect_error(dir.write("d.stl", binary_stl("x", 0, 0)), "no faces");
  expect_error(dir.write("e.gltf", R"({"asset":{"version":"2.0"}})"), "no faces");
}

// A 0-byte file (a failed download, a full disk) is named as such in every format, not as a
// missing PLY magic, a short STL or GLB header or a JSON syntax error.
TEST(MeshIoTest, EmptyFileIsNamedAsEmpty) {
  TempDir dir;
  for (const char* name : {"e.obj", "e.ply", "e.stl", "e.gltf", "e.glb", "E.PLY"}) {
    expect_error(dir.write(name, ""), "the file is empty (0 bytes)");
  }
}

TEST(MeshIoTest, MalformedGltfIsError) {
  TempDir dir;
  expect_error(dir.write("a.gltf", "{\"asset\": "), "glTF JSON");
  std::string glb = two_instance_glb();
  glb[0] = 'x';
  expect_error(dir.write("b.glb", glb), "bad magic");
  // An accessor that runs past its buffer view.
  std::string big = two_instance_glb();
  const size_t at = big.find("\"count\":3,\"type\":\"VEC3\"");
  ASSERT_NE(at, std::string::npos);
  big.replace(at, 9, "\"count\":9");
  expect_error(dir.write("c.glb", big), "accessors[0] (9 elements from byte 0) runs past the end");
  // A node graph with a cycle must not hang.
  expect_error(dir.write("e.gltf", R"({"nodes":[{"children":[1]},{"children":[0]}],
      "scenes":[{"nodes":[0]}]})"),
               "reached twice");
  expect_error(dir.write("f.gltf", R"({"buffers":[{"byteLength":8,"uri":"missing.bin"}]})"),
               "missing.bin");
}


// glTF 2.0 ignores the transform of a skinned mesh's node (and of its parents): only the joints
// place it, and as skins are not posed the mesh keeps its bind-pose coordinates. The same node
// without its skin is translated as usual.
TEST(MeshIoTest, GltfSkinnedMeshIgnoresNodeTransform) {
  TempDir dir;
  dir.write("tri.bin", triangle_bin());
  auto gltf = [](const std::string& skin) {
    return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,2]}],
      "nodes":[{"children":[1],"translation":[0,0,5]},
               {"mesh":0,)" + skin + R"("translation":[10,0,0]},
               {"name":"joint"}],
      "skins":[{"joints":[2]}],)" +
           std::string(kTriangleGltfMesh) + R"("buffers":[{"byteLength":36,"uri":"tri.bin"}]})";
  };
  const Result<Mesh> skinned = read_mesh(dir.write("skinned.gltf", gltf(R"("skin":0,)")));
  ASSERT_TRUE(skinned.is_ok()) << skinned.status().message();
  EXPECT_EQ(skinned->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  const Result<Mesh> rigid = read_mesh(dir.write("rigid.gltf", gltf("")));
  ASSERT_TRUE(rigid.is_ok()) << rigid.status().message();
  EXPECT_EQ(rigid->positions, (std::vector<float>{10, 0, 5, 11, 0, 5, 10, 1, 5}));
}

}  // namespace
}  // namespace pm
