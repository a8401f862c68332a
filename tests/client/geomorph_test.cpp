#include "client/lib/geomorph.h"

#include <gtest/gtest.h>

#include <cmath>

#include "client/lib/morph_clock.h"
#include "client/lib/streaming_mesh.h"
#include "client_test_util.h"

namespace pm {
namespace {

// Feeds the whole of a test .pm to `m`.
void feed_whole(const test::NamedPm& p, StreamingMesh* m) {
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  ASSERT_TRUE(m->feed(p.bytes.data(), p.bytes.size()).is_ok());
}

// What a renderer does with take_changes(): its copies of the buffers follow the changes.
void follow_changes(const ChangeSet& ch, const RenderMesh& r, std::vector<float>* pos,
                    std::vector<float>* nrm) {
  pos->resize(3 * size_t(ch.vertex_count));
  nrm->resize(3 * size_t(ch.vertex_count));
  for (IndexRange c : ch.positions) {
    std::copy(&r.positions()[3 * c.begin], &r.positions()[3 * c.end], &(*pos)[3 * c.begin]);
  }
  for (IndexRange c : ch.normals) {
    std::copy(&r.normals()[3 * c.begin], &r.normals()[3 * c.end], &(*nrm)[3 * c.begin]);
  }
}

// Ancestor in LOD i of every vertex of LOD j, computed from the splits alone.
std::vector<uint32_t> ancestors(const ProgressiveMesh& pm, size_t i, size_t j) {
  const uint32_t nv_i = pm.base_vertices() + uint32_t(i);
  std::vector<uint32_t> anc(pm.base_vertices() + j);
  for (uint32_t v = 0; v < anc.size(); ++v) anc[v] = v < nv_i ? v : anc[pm.vsplits[v - pm.base_vertices()].vs];
  return anc;
}

// Full arrays at alpha: LOD j's buffers with the geomorph applied.
void evaluate_full(const Geomorph& g, const RenderMesh& at_j, float alpha, std::vector<float>& pos,
                   std::vector<float>& nrm) {
  pos = at_j.positions();
  nrm = at_j.normals();
  g.evaluate(alpha, pos.data(), nrm.data());
}

struct Lods {
  size_t i, j;
};

std::vector<Lods> lod_pairs(size_t n) {
  return {{0, n}, {0, 1}, {n / 4, n / 2}, {n / 2, n / 2 + 1}, {n / 3, n}, {n - 1, n}, {n / 2, n / 2}};
}

TEST(GeomorphTest, EndsAreTheTwoLodsExactly) {
  for (const test::NamedPm& p : test::test_pms()) {
    SCOPED_TRACE(p.name);
    const ProgressiveMesh& pm = p.pm;
    StreamingMesh m;
    ASSERT_TRUE(m.feed(p.bytes.data(), p.bytes.size()).is_ok());
    for (const Lods& l : lod_pairs(pm.vsplits.size())) {
      SCOPED_TRACE("LOD " + std::to_string(l.i) + " -> " + std::to_string(l.j));
      Result<Geomorph> g = m.geomorph(l.i, l.j);
      ASSERT_TRUE(g.is_ok()) << g.status().message();
      ASSERT_EQ(m.lod(), l.j);
      m.take_changes();
      EXPECT_EQ(g->lod_from(), l.i);
      EXPECT_EQ(g->lod_to(), l.j);
      EXPECT_EQ(g->vertex_count(), m.render().vertex_count());

      Result<QuantizedMesh> lod_i = extract_lod(pm, l.i), lod_j = extract_lod(pm, l.j);
      ASSERT_TRUE(lod_i.is_ok() && lod_j.is_ok());
      const test::Buffers ref_i = test::rebuild(*lod_i, pm.quantizer);
      const test::Buffers ref_j = test::rebuild(*lod_j, pm.quantizer);
      const std::vector<uint32_t> anc = ancestors(pm, l.i, l.j);
      std::vector<float> pos, nrm;

      // alpha = 0: every vertex sits on its ancestor, with its normal: LOD i exactly.
      evaluate_full(*g, m.render(), 0.0f, pos, nrm);
      for (uint32_t v = 0; v < anc.size(); ++v) {
        for (int a = 0; a < 3; ++a) {
          ASSERT_EQ(pos[3 * v + a], ref_i.positions[3 * anc[v] + a]) << "vertex " << v;
          ASSERT_EQ(nrm[3 * v + a], ref_i.normals[3 * anc[v] + a]) << "vertex " << v;
        }
      }
      // ... and LOD j's faces seen through the ancestors are LOD i's faces, the new ones flat.
      const std::vector<uint32_t>& faces = m.render().faces();
      for (uint32_t f = 0; f < faces.size() / 3; ++f) {
        const uint32_t a = anc[faces[3 * f]], b = anc[faces[3 * f + 1]], c = anc[faces[3 * f + 2]];
        if (f < lod_i->face_count()) {
          ASSERT_EQ(a, lod_i->indices[3 * f]);
          ASSERT_EQ(b, lod_i->indices[3 * f + 1]);
          ASSERT_EQ(c, lod_i->indices[3 * f + 2]);
        } else {
          ASSERT_TRUE(a == b || b == c || a == c) << "face " << f << " is not degenerate";
        }
      }
      // alpha = 1: LOD j exactly.
      evaluate_full(*g, m.render(), 1.0f, pos, nrm);
      EXPECT_TRUE(test::same_floats(pos, ref_j.positions));
      EXPECT_TRUE(test::same_floats(nrm, ref_j.normals));
      // Only vertices that differ between the ends are stored.
      for (size_t k = 0; k < g->vertices().size(); ++k) {
        const bool same_p = std::equal(&g->start_positions()[3 * k], &g->start_positions()[3 * k + 3],
                                       &g->end_positions()[3 * k]);
        const bool same_n = std::equal(&g->start_normals()[3 * k], &g->start_normals()[3 * k + 3],
                                       &g->end_normals()[3 * k]);
        EXPECT_FALSE(same_p && same_n);
        if (k > 0) {
          EXPECT_LT(g->vertices()[k - 1], g->vertices()[k]);
        }
      }
      if (l.i == l.j) {
        EXPECT_TRUE(g->vertices().empty());
      } else {
        EXPECT_GE(g->vertices().size(), l.j - l.i);
      }
    }
  }
}

TEST(GeomorphTest, BetweenTheEndsVerticesMoveOnTheirSegments) {
  const test::NamedPm& p = test::test_pms()[3];
  StreamingMesh m;
  ASSERT_NO_FATAL_FAILURE(feed_whole(p, &m));
  const size_t n = p.pm.vsplits.size();
  Result<Geomorph> g = m.geomorph(n / 5, n);
  ASSERT_TRUE(g.is_ok());
  m.take_changes();
  std::vector<float> pos, nrm;
  for (float alpha : {0.25f, 0.5f, 0.9f}) {
    evaluate_full(*g, m.render(), alpha, pos, nrm);
    for (size_t k = 0; k < g->vertices().size(); ++k) {
      const uint32_t v = g->vertices()[k];
      double len = 0;
      for (int a = 0; a < 3; ++a) {
        const double s = g->start_positions()[3 * k + a], e = g->end_positions()[3 * k + a];
        const double expected = s + alpha * (e - s);
        EXPECT_NEAR(pos[3 * v + a], expected, 1e-6 * (1 + std::abs(s) + std::abs(e)));
        EXPECT_GE(pos[3 * v + a], std::min(s, e) - 1e-6);
        EXPECT_LE(pos[3 * v + a], std::max(s, e) + 1e-6);
        len += double(nrm[3 * v + a]) * nrm[3 * v + a];
      }
      EXPECT_NEAR(len, 1.0, 1e-5) << "normal of vertex " << v;
    }
  }
}

TEST(GeomorphTest, RefusesBadLods) {
  const test::NamedPm& p = test::test_pms()[0];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  StreamingMesh m;
  EXPECT_EQ(m.geomorph(0, 1).status().code(), StatusCode::kInvalidArgument) << "no mesh yet";
  ASSERT_TRUE(m.feed(p.bytes.data(), p.bytes.size()).is_ok());
  const size_t n = p.pm.vsplits.size();
  EXPECT_EQ(m.geomorph(2, 1).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.geomorph(0, n + 1).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.lod(), n) << "a refused geomorph does not move the mesh";
}

TEST(MorphClockTest, RampsFromZeroToOneAndFinishes) {
  const MorphClock linear(1000, 200, MorphRamp::kLinear);
  EXPECT_EQ(linear.alpha(900), 0.0f);
  EXPECT_EQ(linear.alpha(1000), 0.0f);
  EXPECT_FLOAT_EQ(linear.alpha(1050), 0.25f);
  EXPECT_FLOAT_EQ(linear.alpha(1100), 0.5f);
  EXPECT_FALSE(linear.finished(1199));
  EXPECT_EQ(linear.alpha(1200), 1.0f);
  EXPECT_TRUE(linear.finished(1200));
  const MorphClock smooth(0, 100, MorphRamp::kSmoothstep);
  EXPECT_FLOAT_EQ(smooth.alpha(50), 0.5f);
  EXPECT_FLOAT_EQ(smooth.alpha(25), 0.15625f);  // 3/16 - 2/64
  float last = 0;
  for (double t = 0; t <= 100; t += 5) {
    EXPECT_GE(smooth.alpha(t), last);
    last = smooth.alpha(t);
  }
  EXPECT_TRUE(MorphClock(0, 0).finished(0)) << "zero duration";
  EXPECT_TRUE(MorphClock().finished(-1));

  const MorphClock back(1000, 200, MorphRamp::kLinear, /*backwards=*/true);
  EXPECT_EQ(back.alpha(900), 1.0f);
  EXPECT_FLOAT_EQ(back.alpha(1050), 0.75f);
  EXPECT_FALSE(back.finished(1199));
  EXPECT_EQ(back.alpha(1200), 0.0f);
  EXPECT_TRUE(back.finished(1200));
}

// The time-driven helper: refine to j and morph; alpha follows the clock, and once finished
// the renderer's buffers are LOD j.
TEST(MorphClockTest, RefineAndMorphEndsAtTheTargetLod) {
  const test::NamedPm& p = test::test_pms()[3];
  StreamingMesh m;
  ASSERT_NO_FATAL_FAILURE(feed_whole(p, &m));
  const size_t n = p.pm.vsplits.size();
  ASSERT_TRUE(m.go_to_lod(n / 2).is_ok());
  m.take_changes();
  std::vector<float> pos = m.render().positions(), nrm = m.render().normals();
  Result<TimedGeomorph> tm = m.refine_and_morph(n, 300, 5000, MorphRamp::kLinear);
  ASSERT_TRUE(tm.is_ok()) << tm.status().message();
  EXPECT_EQ(m.lod(), n);
  const ChangeSet& ch = m.take_changes();
  // The renderer's copy follows the changes, then the morph writes the moving vertices.
  follow_changes(ch, m.render(), &pos, &nrm);
  EXPECT_EQ(tm->evaluate(5000, pos.data(), nrm.data()), 0.0f);
  EXPECT_FALSE(tm->finished(5100));
  EXPECT_FLOAT_EQ(tm->evaluate(5150, pos.data(), nrm.data()), 0.5f);
  EXPECT_FALSE(test::same_floats(pos, m.render().positions()));
  EXPECT_EQ(tm->evaluate(5300, pos.data(), nrm.data()), 1.0f);
  EXPECT_TRUE(tm->finished(5300));
  EXPECT_TRUE(test::same_floats(pos, m.render().positions()));
  EXPECT_TRUE(test::same_floats(nrm, m.render().normals()));

  // Not finer than now: just goes there, already finished.
  Result<TimedGeomorph> down = m.refine_and_morph(n / 3, 300, 6000);
  ASSERT_TRUE(down.is_ok());
  EXPECT_EQ(m.lod(), n / 3);
  EXPECT_TRUE(down->finished(6000));
  EXPECT_TRUE(down->morph.vertices().empty());
  EXPECT_EQ(down->final_lod, n / 3);
}

// The way back: the mesh stays at j while alpha runs from 1 to 0, the renderer's copy goes
// from LOD j to LOD i's look, and go_to_lod(final_lod) then gives LOD i's buffers exactly.
TEST(MorphClockTest, CoarsenAndMorphEndsAtTheCoarserLod) {
  const test::NamedPm& p = test::test_pms()[3];
  StreamingMesh m;
  ASSERT_NO_FATAL_FAILURE(feed_whole(p, &m));
  const size_t n = p.pm.vsplits.size();
  const size_t i = n / 4;
  ASSERT_TRUE(m.go_to_lod(i).is_ok());
  m.take_changes();
  const std::vector<float> pos_i = m.render().positions(), nrm_i = m.render().normals();
  ASSERT_TRUE(m.go_to_lod(n).is_ok());
  m.take_changes();
  std::vector<float> pos = m.render().positions(), nrm = m.render().normals();

  Result<TimedGeomorph> tm = m.coarsen_and_morph(i, 300, 5000, MorphRamp::kLinear);
  ASSERT_TRUE(tm.is_ok()) << tm.status().message();
  EXPECT_EQ(m.lod(), n) << "the mesh stays at j while the morph runs";
  EXPECT_EQ(tm->final_lod, i);
  const ChangeSet& ch = m.take_changes();
  ASSERT_EQ(size_t(ch.vertex_count), pos.size() / 3);
  follow_changes(ch, m.render(), &pos, &nrm);
  EXPECT_EQ(tm->evaluate(5000, pos.data(), nrm.data()), 1.0f);
  EXPECT_TRUE(test::same_floats(pos, m.render().positions())) << "starts at LOD j";
  EXPECT_FLOAT_EQ(tm->evaluate(5150, pos.data(), nrm.data()), 0.5f);
  EXPECT_FALSE(tm->finished(5299));
  EXPECT_EQ(tm->evaluate(5300, pos.data(), nrm.data()), 0.0f);
  ASSERT_TRUE(tm->finished(5300));
  // LOD i's look: every vertex of LOD j sits where its ancestor is in LOD i.
  for (uint32_t v = 0; v < pos_i.size() / 3; ++v) {
    for (int c = 0; c < 3; ++c) ASSERT_EQ(pos[3 * v + c], pos_i[3 * v + c]) << "vertex " << v;
  }
  ASSERT_TRUE(m.go_to_lod(tm->final_lod).is_ok());
  EXPECT_EQ(m.lod(), i);
  m.take_changes();
  EXPECT_TRUE(test::same_floats(m.render().positions(), pos_i));
  EXPECT_TRUE(test::same_floats(m.render().normals(), nrm_i));

  // Not coarser than now: just goes there, already finished.
  Result<TimedGeomorph> up = m.coarsen_and_morph(n / 2, 300, 6000);
  ASSERT_TRUE(up.is_ok());
  EXPECT_EQ(m.lod(), n / 2);
  EXPECT_TRUE(up->finished(6000));
  EXPECT_EQ(up->final_lod, n / 2);
}

}  // namespace
}  // namespace pm
