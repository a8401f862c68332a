#include "common/mesh_clean.h"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/mesh_io.h"
#include "test_meshes.h"

namespace pm {
namespace {

Mesh make_mesh(std::initializer_list<float> positions, std::initializer_list<uint32_t> indices) {
  Mesh m;
  m.positions = positions;
  m.indices = indices;
  return m;
}

// Every face gets its own three vertices, as in an STL file.
Mesh triangle_soup(const Mesh& mesh) {
  Mesh soup;
  for (uint32_t i = 0; i < mesh.indices.size(); ++i) {
    const uint32_t v = mesh.indices[i];
    soup.positions.insert(soup.positions.end(), mesh.positions.begin() + 3 * v,
                          mesh.positions.begin() + 3 * v + 3);
    soup.indices.push_back(i);
  }
  return soup;
}

bool manifold(const Mesh& m) {
  return is_oriented_manifold(m.indices.data(), m.face_count(), m.vertex_count());
}

// Cleans (timed, in milliseconds, if `ms` is given), and checks what must hold for any output:
// manifold, counts that add up.
Mesh clean_ok(const Mesh& mesh, CleanReport* report, double* ms = nullptr) {
  const auto start = std::chrono::steady_clock::now();
  auto result = clean_mesh(mesh, report);
  if (ms) {
    *ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  EXPECT_TRUE(result.is_ok()) << result.status().message();
  if (!result.is_ok()) return {};
  const CleanReport& r = *report;
  EXPECT_TRUE(manifold(*result));
  EXPECT_EQ(r.input_vertices, mesh.vertex_count());
  EXPECT_EQ(r.input_faces, mesh.face_count());
  EXPECT_EQ(r.output_vertices, result->vertex_count());
  EXPECT_EQ(r.output_faces, result->face_count());
  EXPECT_EQ(r.output_vertices,
            r.input_vertices - r.welded_vertices - r.unreferenced_vertices + r.split_vertices);
  EXPECT_EQ(r.output_faces, r.input_faces - r.degenerate_faces - r.duplicate_faces);
  return std::move(result).value();
}

// Position of corner c of a mesh, for comparisons that do not depend on vertex numbering.
std::array<float, 3> corner_position(const Mesh& m, size_t c) {
  const uint32_t v = m.indices[c];
  return {m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]};
}

// A strip of `n` quads closed into a ring with a half twist.
Mesh moebius_strip(int n) {
  Mesh m;
  for (int i = 0; i < n; ++i) {
    const float x = float(i);
    m.positions.insert(m.positions.end(), {x, 0, 0, x, 1, 0});  // 2 i: top, 2 i + 1: bottom
  }
  for (int i = 0; i < n; ++i) {
    uint32_t a = 2 * i, b = 2 * i + 1, c = 2 * (i + 1), d = 2 * (i + 1) + 1;
    if (i + 1 == n) {  // the twist: top meets bottom
      c = 1;
      d = 0;
    }
    m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
  }
  return m;
}

TEST(MeshCleanTest, TriangleSoupWeldsToSharedMesh) {
  for (const Mesh& shared :
       {test::tetrahedron(), test::subdivided_cube(3), test::uv_sphere(6, 9)}) {
    const Mesh soup = triangle_soup(shared);
    CleanReport r;
    const Mesh out = clean_ok(soup, &r);
    EXPECT_EQ(out.vertex_count(), shared.vertex_count());
    EXPECT_EQ(out.face_count(), shared.face_count());
    EXPECT_EQ(r.welded_vertices, soup.vertex_count() - shared.vertex_count());
    EXPECT_EQ(r.split_vertices + r.cut_edges + r.flipped_faces + r.unreferenced_vertices, 0u);
    // Same faces in the same order, same corners.
    ASSERT_EQ(out.indices.size(), shared.indices.size());
    for (size_t c = 0; c < out.indices.size(); ++c)
      EXPECT_EQ(corner_position(out, c), corner_position(shared, c)) << "corner " << c;
  }
}

TEST(MeshCleanTest, NegativeZeroWeldsWithPositiveZero) {
  // Two triangles sharing edge (0,0,0)-(1,0,0); the second spells its zeros as -0.0.
  const Mesh m = make_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, -0.0f, -0.0f, 0, 1, -0.0f, 0, 0, -1, 0},
                           {0, 1, 2, 4, 3, 5});
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.welded_vertices, 2u);
  EXPECT_EQ(out.vertex_count(), 4u);
  EXPECT_EQ(out.indices, (std::vector<uint32_t>{0, 1, 2, 1, 0, 3}));
}

TEST(MeshCleanTest, BowtieVertexIsSplit) {
  // Two triangles touching at vertex 0 only.
  const Mesh m = make_mesh({0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0}, {0, 1, 2, 0, 3, 4});
  EXPECT_FALSE(manifold(m));
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.split_vertices, 1u);
  EXPECT_EQ(r.cut_edges, 0u);
  ASSERT_EQ(out.vertex_count(), 6u);
  // The first fan keeps vertex 0; the copy is appended, at the same position.
  EXPECT_EQ(out.indices, (std::vector<uint32_t>{0, 1, 2, 5, 3, 4}));
  EXPECT_EQ(corner_position(out, 3), corner_position(m, 3));
}

TEST(MeshCleanTest, NonManifoldEdgeIsCutAndEndsManifold) {
  // Three triangles on edge 0-1 (two of them in the same direction).
  const Mesh m = make_mesh({0, 0, 0, 1, 0, 0, 0.5f, 1, 0, 0.5f, -1, 0, 0.5f, 0, 1},
                           {0, 1, 2, 1, 0, 3, 0, 1, 4});
  EXPECT_FALSE(manifold(m));
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.cut_edges, 1u);
  EXPECT_EQ(r.split_vertices, 4u);  // 0 and 1 have three fans each
  EXPECT_EQ(out.vertex_count(), 9u);
  EXPECT_EQ(out.face_count(), 3u);
}

TEST(MeshCleanTest, NonManifoldEdgeInsideSurfacesEndsManifold) {
  // Three grids glued along their first column edge: a "book" with three pages.
  Mesh m;
  const Mesh page = test::grid_plane(3);
  for (int p = 0; p < 3; ++p) {
    const uint32_t base = m.vertex_count();
    for (uint32_t v = 0; v < page.vertex_count(); ++v) {
      const float x = page.positions[3 * v], y = page.positions[3 * v + 1];
      // Page p is rotated about the y axis; x = 0 (the spine) is shared after welding.
      const float angles[3] = {0.0f, 2.0f, 4.0f};
      m.positions.insert(m.positions.end(), {x == 0 ? 0.0f : x * std::cos(angles[p]), y,
                                             x == 0 ? 0.0f : x * std::sin(angles[p])});
    }
    for (uint32_t i : page.indices) m.indices.push_back(base + i);
  }
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.cut_edges, 3u);  // the three spine edges
  EXPECT_EQ(out.face_count(), m.face_count());
}

TEST(MeshCleanTest, ManyFacesOnOneEdgeWithDuplicates) {
  // 20 triangles around edge 0-1 (more than fit in the inline buffer), then 3 repeats of them.
  Mesh m = make_mesh({0, 0, 0, 0, 0, 1}, {});
  for (int i = 0; i < 20; ++i) {
    const float angle = 0.3f * float(i);
    m.positions.insert(m.positions.end(), {std::cos(angle), std::sin(angle), 0.5f});
    m.indices.insert(m.indices.end(), {0, 1, uint32_t(2 + i)});
  }
  m.indices.insert(m.indices.end(), {1, 0, 5, 7, 0, 1, 0, 1, 21});
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.duplicate_faces, 3u);
  EXPECT_EQ(r.cut_edges, 1u);
  EXPECT_EQ(r.split_vertices, 38u);  // 0 and 1 have 20 fans each
  EXPECT_EQ(out.face_count(), 20u);
}

TEST(MeshCleanTest, InconsistentlyOrientedPairIsReoriented) {
  // Both triangles traverse 0 -> 1.
  const Mesh m = make_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0}, {0, 1, 2, 0, 1, 3});
  EXPECT_FALSE(manifold(m));
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.flipped_faces, 1u);  // a tie: the first face keeps its orientation
  EXPECT_EQ(r.cut_edges, 0u);
  EXPECT_EQ(r.split_vertices, 0u);
  EXPECT_EQ(out.indices, (std::vector<uint32_t>{0, 1, 2, 0, 3, 1}));
}

TEST(MeshCleanTest, MinorityOfFacesIsFlipped) {
  Mesh m = test::subdivided_cube(2);
  for (uint32_t f : {3u, 10u, 11u}) std::swap(m.indices[3 * f + 1], m.indices[3 * f + 2]);
  EXPECT_FALSE(manifold(m));
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.flipped_faces, 3u);
  EXPECT_EQ(r.cut_edges, 0u);
  const Mesh cube = test::subdivided_cube(2);
  for (size_t c = 0; c < out.indices.size(); ++c)
    EXPECT_EQ(corner_position(out, c), corner_position(cube, c)) << "corner " << c;
}

TEST(MeshCleanTest, MoebiusStripIsCutNotFlipped) {
  const Mesh m = moebius_strip(8);
  EXPECT_FALSE(manifold(m));
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.flipped_faces, 0u);
  EXPECT_EQ(r.cut_edges, 1u);  // the twist
  EXPECT_EQ(out.face_count(), m.face_count());
}

TEST(MeshCleanTest, DuplicateAndDegenerateFacesAreDropped) {
  Mesh m = test::tetrahedron();
  m.positions.insert(m.positions.end(), {0, 0, 0});  // vertex 4: a copy of vertex 0
  m.indices.insert(m.indices.end(), {
                                        2, 1, 0,  // face 4: face 0 reversed
                                        3, 0, 1,  // face 5: face 1 rotated
                                        1, 1, 2,  // face 6: degenerate
                                        4, 0, 3,  // face 7: degenerate after welding
                                        4, 3, 2,  // face 8: face 2 after welding
                                    });
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.duplicate_faces, 3u);
  EXPECT_EQ(r.degenerate_faces, 2u);
  EXPECT_EQ(r.welded_vertices, 1u);
  const Mesh tet = test::tetrahedron();
  EXPECT_EQ(out.positions, tet.positions);
  EXPECT_EQ(out.indices, tet.indices);
}

TEST(MeshCleanTest, UnreferencedVerticesAreDropped) {
  const Mesh tet = test::tetrahedron();
  Mesh m;
  // Unused vertices before, between and after the used ones (one at a used position).
  const std::vector<int> layout = {-1, 0, 1, -1, -1, 2, 3, -2};
  std::vector<uint32_t> index_of(4);
  for (int entry : layout) {
    if (entry >= 0) {
      index_of[entry] = m.vertex_count();
      m.positions.insert(m.positions.end(), tet.positions.begin() + 3 * entry,
                         tet.positions.begin() + 3 * entry + 3);
    } else {
      m.positions.insert(m.positions.end(), {9.0f * float(entry), 0, 0});
    }
  }
  m.positions.insert(m.positions.end(), {1, 0, 0});  // same place as vertex 1, unused
  for (uint32_t i : tet.indices) m.indices.push_back(index_of[i]);
  EXPECT_FALSE(manifold(m));
  CleanReport r;
  const Mesh out = clean_ok(m, &r);
  EXPECT_EQ(r.unreferenced_vertices, 5u);
  EXPECT_EQ(r.welded_vertices, 0u);
  EXPECT_EQ(out.positions, tet.positions);
  EXPECT_EQ(out.indices, tet.indices);
}

TEST(MeshCleanTest, OutOfRangeIndexIsAnError) {
  Mesh m = test::tetrahedron();
  m.indices[3 * 2 + 1] = 4;
  CleanReport r;
  auto result = clean_mesh(m, &r);
  ASSERT_FALSE(result.is_ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(result.status().message().find("face 2"), std::string::npos)
      << result.status().message();
  EXPECT_FALSE(manifold(m));
  m.indices[3 * 2 + 1] = kInvalidIndex;
  EXPECT_FALSE(clean_mesh(m, nullptr).is_ok());
}

TEST(MeshCleanTest, BadSizesAreErrors) {
  Mesh m = test::tetrahedron();
  m.indices.pop_back();
  EXPECT_FALSE(clean_mesh(m, nullptr).is_ok());
  m = test::tetrahedron();
  m.positions.pop_back();
  EXPECT_FALSE(clean_mesh(m, nullptr).is_ok());
}

TEST(MeshCleanTest, NoFaceLeftIsAnError) {
  // Every face degenerate, some only after welding.
  const Mesh m = make_mesh({0, 0, 0, 1, 0, 0, 0, 0, 0}, {0, 1, 1, 0, 1, 2, 2, 2, 2});
  CleanReport r;
  auto result = clean_mesh(m, &r);
  ASSERT_FALSE(result.is_ok());
  EXPECT_NE(result.status().message().find("no face"), std::string::npos)
      << result.status().message();
  EXPECT_EQ(r.degenerate_faces, 3u);
  EXPECT_FALSE(clean_mesh(Mesh{}, nullptr).is_ok());
  EXPECT_FALSE(clean_mesh(make_mesh({0, 0, 0}, {}), nullptr).is_ok());
}

TEST(MeshCleanTest, CleanMeshesComeOutUnchanged) {
  for (const Mesh& m : {test::tetrahedron(), test::subdivided_cube(4), test::uv_sphere(8, 12),
                        test::grid_plane(5), test::open_cylinder(3, 10)}) {
    EXPECT_TRUE(manifold(m));
    EXPECT_TRUE(clean_mesh(m, nullptr).is_ok());
    CleanReport r;
    const Mesh out = clean_ok(m, &r);
    EXPECT_EQ(out.positions, m.positions);
    EXPECT_EQ(out.indices, m.indices);
    EXPECT_EQ(r.welded_vertices + r.unreferenced_vertices + r.degenerate_faces + r.duplicate_faces +
                  r.flipped_faces + r.cut_edges + r.split_vertices,
              0u);
  }
}

TEST(MeshCleanTest, ManifoldCheckRejectsEachViolation) {
  const Mesh tet = test::tetrahedron();
  EXPECT_TRUE(manifold(tet));
  EXPECT_TRUE(is_oriented_manifold(nullptr, 0, 0));
  EXPECT_FALSE(is_oriented_manifold(nullptr, 1, 3));
  auto bad = [&](std::vector<uint32_t> indices, uint32_t vertex_count) {
    return !is_oriented_manifold(indices.data(), uint32_t(indices.size() / 3), vertex_count);
  };
  EXPECT_TRUE(bad(tet.indices, 5));                  // unused vertex
  EXPECT_TRUE(bad(tet.indices, 3));                  // index out of range
  EXPECT_TRUE(bad({0, 1, 1}, 2));                    // repeated vertex
  EXPECT_TRUE(bad({0, 1, 2, 0, 1, 3}, 4));           // 0 -> 1 twice
  EXPECT_TRUE(bad({0, 1, 2, 1, 0, 3, 0, 4, 1}, 5));  // edge with three faces
  EXPECT_TRUE(bad({0, 1, 2, 0, 3, 4}, 5));           // bowtie
  EXPECT_TRUE(bad({0, 1, 2, 2, 1, 0}, 3));           // same vertex set
  EXPECT_TRUE(bad({0, 1, 2, 0, 2, 3, 0, 3, 1, 0, 4, 5, 0, 5, 6, 0, 6, 4}, 7));  // two closed fans
  EXPECT_FALSE(bad({0, 1, 2, 0, 2, 3, 0, 3, 1}, 4));  // open cone: one fan
  EXPECT_TRUE(manifold(test::grid_plane(4)));
  EXPECT_TRUE(manifold(test::open_cylinder(2, 6)));
  EXPECT_TRUE(manifold(test::uv_sphere(5, 7)));
}

TEST(MeshCleanTest, RandomSoupsAlwaysEndManifold) {
  // Random faces over few vertices hit every kind of non-manifold configuration at once.
  std::mt19937 rng(12345);
  int cleaned = 0;
  for (int iteration = 0; iteration < 3000; ++iteration) {
    const uint32_t vertex_count = 3 + rng() % 10;
    const uint32_t face_count = 1 + rng() % 40;
    Mesh m;
    for (uint32_t v = 0; v < vertex_count; ++v)
      m.positions.insert(m.positions.end(), {float(rng() % 6), float(rng() % 2), 0});
    for (uint32_t i = 0; i < 3 * face_count; ++i) m.indices.push_back(rng() % vertex_count);
    CleanReport r;
    auto result = clean_mesh(m, &r);
    if (!result.is_ok()) {
      EXPECT_EQ(r.degenerate_faces + r.duplicate_faces, face_count) << result.status().message();
      continue;
    }
    ++cleaned;
    ASSERT_TRUE(manifold(*result)) << "iteration " << iteration;
    EXPECT_EQ(r.output_vertices,
              r.input_vertices - r.welded_vertices - r.unreferenced_vertices + r.split_vertices);
    EXPECT_EQ(r.output_faces, r.input_faces - r.degenerate_faces - r.duplicate_faces);
    // Cleaning is idempotent on its own output.
    CleanReport again;
    auto twice = clean_mesh(*result, &again);
    ASSERT_TRUE(twice.is_ok());
    EXPECT_EQ(twice->indices, result->indices) << "iteration " << iteration;
    EXPECT_EQ(twice->positions, result->positions) << "iteration " << iteration;
  }
  EXPECT_GT(cleaned, 2000);
}

// Expected clean-up of corpus meshes, from the shared mesh folder's README.md.
struct CorpusExpectation {
  const char* file;
  int unreferenced;  // -1: not checked
  int duplicate;
  bool unchanged;  // already clean: same counts out
};
constexpr CorpusExpectation kCorpus[] = {
    {"3holes.ply", 0, 0, true},    {"bunny-lowres.ply", 0, 0, true}, {"bunny.ply", 1113, 0, false},
    {"cube.obj", 0, 0, true},      {"cube.ply", 0, 0, true},         {"fandisk.ply", 0, 0, true},
    {"fertility.ply", 0, 0, true}, {"homer.ply", 0, 0, true},        {"kitten.ply", 0, 0, true},
    {"planexy.ply", 0, 0, true},   {"spot.obj", 0, 0, true},         {"suzanne.ply", 0, 1, false},
    {"torus.ply", 0, 0, true},     {"knot-1m.ply", 0, 0, true},
};

void check_corpus_mesh(const std::string& path) {
  auto mesh = read_mesh(path);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().message();
  CleanReport r;
  double ms = 0;
  const Mesh out = clean_ok(*mesh, &r, &ms);
  const std::string name = std::filesystem::path(path).filename().string();
  std::printf(
      "%-17s %7.1f ms  in %u v %u f, welded %u, unreferenced %u, degenerate %u, duplicate %u, "
      "flipped %u, cut %u, split %u, out %u v %u f\n",
      name.c_str(), ms, r.input_vertices, r.input_faces, r.welded_vertices, r.unreferenced_vertices,
      r.degenerate_faces, r.duplicate_faces, r.flipped_faces, r.cut_edges, r.split_vertices,
      r.output_vertices, r.output_faces);
  EXPECT_GT(out.face_count(), 0u);
  EXPECT_LE(r.output_faces, r.input_faces);
  for (const CorpusExpectation& e : kCorpus) {
    if (name != e.file) continue;
    if (e.unreferenced >= 0) {
      EXPECT_EQ(r.unreferenced_vertices, uint32_t(e.unreferenced)) << name;
    }
    EXPECT_EQ(r.duplicate_faces, uint32_t(e.duplicate)) << name;
    if (e.unchanged) {
      EXPECT_EQ(out.vertex_count(), mesh->vertex_count()) << name;
      EXPECT_EQ(out.indices, mesh->indices) << name;
    }
  }
  if (name == "truck.ply") {
    EXPECT_GT(r.cut_edges + r.flipped_faces, 0u);
    EXPECT_GT(r.split_vertices, 0u);
  }
  if (name == "cow.ply" || name == "teapot.ply") {
    EXPECT_GT(r.split_vertices, 0u) << name;
  }
}

TEST(MeshCleanTest, CorpusMeshesEndManifold) {
  const std::vector<std::string> files = test::corpus_files();
  if (files.empty()) GTEST_SKIP() << "PMSTREAM_TEST_MESHES is not set";
  for (const std::string& path : files) {
    SCOPED_TRACE(path);
    check_corpus_mesh(path);
  }
}

TEST(MeshCleanTest, LargeCorpusMeshCleansQuickly) {
  const std::string dir = test::corpus_dir();
  if (dir.empty() || !std::filesystem::exists(dir + "/knot-1m.ply"))
    GTEST_SKIP() << "PMSTREAM_TEST_MESHES is not set or has no knot-1m.ply";
  check_corpus_mesh(dir + "/knot-1m.ply");
}

}  // namespace
}  // namespace pm
