// Unusual but legitimate input, built in code: importer variants (OBJ line continuations and
// byte order marks, capitalised ASCII STL, binary STL headers that say "solid") and meshes the
// builder must handle in reasonable time (a vertex of very high valence).
#include "common/corner_table.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "common/lod_mesh.h"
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
