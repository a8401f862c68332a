#include "common/pm_builder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "common/lod_mesh.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/mesh_io_internal.h"
#include "common/quadric.h"
#include "pm_test_util.h"
#include "test_meshes.h"

namespace pm {
namespace {

struct Built {
  Quantizer quantizer;
  QuantizedMesh mesh;
  ProgressiveMesh pm;
  BuildStats stats;
};

Built build(const Mesh& mesh, BuildOptions options = {}, int bits = 14) {
  Built b;
  auto q = fit_quantizer(mesh, bits);
  EXPECT_TRUE(q.is_ok()) << q.status().message();
  b.quantizer = *q;
  b.mesh = quantize(mesh, b.quantizer);
  auto pm = build_progressive_mesh(b.mesh, b.quantizer, options, &b.stats);
  EXPECT_TRUE(pm.is_ok()) << pm.status().message();
  if (pm.is_ok()) b.pm = std::move(pm).value();
  return b;
}

Vec3 face_normal(const LodMesh& m, uint32_t f) {
  const auto& p = m.positions();
  Vec3 v[3];
  for (int k = 0; k < 3; ++k) {
    const uint32_t i = m.corner_vertex(3 * f + k);
    v[k] = {double(p[3 * i]), double(p[3 * i + 1]), double(p[3 * i + 2])};
  }
  return cross(sub(v[1], v[0]), sub(v[2], v[0]));
}

// Refines through the whole sequence, checking each step; returns the full mesh.
QuantizedMesh check_every_lod(const ProgressiveMesh& pm, uint32_t validate_every) {
  LodMesh m;
  EXPECT_TRUE(m.reset(pm.base).is_ok());
  EXPECT_TRUE(m.validate().is_ok()) << m.validate().message();
  const std::vector<uint32_t> counts = lod_face_counts(pm);
  std::vector<uint32_t> around;
  std::vector<std::pair<uint32_t, Vec3>> before;
  float last_error = pm.base_error;
  for (size_t i = 0; i < pm.vsplits.size(); ++i) {
    const VertexSplit& s = pm.vsplits[i];
    EXPECT_LE(s.error, last_error) << "error not monotone at split " << i;
    last_error = s.error;
    m.corners_around(s.vs, around);
    before.clear();
    for (uint32_t c : around) before.emplace_back(c / 3, face_normal(m, c / 3));
    const Status st = m.refine(s);
    if (!st.is_ok()) {
      ADD_FAILURE() << st.message();
      return m.to_mesh();
    }
    EXPECT_EQ(m.face_count(), counts[i + 1]) << "split " << i;
    // Faces that the split changed keep their orientation (no foldover against the parent).
    for (const auto& [f, n0] : before) {
      const Vec3 n1 = face_normal(m, f);
      if (dot(n0, n0) > 0) {
        EXPECT_GT(dot(n0, n1), 0) << "face " << f << " flips at split " << i;
      }
    }
    if (validate_every && (i % validate_every == 0 || i + 1 == pm.vsplits.size())) {
      const Status v = m.validate();
      EXPECT_TRUE(v.is_ok()) << "split " << i << ": " << v.message();
    }
  }
  return m.to_mesh();
}

// Coarsening from the full mesh to random LODs gives exactly the LOD built by refining.
void check_coarsen_round_trip(const ProgressiveMesh& pm, int trials) {
  LodMesh full;
  ASSERT_TRUE(full.reset(pm.base).is_ok());
  for (const auto& s : pm.vsplits) ASSERT_TRUE(full.refine(s).is_ok());
  const QuantizedMesh finest = full.to_mesh();
  std::mt19937 rng(7);
  LodMesh m = full;
  size_t at = pm.vsplits.size();
  for (int t = 0; t < trials; ++t) {
    const size_t n = std::uniform_int_distribution<size_t>(0, pm.vsplits.size())(rng);
    while (at > n) ASSERT_TRUE(m.coarsen(pm.vsplits[--at]).is_ok());
    while (at < n) ASSERT_TRUE(m.refine(pm.vsplits[at++]).is_ok());
    auto ref = extract_lod(pm, n);
    ASSERT_TRUE(ref.is_ok());
    EXPECT_EQ(m.positions(), ref->positions) << "LOD " << n;
    EXPECT_EQ(m.indices(), ref->indices) << "LOD " << n;
    EXPECT_TRUE(m.validate().is_ok()) << m.validate().message();
  }
  while (at < pm.vsplits.size()) ASSERT_TRUE(m.refine(pm.vsplits[at++]).is_ok());
  EXPECT_EQ(m.positions(), finest.positions);
  EXPECT_EQ(m.indices(), finest.indices);
}

void check_exact_reconstruction(const Built& b, uint32_t validate_every) {
  EXPECT_EQ(b.pm.full_vertices(), b.mesh.vertex_count());
  const QuantizedMesh full = check_every_lod(b.pm, validate_every);
  EXPECT_EQ(full.face_count(), b.mesh.face_count());
  EXPECT_EQ(test::triangle_keys(full), test::triangle_keys(b.mesh));
}

TEST(PmBuilderTest, TetrahedronMustNotCollapse) {
  const Built b = build(test::tetrahedron());
  EXPECT_TRUE(b.pm.vsplits.empty());
  EXPECT_EQ(b.pm.base_faces(), 4u);
  EXPECT_EQ(test::triangle_keys(b.pm.base), test::triangle_keys(b.mesh));
}

TEST(PmBuilderTest, FlatGridReachesTwoTrianglesWithZeroErrorAndCornersInPlace) {
  const Built b = build(test::grid_plane(4));  // planexy-like: 25 vertices, 32 faces
  check_exact_reconstruction(b, 1);
  const std::vector<uint32_t> counts = lod_face_counts(b.pm);
  const auto it = std::find(counts.begin(), counts.end(), 2u);
  ASSERT_NE(it, counts.end()) << "no LOD with 2 faces; base has " << b.pm.base_faces();
  const size_t n = size_t(it - counts.begin());
  const float error = n == 0 ? b.pm.base_error : b.pm.vsplits[n - 1].error;
  EXPECT_EQ(error, 0.0f);
  auto lod = extract_lod(b.pm, n);
  ASSERT_TRUE(lod.is_ok());
  const int32_t hi = b.quantizer.max_value();
  std::vector<std::array<int32_t, 3>> corners;
  for (uint32_t f = 0; f < 2; ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = lod->indices[3 * f + k];
      corners.push_back({lod->positions[3 * v], lod->positions[3 * v + 1], lod->positions[3 * v + 2]});
    }
  std::sort(corners.begin(), corners.end());
  corners.erase(std::unique(corners.begin(), corners.end()), corners.end());
  const std::vector<std::array<int32_t, 3>> expected{{0, 0, 0}, {0, hi, 0}, {hi, 0, 0}, {hi, hi, 0}};
  EXPECT_EQ(corners, expected);
}

// A plane has no error to report at any LOD, whatever the weights: the quadrics' rounding
// (large terms that cancel on the plane) must not show up as error (at a memoryless weight of
// 50 it once recorded 64).
TEST(PmBuilderTest, FlatGridRecordsNoErrorWhateverTheMemorylessWeight) {
  for (double weight : {0.0, 10.0, 50.0, 200.0, 1000.0}) {
    BuildOptions o;
    o.memoryless_weight = weight;
    const Built b = build(test::grid_plane(8), o);
    check_exact_reconstruction(b, 1);
    ASSERT_FALSE(b.pm.vsplits.empty());
    // The base is one triangle (a corner collapsed off the square: a large error); every LOD
    // from the two-triangle square up is exact.
    for (size_t i = 0; i < b.pm.vsplits.size(); ++i) {
      EXPECT_EQ(b.pm.vsplits[i].error, 0.0f) << "weight " << weight << ", split " << i;
      EXPECT_EQ(b.pm.vsplits[i].error_model, 0.0f) << "weight " << weight << ", split " << i;
    }
  }
}

TEST(PmBuilderTest, CubeKeepsItsEightCornersDownToTwelveFaces) {
  const Built b = build(test::subdivided_cube(4));
  check_exact_reconstruction(b, 1);
  const std::vector<uint32_t> counts = lod_face_counts(b.pm);
  const auto it = std::find(counts.begin(), counts.end(), 12u);
  ASSERT_NE(it, counts.end()) << "no LOD with 12 faces; base has " << b.pm.base_faces();
  const size_t n = size_t(it - counts.begin());
  auto lod = extract_lod(b.pm, n);
  ASSERT_TRUE(lod.is_ok());
  ASSERT_EQ(lod->vertex_count(), 8u);
  const int32_t hi = b.quantizer.max_value();
  for (uint32_t v = 0; v < 8; ++v)
    for (int a = 0; a < 3; ++a) {
      const int32_t x = lod->positions[3 * v + a];
      EXPECT_TRUE(x == 0 || x == hi) << "vertex " << v << " axis " << a << " at " << x;
    }
  // Zero up to rounding in the quadric sums: far below one grid step (a corner or edge vertex
  // off by one step would show as about a step).
  const float error_model = n == 0 ? b.pm.base_error_model : b.pm.vsplits[n - 1].error_model;
  EXPECT_LT(error_model, 1e-3 * b.quantizer.step);
}

TEST(PmBuilderTest, SphereAndCylinderReconstructExactly) {
  for (const Mesh& mesh : {test::uv_sphere(12, 16), test::open_cylinder(6, 12)}) {
    const Built b = build(mesh);
    EXPECT_GT(b.pm.vsplits.size(), 0u);
    check_exact_reconstruction(b, 1);
    check_coarsen_round_trip(b.pm, 20);
  }
}

TEST(PmBuilderTest, EveryMetricAndModeReconstructsExactly) {
  for (QuadricMetric metric : {QuadricMetric::kArea, QuadricMetric::kAreaAverage}) {
    for (CollapseMode mode : {CollapseMode::kFull, CollapseMode::kHalfEdge}) {
      BuildOptions o;
      o.metric = metric;
      o.mode = mode;
      const Built b = build(test::uv_sphere(10, 14), o);
      EXPECT_GT(b.pm.vsplits.size(), 100u);
      check_exact_reconstruction(b, 1);
    }
  }
}

// Six times the enclosed volume of a closed mesh (sum of p0 . (p1 x p2)), in grid units.
double six_volume(const QuantizedMesh& m) {
  double v = 0;
  for (size_t f = 0; f < m.indices.size(); f += 3) {
    Vec3 p[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = m.indices[f + k];
      p[k] = {double(m.positions[3 * i]), double(m.positions[3 * i + 1]),
              double(m.positions[3 * i + 2])};
    }
    v += dot(p[0], cross(p[1], p[2]));
  }
  return v;
}

// The volume constraint of the placement keeps a closed mesh's volume through the collapses
// (up to the grid snapping); without it the coarse sphere loses volume. The constraint is
// built from the star sums the builder keeps up to date, so this also checks those.
TEST(PmBuilderTest, VolumePreservingPlacementKeepsTheVolume) {
  const Mesh sphere = test::uv_sphere(24, 32);
  double drift[2];
  for (int preserve = 0; preserve < 2; ++preserve) {
    BuildOptions o = fast_build_options();
    o.preserve_volume = preserve == 1;
    const Built b = build(sphere, o);
    const double v0 = six_volume(b.mesh);
    const std::vector<uint32_t> faces = lod_face_counts(b.pm);
    const size_t n = size_t(std::upper_bound(faces.begin(), faces.end(), 100u) - faces.begin()) - 1;
    auto lod = extract_lod(b.pm, n);
    ASSERT_TRUE(lod.is_ok()) << lod.status().message();
    ASSERT_LE(lod->face_count(), 100u);
    drift[preserve] = std::fabs(six_volume(*lod) / v0 - 1);
  }
  // Measured: plain 4.7 %, preserving 0.7 % (6 % if the star sums are left stale).
  EXPECT_LT(drift[1], 0.015) << "plain " << drift[0];
  EXPECT_LT(drift[1], 0.25 * drift[0]);
}

TEST(PmBuilderTest, HalfEdgeCollapseKeepsSurvivorsInPlace) {
  BuildOptions o;
  o.mode = CollapseMode::kHalfEdge;
  const Built b = build(test::uv_sphere(10, 14), o);
  // Every base vertex sits on an input vertex position.
  std::vector<std::array<int32_t, 3>> input;
  for (uint32_t v = 0; v < b.mesh.vertex_count(); ++v)
    input.push_back({b.mesh.positions[3 * v], b.mesh.positions[3 * v + 1], b.mesh.positions[3 * v + 2]});
  std::sort(input.begin(), input.end());
  for (uint32_t v = 0; v < b.pm.base_vertices(); ++v) {
    const std::array<int32_t, 3> p{b.pm.base.positions[3 * v], b.pm.base.positions[3 * v + 1],
                                   b.pm.base.positions[3 * v + 2]};
    EXPECT_TRUE(std::binary_search(input.begin(), input.end(), p));
  }
  // And vs does not move when it splits.
  LodMesh m;
  ASSERT_TRUE(m.reset(b.pm.base).is_ok());
  for (const auto& s : b.pm.vsplits) {
    const Int3 before{m.positions()[3 * s.vs], m.positions()[3 * s.vs + 1], m.positions()[3 * s.vs + 2]};
    EXPECT_EQ(before, s.vs_position);
    ASSERT_TRUE(m.refine(s).is_ok());
  }
}

TEST(PmBuilderTest, MeshWithManyHolesReconstructsExactly) {
  // A bumpy grid with random faces removed: borders everywhere, bowties fixed by clean-up.
  const Mesh m = test::holed_bumpy_grid(16, 3);
  CleanReport report;
  auto clean = clean_mesh(m, &report);
  ASSERT_TRUE(clean.is_ok()) << clean.status().message();
  for (CollapseMode mode : {CollapseMode::kFull, CollapseMode::kHalfEdge}) {
    BuildOptions o;
    o.mode = mode;
    const Built b = build(*clean, o);
    EXPECT_GT(b.pm.vsplits.size(), 100u);
    check_exact_reconstruction(b, 1);
    check_coarsen_round_trip(b.pm, 30);
  }
}

TEST(PmBuilderTest, BaseFacesFloorIsHonoured) {
  BuildOptions o;
  o.base_faces = 100;
  const Built b = build(test::uv_sphere(12, 16), o);
  EXPECT_LE(b.pm.base_faces(), 100u);
  EXPECT_GE(b.pm.base_faces(), 98u);  // a collapse removes at most two faces
  check_exact_reconstruction(b, 4);
}

TEST(PmBuilderTest, RejectsNonManifoldInput) {
  Mesh m = test::tetrahedron();
  m.indices.insert(m.indices.end(), {0, 2, 1});  // a second face on directed edges of face 0
  auto q = fit_quantizer(m, 12);
  ASSERT_TRUE(q.is_ok());
  auto pm = build_progressive_mesh(quantize(m, *q), *q, {});
  EXPECT_FALSE(pm.is_ok());
}

// How many splits of `pm` find vs's coarse position (in the mesh the split applies to) off the
// placement lattice the coder would use at `shift` (on_placement_lattice: the nearest segment
// point, as VSPL encoding 2 codes j, plus whole steps); *long_edges counts the splits whose
// step exceeds 1 (for the others every point is on the lattice).
uint32_t off_lattice(const ProgressiveMesh& pm, int shift, uint32_t* long_edges) {
  LodMesh m;
  EXPECT_TRUE(m.reset(pm.base).is_ok());
  uint32_t off = 0;
  *long_edges = 0;
  for (const VertexSplit& s : pm.vsplits) {
    const int32_t* before = &m.positions()[3 * size_t(s.vs)];
    std::array<int64_t, 3> d;
    for (int k = 0; k < 3; ++k) d[size_t(k)] = int64_t(s.vt_position[size_t(k)]) - s.vs_position[size_t(k)];
    *long_edges += offset_step(d, shift) > 1;
    off += !on_placement_lattice(before, s.vs_position.data(), s.vt_position.data(), shift);
    if (!m.refine(s).is_ok()) {
      ADD_FAILURE() << "a split does not apply";
      break;
    }
  }
  return off;
}

// Lattice placement puts every coarse position on its split's coder lattice, at each shift the
// coder detects, and the PM still rebuilds the input exactly; the free placement does not
// (so the check can fail), and a shift the coder would not detect is refused.
// A fuzzer finding: coordinates near 1e38 made the model-unit error overflow a float (inf),
// which a .pm may not hold. Errors saturate at FLT_MAX instead.
TEST(PmBuilderTest, HugeCoordinatesGiveFiniteErrors) {
  const std::string obj =
      "v 0 0 0\nv 1 0 1.5e-43\nv 1.08e-19 0 0\nv 3 0 0\nv 3.2e-39 4.2e21 3.3e35\n"
      "v 8.457e37 8.457e37 8.457e37\nv 8.457e37 5.398e37 1.79e25\nv 1.86e25 2.78e-18 8.457e37\n"
      "v 7.92e37 4.23e21 215274704\nv 215274704 215274704 215700288\n"
      "v 1.53e-19 1.52e-19 1.53e-19\nv 5.9e-39 5.88e-39 0\n"
      "f 1 5 2\nf 2 5 6\nf 2 6 3\nf 3 6 7\nf 3 7 4\nf 4 7 8\n"
      "f 5 1 9\nf 9 1 6\nf 9 6 10\nf 10 6 7\nf 10 7 11\nf 11 7 8\n";
  Result<Mesh> input = mesh_io::parse_obj(obj);
  ASSERT_TRUE(input.is_ok()) << input.status().message();
  Result<Mesh> clean = clean_mesh(*input, nullptr);
  ASSERT_TRUE(clean.is_ok()) << clean.status().message();
  int built = 0;
  for (int bits : {10, 14, 24}) {
    for (QuadricMetric metric : {QuadricMetric::kArea, QuadricMetric::kAreaAverage}) {
      SCOPED_TRACE(std::to_string(bits) + " bits");
      Result<Quantizer> q = fit_quantizer(*clean, bits);
      ASSERT_TRUE(q.is_ok()) << q.status().message();
      BuildOptions options;
      options.metric = metric;
      Result<ProgressiveMesh> pm = build_progressive_mesh(quantize(*clean, *q), *q, options);
      if (!pm.is_ok()) continue;  // quantization may leave nothing to build
      ++built;
      EXPECT_TRUE(std::isfinite(pm->base_error) && std::isfinite(pm->base_error_model));
      for (const VertexSplit& s : pm->vsplits) {
        EXPECT_TRUE(std::isfinite(s.error) && std::isfinite(s.error_model));
      }
    }
  }
  EXPECT_GT(built, 0);
}

TEST(PmBuilderTest, LatticePlacementPutsEveryCoarseVertexOnTheCodersLattice) {
  auto sample = read_mesh(test::sample_path());
  ASSERT_TRUE(sample.is_ok()) << sample.status().message();
  auto clean = clean_mesh(*sample, nullptr);
  ASSERT_TRUE(clean.is_ok()) << clean.status().message();
  for (int shift = kOffsetStepShift; shift <= kMaxLatticeShift; ++shift) {
    SCOPED_TRACE(shift);
    BuildOptions o;
    o.lattice_placement = true;
    o.lattice_shift = shift;
    const Built b = build(*clean, o);
    ASSERT_GT(b.pm.vsplits.size(), 100u);
    check_exact_reconstruction(b, uint32_t(b.pm.vsplits.size() / 8));
    uint32_t long_edges = 0;
    EXPECT_EQ(off_lattice(b.pm, shift, &long_edges), 0u);
    EXPECT_GT(long_edges, b.pm.vsplits.size() / 2);
  }
  const Built plain = build(*clean);
  uint32_t long_edges = 0;
  EXPECT_GT(off_lattice(plain.pm, kOffsetStepShift, &long_edges), plain.pm.vsplits.size() / 4);
  BuildOptions bad;
  bad.lattice_placement = true;
  bad.lattice_shift = kMaxLatticeShift + 1;
  EXPECT_FALSE(build_progressive_mesh(plain.mesh, plain.quantizer, bad).is_ok());
}

// With a tolerance the builder may keep the free grid point where the lattice costs much more;
// the PM still rebuilds exactly, with fewer placements on the lattice than without one.
TEST(PmBuilderTest, LatticeToleranceKeepsSomeFreePlacements) {
  BuildOptions o;
  o.lattice_placement = true;
  o.lattice_tolerance = 0.1;
  const Built b = build(test::uv_sphere(24, 32), o);
  check_exact_reconstruction(b, 1);
  uint32_t long_edges = 0;
  const uint32_t off = off_lattice(b.pm, kOffsetStepShift, &long_edges);
  EXPECT_GT(off, 0u);
  EXPECT_LT(off, long_edges);
}

// The whole corpus (PMSTREAM_TEST_MESHES): import, clean, build, reconstruct exactly.
TEST(PmBuilderCorpusTest, EveryMeshReconstructsExactly) {
  std::vector<std::string> files = test::corpus_files();
  if (files.empty()) files.push_back(test::sample_path());
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    auto mesh = read_mesh(file);
    ASSERT_TRUE(mesh.is_ok()) << mesh.status().message();
    CleanReport report;
    auto clean = clean_mesh(*mesh, &report);
    ASSERT_TRUE(clean.is_ok()) << clean.status().message();
    const Built b = build(*clean);
    check_exact_reconstruction(b, uint32_t(std::max<size_t>(1, b.pm.vsplits.size() / 8)));
    check_coarsen_round_trip(b.pm, 6);
  }
}

// --- BuildStats: the counts that explain a poor simplification ------------------------------

// `part` scaled by `scale` and moved by `offset`, appended to `m` as a separate component.
void append_part(Mesh& m, const Mesh& part, float scale, std::array<float, 3> offset) {
  const uint32_t base = m.vertex_count();
  for (size_t i = 0; i < part.positions.size(); ++i) {
    m.positions.push_back(part.positions[i] * scale + offset[i % 3]);
  }
  for (uint32_t v : part.indices) m.indices.push_back(base + v);
}

// n unit cubes (12 faces each) on a grid with a gap of one cube between them.
Mesh separate_cubes(int n) {
  Mesh m;
  const Mesh cube = test::subdivided_cube(1);
  for (int i = 0; i < n; ++i) {
    append_part(m, cube, 1, {float(2 * (i % 10)), float(2 * (i / 10 % 10)), float(2 * (i / 100))});
  }
  return m;
}

// The causes add up to the totals the summary has always printed.
void expect_rejections_add_up(const BuildStats& s) {
  EXPECT_EQ(s.rejected_link,
            s.rejected_border + s.rejected_common + s.rejected_wing + s.rejected_valence);
  EXPECT_EQ(s.rejected_geometry, s.rejected_degenerate + s.rejected_foldover + s.rejected_needle);
}

TEST(PmBuilderStatsTest, ManySeparateCubesAreCountedAndAllEndAtTheirMinimum) {
  const Mesh mesh = separate_cubes(500);
  ASSERT_EQ(mesh.face_count(), 6000u);
  const Built b = build(mesh);
  EXPECT_EQ(b.pm.base_faces(), 2000u);
  EXPECT_EQ(b.stats.components, 500u);
  EXPECT_EQ(b.stats.closed_components, 500u);
  EXPECT_EQ(b.stats.closed_at_minimum, 500u);
  EXPECT_EQ(b.stats.open_at_minimum, 0u);
  EXPECT_EQ(b.stats.unsimplified_components, 0u);
  EXPECT_EQ(b.stats.small_components, 0u);
  EXPECT_EQ(b.stats.zero_area_faces, 0u);
  // What stops every cube is the tetrahedron case of the link condition.
  EXPECT_GT(b.stats.rejected_wing, b.stats.rejected_link / 2);
  expect_rejections_add_up(b.stats);
  check_exact_reconstruction(b, 100);
}

TEST(PmBuilderStatsTest, OneClosedMeshIsOneComponent) {
  const Built b = build(test::uv_sphere(12, 16));
  EXPECT_EQ(b.stats.components, 1u);
  EXPECT_EQ(b.stats.closed_components, 1u);
  EXPECT_EQ(b.stats.closed_at_minimum, b.pm.base_faces() == 4 ? 1u : 0u);
  EXPECT_EQ(b.stats.unsimplified_components, 0u);
  expect_rejections_add_up(b.stats);

  const Built open = build(test::open_cylinder(6, 12));
  EXPECT_EQ(open.stats.components, 1u);
  EXPECT_EQ(open.stats.closed_components, 0u);
  EXPECT_EQ(open.stats.closed_at_minimum, 0u);
  expect_rejections_add_up(open.stats);
}

TEST(PmBuilderStatsTest, TetrahedronIsUnsimplifiedAndAtItsMinimum) {
  const Built b = build(test::tetrahedron());
  EXPECT_EQ(b.stats.collapses, 0u);
  EXPECT_EQ(b.stats.components, 1u);
  EXPECT_EQ(b.stats.closed_at_minimum, 1u);
  EXPECT_EQ(b.stats.unsimplified_components, 1u);
  EXPECT_EQ(b.stats.unsimplified_faces, 4u);
  EXPECT_GT(b.stats.rejected_wing, 0u);
  EXPECT_EQ(b.stats.rejected_geometry, 0u);
  expect_rejections_add_up(b.stats);
}

TEST(PmBuilderStatsTest, TinyComponentsNextToALargeOneAreCountedAsSmall) {
  // A sphere spanning the grid, and 20 spheres about 3 grid steps across (14 bits).
  Mesh mesh = test::uv_sphere(20, 40);
  const Mesh tiny = test::uv_sphere(6, 8);
  const float step = 2.0f / float((1 << 14) - 1);
  for (int i = 0; i < 20; ++i) append_part(mesh, tiny, 1.5f * step, {0.1f * float(i), 0, 0});
  const Built b = build(mesh);
  EXPECT_EQ(b.stats.components, 21u);
  EXPECT_EQ(b.stats.closed_components, 21u);
  // Every tiny sphere that did not reach a tetrahedron is small; the large one never is.
  EXPECT_GT(b.stats.small_components, 0u);
  EXPECT_LE(b.stats.small_components, 20u);
  EXPECT_GE(b.stats.small_components + b.stats.closed_at_minimum, 20u);
  EXPECT_GT(b.stats.small_component_faces, 4 * b.stats.small_components);
  EXPECT_GT(b.stats.zero_area_faces, 0u);   // the tiny spheres flatten on the grid
  EXPECT_GT(b.stats.rejected_degenerate, 0u);
  expect_rejections_add_up(b.stats);
  // (Not check_exact_reconstruction: the input's own zero-area faces come back as such.)
  EXPECT_EQ(b.pm.full_vertices(), b.mesh.vertex_count());
}

TEST(PmBuilderStatsTest, CountsZeroAreaInputFaces) {
  // Three triangles of a strip and a zero-area triangle on its bottom border:
  //   3 ----------- 4
  //   | \         / |
  //   |   \     /   |
  //   0 --- 1 ----- 2      face (0, 2, 1) lies on the line 0-1-2
  Mesh m;
  for (float x : {0.0f, 1.0f, 2.0f}) m.positions.insert(m.positions.end(), {x, 0, 0});
  for (float x : {0.0f, 2.0f}) m.positions.insert(m.positions.end(), {x, 1, 0});
  m.indices = {0, 1, 3, 1, 2, 4, 1, 4, 3, 0, 2, 1};
  ASSERT_TRUE(is_oriented_manifold(m.indices.data(), m.face_count(), m.vertex_count()));
  const Built b = build(m);
  EXPECT_EQ(b.stats.zero_area_faces, 1u);
  EXPECT_EQ(b.stats.components, 1u);
  EXPECT_EQ(b.stats.closed_components, 0u);
  expect_rejections_add_up(b.stats);
}

TEST(PmBuilderStatsTest, CountingChangesNothingBuilt) {
  // The stats are optional: the same PM with and without them.
  const Mesh mesh = separate_cubes(20);
  auto q = fit_quantizer(mesh, 14);
  ASSERT_TRUE(q.is_ok());
  const QuantizedMesh grid = quantize(mesh, *q);
  BuildStats stats;
  auto with = build_progressive_mesh(grid, *q, {}, &stats);
  auto without = build_progressive_mesh(grid, *q, {});
  ASSERT_TRUE(with.is_ok() && without.is_ok());
  EXPECT_EQ(with->base.positions, without->base.positions);
  EXPECT_EQ(with->base.indices, without->base.indices);
  ASSERT_EQ(with->vsplits.size(), without->vsplits.size());
  for (size_t i = 0; i < with->vsplits.size(); ++i) {
    const VertexSplit &x = with->vsplits[i], &y = without->vsplits[i];
    EXPECT_TRUE(x.vs == y.vs && x.vl == y.vl && x.vr == y.vr && x.vs_position == y.vs_position &&
                x.vt_position == y.vt_position && x.error == y.error)
        << "split " << i;
  }
  EXPECT_EQ(stats.components, 20u);
}

}  // namespace
}  // namespace pm
