#include "client/lib/render_mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>
#include <span>
#include <string>

#include "client_test_util.h"

namespace pm {
namespace {

using test::Buffers;
using test::RendererCopy;
using test::same_floats;

void expect_buffers_equal(const RenderMesh& m, const Buffers& ref, const std::string& where) {
  EXPECT_TRUE(same_floats(m.positions(), ref.positions)) << where << ": positions";
  EXPECT_TRUE(same_floats(m.normals(), ref.normals)) << where << ": normals";
  EXPECT_EQ(m.faces(), ref.faces) << where << ": faces";
}

Buffers reference(const ProgressiveMesh& pm, size_t lod) {
  Result<QuantizedMesh> m = extract_lod(pm, lod);
  EXPECT_TRUE(m.is_ok()) << m.status().message();
  return m ? test::rebuild(*m, pm.quantizer) : Buffers{};
}

// Moves m to LOD n with single refines / coarsens.
void go_to(RenderMesh& m, const ProgressiveMesh& pm, size_t n) {
  while (m.splits_applied() > n) ASSERT_TRUE(m.coarsen(pm.vsplits[m.splits_applied() - 1]).is_ok());
  while (m.splits_applied() < n) ASSERT_TRUE(m.refine(pm.vsplits[m.splits_applied()]).is_ok());
}

// A random walk over the LODs; after each step the renderer's copy, updated only by the
// ChangeSet, must equal a rebuild from scratch, and nothing listed may be unchanged.
TEST(RenderMeshTest, ChangesAreExactlyWhatDiffersFromAFullRebuild) {
  for (const test::NamedPm& p : test::test_pms()) {
    SCOPED_TRACE(p.name);
    const ProgressiveMesh& pm = p.pm;
    const size_t n = pm.vsplits.size();
    ASSERT_GT(n, 0u);
    RenderMesh m;
    ASSERT_TRUE(m.reset(pm.base, pm.quantizer).is_ok());
    RendererCopy gpu;
    std::mt19937 rng(7);
    uint32_t steps = 0;
    for (int step = 0; step < 14; ++step) {
      // Steps of every size: one split, small hops, and long jumps both ways.
      const size_t lod = m.splits_applied();
      size_t target;
      switch (step % 4) {
        case 0: target = std::min(n, lod + 1); break;
        case 1: target = lod > 0 ? lod - 1 : 1; break;
        case 2: target = rng() % (n + 1); break;
        default: target = std::min(n, lod + rng() % 40); break;
      }
      go_to(m, pm, target);
      const ChangeSet ch = m.take_changes();
      EXPECT_EQ(ch.vertex_count, pm.base_vertices() + target);
      EXPECT_EQ(ch.face_count, lod_face_counts(pm)[target]);
      EXPECT_EQ(gpu.apply(ch, m), 0u) << "step " << step << ": listed elements that did not change";
      const Buffers ref = reference(pm, target);
      EXPECT_TRUE(same_floats(gpu.positions, ref.positions)) << "step " << step;
      EXPECT_TRUE(same_floats(gpu.normals, ref.normals)) << "step " << step;
      EXPECT_EQ(gpu.faces, ref.faces) << "step " << step;
      expect_buffers_equal(m, ref, "step " + std::to_string(step));
      ++steps;
    }
    EXPECT_TRUE(m.take_changes().empty()) << "no change without a step";
    EXPECT_TRUE(m.lod().validate().is_ok());
  }
}

// Integer normals are the area-weighted normals: compare with double precision in model space.
TEST(RenderMeshTest, NormalsMatchAreaWeightedNormalsInModelSpace) {
  for (const test::NamedPm& p : test::test_pms()) {
    SCOPED_TRACE(p.name);
    RenderMesh m;
    ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
    const size_t lod = p.pm.vsplits.size() * 2 / 3;
    go_to(m, p.pm, lod);
    m.take_changes();
    Result<QuantizedMesh> q = extract_lod(p.pm, lod);
    ASSERT_TRUE(q.is_ok());
    const std::vector<double> ref = test::model_space_normals(*q, p.pm.quantizer);
    uint32_t compared = 0;
    for (size_t i = 0; i < ref.size(); i += 3) {
      if (ref[i] == 0 && ref[i + 1] == 0 && ref[i + 2] == 0) continue;
      const double dot = ref[i] * m.normals()[i] + ref[i + 1] * m.normals()[i + 1] +
                         ref[i + 2] * m.normals()[i + 2];
      EXPECT_GT(dot, 1 - 1e-5) << "vertex " << i / 3;
      ++compared;
    }
    EXPECT_GT(compared, m.vertex_count() * 9 / 10);
    // normal_of(), computed on demand, is bitwise the buffer's normal.
    for (uint32_t v = 0; v < m.vertex_count(); ++v) {
      const std::array<float, 3> n = m.normal_of(v);
      ASSERT_EQ(std::memcmp(n.data(), &m.normals()[3 * size_t(v)], sizeof n), 0) << "vertex " << v;
    }
  }
}

// Going away from an LOD and back gives bitwise the same buffers, and so no change at all.
TEST(RenderMeshTest, RoundTripsToRandomLodsGiveIdenticalBuffers) {
  for (const test::NamedPm& p : test::test_pms()) {
    SCOPED_TRACE(p.name);
    const size_t n = p.pm.vsplits.size();
    RenderMesh m;
    ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
    std::mt19937 rng(11);
    for (int trip = 0; trip < 6; ++trip) {
      const size_t a = rng() % (n + 1), b = rng() % (n + 1);
      go_to(m, p.pm, a);
      m.take_changes();
      const std::vector<float> pos = m.positions(), nrm = m.normals();
      const std::vector<uint32_t> faces = m.faces();
      go_to(m, p.pm, b);
      go_to(m, p.pm, a);
      const ChangeSet ch = m.take_changes();
      EXPECT_TRUE(ch.empty()) << "trip " << a << " -> " << b << " -> " << a;
      EXPECT_EQ(ch.corners_changed, 0u);
      EXPECT_TRUE(same_floats(m.positions(), pos));
      EXPECT_TRUE(same_floats(m.normals(), nrm));
      EXPECT_EQ(m.faces(), faces);
    }
  }
}

// Takes the changes of both meshes, which must be in the same state and list the same.
void expect_same_takes(RenderMesh& batch, RenderMesh& single, const std::string& where) {
  const ChangeSet cb = batch.take_changes(), cs = single.take_changes();
  ASSERT_EQ(batch.lod().indices(), single.lod().indices()) << where;
  ASSERT_EQ(batch.lod().positions(), single.lod().positions()) << where;
  EXPECT_EQ(cb.positions, cs.positions) << where;
  EXPECT_EQ(cb.normals, cs.normals) << where;
  EXPECT_EQ(cb.faces, cs.faces) << where;
  EXPECT_TRUE(same_floats(batch.normals(), single.normals())) << where;
}

// refine(span) walks the fans of coming splits ahead once the mesh has kWalkFaces (32768)
// faces (common/fan_prefetch.h): only loads, so a batch refine must give exactly what single
// refines give, batch after batch, on a mesh past that size (open: the walks turn at borders).
TEST(RenderMeshTest, BatchRefinesOfALargeMeshEqualSingleRefines) {
  const test::NamedPm p = test::make_named_pm("open_cylinder(130,160)", test::open_cylinder(130, 160));
  const size_t n = p.pm.vsplits.size();
  ASSERT_GT(lod_face_counts(p.pm).back(), 40000u);
  RenderMesh batch, single;
  ASSERT_TRUE(batch.reset(p.pm.base, p.pm.quantizer).is_ok());
  ASSERT_TRUE(single.reset(p.pm.base, p.pm.quantizer).is_ok());
  for (size_t k = 0; k < n;) {
    const size_t count = std::min<size_t>(n - k, 4096);
    size_t applied = 0;
    ASSERT_TRUE(batch.refine(std::span<const VertexSplit>(p.pm.vsplits).subspan(k, count), &applied)
                    .is_ok());
    ASSERT_EQ(applied, count);
    for (size_t i = k; i < k + count; ++i) ASSERT_TRUE(single.refine(p.pm.vsplits[i]).is_ok());
    k += count;
    expect_same_takes(batch, single, "after " + std::to_string(k));
  }
  expect_buffers_equal(batch, reference(p.pm, n), "full mesh");
  EXPECT_TRUE(batch.lod().validate().is_ok());
}

// coarsen(span) walks the fans of the coming vt and vs ahead in the same way: batch after
// batch down to the base, it must give exactly what single coarsens give, on a mesh past
// kWalkFaces and below it.
TEST(RenderMeshTest, BatchCoarsensEqualSingleCoarsens) {
  const test::NamedPm p = test::make_named_pm("open_cylinder(130,160)", test::open_cylinder(130, 160));
  const size_t n = p.pm.vsplits.size();
  RenderMesh batch, single;
  ASSERT_TRUE(batch.reset(p.pm.base, p.pm.quantizer).is_ok());
  ASSERT_TRUE(single.reset(p.pm.base, p.pm.quantizer).is_ok());
  ASSERT_TRUE(batch.refine(p.pm.vsplits, nullptr).is_ok());
  ASSERT_TRUE(single.refine(p.pm.vsplits, nullptr).is_ok());
  batch.take_changes();
  single.take_changes();
  const std::span<const VertexSplit> all(p.pm.vsplits);
  for (size_t k = n; k > 0;) {
    const size_t count = std::min<size_t>(k, 3000);
    size_t undone = 0;
    ASSERT_TRUE(batch.coarsen(all.subspan(k - count, count), &undone).is_ok());
    ASSERT_EQ(undone, count);
    for (size_t i = k; i-- > k - count;) ASSERT_TRUE(single.coarsen(p.pm.vsplits[i]).is_ok());
    k -= count;
    ASSERT_EQ(batch.splits_applied(), k);
    expect_same_takes(batch, single, "at " + std::to_string(k));
  }
  expect_buffers_equal(batch, reference(p.pm, 0), "base mesh");
  EXPECT_TRUE(batch.lod().validate().is_ok());
}

// A record that does not undo the last split applied: refused, and nothing undone.
TEST(RenderMeshTest, BatchCoarsenStopsAtARefusedRecord) {
  const test::NamedPm p = test::make_named_pm("open_cylinder(40,30)", test::open_cylinder(40, 30));
  const size_t n = p.pm.vsplits.size();
  ASSERT_GT(n, 20u);
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  ASSERT_TRUE(m.refine(std::span<const VertexSplit>(p.pm.vsplits).first(n - 10), nullptr).is_ok());
  m.take_changes();
  const std::vector<uint32_t> faces = m.lod().indices();
  std::vector<VertexSplit> mangled(p.pm.vsplits.begin(), p.pm.vsplits.end() - 10);
  mangled.back().vs = 1u << 30;  // the first one undone
  size_t undone = 99;
  EXPECT_FALSE(m.coarsen(mangled, &undone).is_ok());
  EXPECT_EQ(undone, 0u);
  EXPECT_EQ(m.splits_applied(), n - 10);
  EXPECT_EQ(m.lod().indices(), faces);
  EXPECT_TRUE(m.take_changes().empty());
  // A bad record fifth from the end: the four after it are undone.
  mangled.back() = p.pm.vsplits[n - 11];
  mangled[mangled.size() - 5].vs = 1u << 30;
  EXPECT_FALSE(m.coarsen(mangled, &undone).is_ok());
  EXPECT_EQ(undone, 4u);
  EXPECT_EQ(m.splits_applied(), n - 14);
  // The right ones: all undone.
  EXPECT_TRUE(m.coarsen(std::span<const VertexSplit>(p.pm.vsplits).first(n - 14), &undone).is_ok());
  EXPECT_EQ(undone, n - 14);
  EXPECT_EQ(m.splits_applied(), 0u);
  m.take_changes();
  expect_buffers_equal(m, reference(p.pm, 0), "base mesh");
}

// take_changes() walks the dirty vertices and faces in index order (a bitmap for many, a sort
// for few) and keeps each vertex's flags beside its normal sum: per-batch takes on a mesh large
// enough for the bitmap, down again (slots reused) and up, must list exactly what differs from
// a rebuild. From 32768 faces (kWalkFaces in render_mesh.cpp) refine(span) walks the fans
// ahead, and from 131072 (kTakePrefetchFaces) take_changes() takes its prefetching path: the
// second mesh is past both.
void check_batch_takes_after_coarsening(const test::NamedPm& p) {
  SCOPED_TRACE(p.name);
  const size_t n = p.pm.vsplits.size();
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  RendererCopy gpu;
  EXPECT_EQ(gpu.apply(m.take_changes(), m), 0u);
  auto refine_to = [&](size_t target, size_t batch) {
    while (m.splits_applied() < target) {
      const size_t k = m.splits_applied(), count = std::min(target - k, batch);
      ASSERT_TRUE(m.refine(std::span<const VertexSplit>(p.pm.vsplits).subspan(k, count), nullptr)
                      .is_ok());
      EXPECT_EQ(gpu.apply(m.take_changes(), m), 0u) << "after " << m.splits_applied();
    }
  };
  auto expect_rebuild = [&](const std::string& where) {
    const Buffers ref = reference(p.pm, m.splits_applied());
    EXPECT_TRUE(same_floats(gpu.positions, ref.positions)) << where;
    EXPECT_TRUE(same_floats(gpu.normals, ref.normals)) << where;
    EXPECT_EQ(gpu.faces, ref.faces) << where;
  };
  refine_to(n, 4096);
  expect_rebuild("full mesh");
  go_to(m, p.pm, n / 3);
  EXPECT_EQ(gpu.apply(m.take_changes(), m), 0u);
  expect_rebuild("coarsened");
  refine_to(n / 3 + 5, 1);  // few dirty elements in a large mesh: the sorted path
  refine_to(n, 777);
  expect_rebuild("refined again");
  EXPECT_TRUE(m.lod().validate().is_ok());
}

TEST(RenderMeshTest, BatchTakesAfterCoarseningAreExact) {
  check_batch_takes_after_coarsening(
      test::make_named_pm("open_cylinder(130,160)", test::open_cylinder(130, 160)));
}

TEST(RenderMeshTest, BatchTakesAfterCoarseningAreExactOnAMeshPastThePrefetchSize) {
  const test::NamedPm p = test::make_named_pm("open_cylinder(280,240)", test::open_cylinder(280, 240));
  const Result<QuantizedMesh> full = extract_lod(p.pm, p.pm.vsplits.size());
  ASSERT_TRUE(full.is_ok());
  ASSERT_GE(full->face_count(), 131072u);
  check_batch_takes_after_coarsening(p);
}

TEST(RenderMeshTest, FirstTakeListsEverything) {
  const test::NamedPm& p = test::test_pms().front();
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  const ChangeSet ch = m.take_changes();
  const std::vector<IndexRange> all_v = {{0, p.pm.base_vertices()}};
  EXPECT_EQ(ch.positions, all_v);
  EXPECT_EQ(ch.normals, all_v);
  EXPECT_EQ(ch.faces, (std::vector<IndexRange>{{0, p.pm.base_faces()}}));
  EXPECT_EQ(range_total(ch.faces), p.pm.base_faces());
}

// One split: its positions are vs and vt, its new faces are listed, moved corners counted.
TEST(RenderMeshTest, OneSplitListsItsVerticesAndFaces) {
  const test::NamedPm& p = test::test_pms().front();
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  m.take_changes();
  const VertexSplit& s = p.pm.vsplits[0];
  ASSERT_TRUE(m.refine(s).is_ok());
  const ChangeSet ch = m.take_changes();
  const uint32_t vt = p.pm.base_vertices();
  const Int3 vs_before{p.pm.base.positions[3 * s.vs], p.pm.base.positions[3 * s.vs + 1],
                       p.pm.base.positions[3 * s.vs + 2]};
  std::vector<IndexRange> expected;
  if (s.vs_position != vs_before) expected.push_back({s.vs, s.vs + 1});
  if (!expected.empty() && expected.back().end == vt) {
    expected.back().end = vt + 1;
  } else {
    expected.push_back({vt, vt + 1});
  }
  EXPECT_EQ(ch.positions, expected);
  EXPECT_EQ(ch.faces.back(), (IndexRange{p.pm.base_faces(), p.pm.base_faces() + s.face_count()}));
  EXPECT_GE(ch.normals.size(), 1u);
}

TEST(RenderMeshTest, RefusedSplitsChangeNothing) {
  const test::NamedPm& p = test::test_pms().front();
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  m.take_changes();
  VertexSplit off_grid = p.pm.vsplits[0];
  off_grid.vt_position[1] = 1 << 14;  // one past the 14-bit grid
  const Status st = m.refine(off_grid);
  EXPECT_EQ(st.code(), StatusCode::kCorrupt);
  EXPECT_NE(st.message().find("grid"), std::string::npos) << st.message();
  VertexSplit not_adjacent = p.pm.vsplits[0];
  not_adjacent.vs = m.vertex_count() + 5;
  EXPECT_FALSE(m.refine(not_adjacent).is_ok());
  EXPECT_FALSE(m.coarsen(p.pm.vsplits[0]).is_ok()) << "nothing to coarsen";
  EXPECT_EQ(m.splits_applied(), 0u);
  EXPECT_TRUE(m.take_changes().empty());
  EXPECT_TRUE(m.lod().validate().is_ok());
}

TEST(RenderMeshTest, RejectsOffGridBase) {
  QuantizedMesh base = test::make_named_pm("tetrahedron", test::tetrahedron()).pm.base;
  Quantizer q;
  q.bits = 8;  // the base is on a 14-bit grid
  RenderMesh m;
  const Status st = m.reset(base, q);
  EXPECT_EQ(st.code(), StatusCode::kCorrupt);
  EXPECT_NE(st.message().find("off the 8-bit grid"), std::string::npos) << st.message();
}

// On a mesh of ~10k vertices a frame of one split lists a few ids out of thousands (the sorted
// path of the change lists, where the walk above mostly takes the bitmap path).
TEST(RenderMeshTest, SingleSplitFramesOnALargerMeshAreExact) {
  struct {
    ProgressiveMesh pm;
  } p{test::make_built_pm(test::uv_sphere(100, 100))};
  const size_t n = p.pm.vsplits.size();
  ASSERT_GT(p.pm.full_vertices(), 9000u);
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  go_to(m, p.pm, n - 20);
  RendererCopy gpu;
  EXPECT_EQ(gpu.apply(m.take_changes(), m), 0u);
  for (int step = 0; step < 40; ++step) {
    go_to(m, p.pm, step % 3 == 2 ? m.splits_applied() - 1 : m.splits_applied() + 1);
    const ChangeSet ch = m.take_changes();
    EXPECT_LT(range_total(ch.positions), 4u);
    EXPECT_EQ(gpu.apply(ch, m), 0u) << "step " << step;
    EXPECT_TRUE(same_floats(gpu.positions, m.positions()));
    EXPECT_TRUE(same_floats(gpu.normals, m.normals()));
    EXPECT_EQ(gpu.faces, m.faces());
  }
  const Buffers ref = reference(p.pm, m.splits_applied());
  EXPECT_TRUE(same_floats(gpu.positions, ref.positions));
  EXPECT_TRUE(same_floats(gpu.normals, ref.normals));
  EXPECT_EQ(gpu.faces, ref.faces);
}

TEST(RenderMeshTest, RejectsNonManifoldBaseAndStaysEmpty) {
  const test::NamedPm& p = test::test_pms().front();
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  RenderMesh m;
  ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
  QuantizedMesh bad = p.pm.base;
  bad.indices.insert(bad.indices.end(), bad.indices.begin(), bad.indices.begin() + 3);  // face twice
  EXPECT_EQ(m.reset(bad, p.pm.quantizer).code(), StatusCode::kCorrupt);
  EXPECT_EQ(m.vertex_count(), 0u);
  EXPECT_EQ(m.face_count(), 0u);
  EXPECT_FALSE(m.refine(p.pm.vsplits[0]).is_ok());
  EXPECT_TRUE(m.take_changes().empty());
}

// Mangled records (a wrong, swapped, missing or repeated wing, a wrong vs) through the three
// ways of applying a split (RenderMesh::refine, LodMesh::refine, LodMesh::refine given the
// fan): a refused one gets the same message from each and changes nothing; an accepted one
// gives the same mesh and coarsens back exactly.
TEST(RenderMeshTest, MangledSplitsAreRefusedAlikeAndChangeNothing) {
  std::mt19937 rng(7);
  size_t refused = 0, accepted = 0;
  for (size_t pi = 0; pi < std::min<size_t>(4, test::test_pms().size()); ++pi) {
    const test::NamedPm& p = test::test_pms()[pi];
    RenderMesh m;
    LodMesh a, b;
    ASSERT_TRUE(m.reset(p.pm.base, p.pm.quantizer).is_ok());
    ASSERT_TRUE(a.reset(p.pm.base).is_ok());
    ASSERT_TRUE(b.reset(p.pm.base).is_ok());
    const size_t steps = std::min<size_t>(p.pm.vsplits.size(), 150);
    std::vector<uint32_t> fan;
    for (size_t i = 0; i < steps; ++i) {
      const VertexSplit& real = p.pm.vsplits[i];
      const uint32_t nv = m.vertex_count();
      const QuantizedMesh before = a.to_mesh();
      std::vector<std::array<uint64_t, 3>> sums(nv);
      for (uint32_t v = 0; v < nv; ++v) sums[v] = m.normal_sum(v);
      for (int k = 0; k < 8; ++k) {
        VertexSplit s = real;
        const uint32_t r = uint32_t(rng() % nv);
        switch (k) {
          case 0: s.vl = r; break;
          case 1: s.vr = r; break;
          case 2: std::swap(s.vl, s.vr); break;
          case 3: s.vl = kInvalidIndex; break;
          case 4: s.vr = kInvalidIndex; break;
          case 5: s.vl = s.vr; break;
          case 6: s.vs = r; break;
          default: s.vl = s.vs; break;
        }
        const std::string where = p.name + " split " + std::to_string(i) + " variant " +
                                  std::to_string(k);
        const Status sm = m.refine(s);
        const Status sa = a.refine(s);
        b.corners_around(s.vs, fan);
        const Status sb = b.refine(s, fan);
        ASSERT_EQ(sm.is_ok(), sa.is_ok()) << where << ": " << sm.message() << " / " << sa.message();
        ASSERT_EQ(sa.is_ok(), sb.is_ok()) << where << ": " << sa.message() << " / " << sb.message();
        EXPECT_EQ(sm.message(), sa.message()) << where;
        EXPECT_EQ(sa.message(), sb.message()) << where;
        if (sa.is_ok()) {
          ++accepted;
          EXPECT_EQ(m.lod().indices(), a.indices()) << where;
          EXPECT_EQ(a.indices(), b.indices()) << where;
          ASSERT_TRUE(m.coarsen(s).is_ok()) << where;
          ASSERT_TRUE(a.coarsen(s).is_ok()) << where;
          ASSERT_TRUE(b.coarsen(s).is_ok()) << where;
        } else {
          ++refused;
          EXPECT_EQ(sa.code(), StatusCode::kCorrupt) << where;
        }
        for (const LodMesh* l : {&m.lod(), static_cast<const LodMesh*>(&a), static_cast<const LodMesh*>(&b)}) {
          ASSERT_EQ(l->indices(), before.indices) << where;
          ASSERT_EQ(l->positions(), before.positions) << where;
          ASSERT_TRUE(l->validate().is_ok()) << where;
        }
        ASSERT_EQ(m.vertex_count(), nv) << where;
        for (uint32_t v = 0; v < nv; ++v) ASSERT_EQ(m.normal_sum(v), sums[v]) << where << " vertex " << v;
      }
      ASSERT_TRUE(m.refine(real).is_ok());
      ASSERT_TRUE(a.refine(real).is_ok());
      b.corners_around(real.vs, fan);
      ASSERT_TRUE(b.refine(real, fan).is_ok());
    }
    m.take_changes();
    expect_buffers_equal(m, reference(p.pm, steps), p.name);
  }
  EXPECT_GT(refused, 0u);
  RecordProperty("mangled_refused", int(refused));
  RecordProperty("mangled_accepted", int(accepted));
}

}  // namespace
}  // namespace pm
