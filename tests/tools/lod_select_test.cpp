#include "client/cli/lod_select.h"

#include <gtest/gtest.h>

namespace pm::cli {
namespace {

// Only counts and errors matter to choose_lod: a base of 4 vertices and 4 faces, then splits
// adding 2, 1, 2, 2 faces with errors 0.5, 0.5, 0.2, 0.
ProgressiveMesh counts_only_pm() {
  ProgressiveMesh pm;
  pm.base.positions.assign(4 * 3, 0);
  pm.base.indices.assign(4 * 3, 0);
  pm.base_error_model = 1.0f;
  const float errors[] = {0.5f, 0.5f, 0.2f, 0.0f};
  const bool two_faces[] = {true, false, true, true};
  for (int i = 0; i < 4; ++i) {
    VertexSplit s;
    s.vs = 0;
    s.vl = 1;
    s.vr = two_faces[i] ? 2 : kInvalidIndex;
    s.error_model = errors[i];
    pm.vsplits.push_back(s);
  }
  return pm;  // faces after n splits: 4, 6, 7, 9, 11
}

LodChoice choose(LodTarget::Kind kind, uint64_t count, double error = 0) {
  LodTarget t;
  t.kind = kind;
  t.count = count;
  t.error = error;
  return choose_lod(counts_only_pm(), t);
}

TEST(LodSelectTest, AllTakesEverySplit) { EXPECT_EQ(choose(LodTarget::Kind::kAll, 0).vsplits, 4u); }

TEST(LodSelectTest, MaxFacesTakesTheFinestLodWithin) {
  using K = LodTarget::Kind;
  EXPECT_EQ(choose(K::kMaxFaces, 4).vsplits, 0u);
  EXPECT_EQ(choose(K::kMaxFaces, 5).vsplits, 0u);
  EXPECT_EQ(choose(K::kMaxFaces, 6).vsplits, 1u);
  EXPECT_EQ(choose(K::kMaxFaces, 8).vsplits, 2u);
  EXPECT_EQ(choose(K::kMaxFaces, 11).vsplits, 4u);
  EXPECT_EQ(choose(K::kMaxFaces, 1000).vsplits, 4u);
  EXPECT_TRUE(choose(K::kMaxFaces, 4).satisfied);
  const LodChoice below = choose(K::kMaxFaces, 3);
  EXPECT_FALSE(below.satisfied);
  EXPECT_EQ(below.vsplits, 0u);
}

TEST(LodSelectTest, MaxVerticesTakesTheFinestLodWithin) {
  using K = LodTarget::Kind;
  EXPECT_EQ(choose(K::kMaxVertices, 4).vsplits, 0u);
  EXPECT_EQ(choose(K::kMaxVertices, 6).vsplits, 2u);
  EXPECT_EQ(choose(K::kMaxVertices, 100).vsplits, 4u);
  EXPECT_FALSE(choose(K::kMaxVertices, 3).satisfied);
}

TEST(LodSelectTest, MaxErrorTakesTheCoarsestLodMeetingIt) {
  using K = LodTarget::Kind;
  EXPECT_EQ(choose(K::kMaxError, 0, 2.0).vsplits, 0u);  // the base already meets it
  EXPECT_EQ(choose(K::kMaxError, 0, 1.0).vsplits, 0u);
  EXPECT_EQ(choose(K::kMaxError, 0, 0.7).vsplits, 1u);
  EXPECT_EQ(choose(K::kMaxError, 0, 0.5).vsplits, 1u);  // first of the two 0.5 LODs
  EXPECT_EQ(choose(K::kMaxError, 0, 0.3).vsplits, 3u);
  EXPECT_EQ(choose(K::kMaxError, 0, 0.0).vsplits, 4u);
  EXPECT_TRUE(choose(K::kMaxError, 0, 0.0).satisfied);
}

TEST(LodSelectTest, MaxErrorOnAPartialPmTakesAllThereIs) {
  ProgressiveMesh pm = counts_only_pm();
  pm.vsplits.resize(2);  // errors 0.5, 0.5 received
  LodTarget t;
  t.kind = LodTarget::Kind::kMaxError;
  t.error = 0.1;
  const LodChoice c = choose_lod(pm, t);
  EXPECT_FALSE(c.satisfied);
  EXPECT_EQ(c.vsplits, 2u);
  EXPECT_DOUBLE_EQ(lod_error_model(pm, 2), 0.5);
}

}  // namespace
}  // namespace pm::cli
