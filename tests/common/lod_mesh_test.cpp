// LodMesh's fan walk for a split (plan_refine: last_fan() and fan_ring()) against the corner
// table walked the slow way, and the three refine paths against each other.
#include "common/lod_mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/corner_table.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "test_meshes.h"

namespace pm {
namespace {

ProgressiveMesh build(const Mesh& mesh) {
  auto q = fit_quantizer(mesh, 14);
  EXPECT_TRUE(q.is_ok()) << q.status().message();
  auto pm = build_progressive_mesh(quantize(mesh, *q), *q, fast_build_options());
  EXPECT_TRUE(pm.is_ok()) << pm.status().message();
  return pm.is_ok() ? std::move(pm).value() : ProgressiveMesh{};
}

// The ring fan_ring() documents: face i of the fan is (vs, ring[i + 1], ring[i]).
std::vector<uint32_t> expected_ring(const LodMesh& m, const std::vector<uint32_t>& fan) {
  const std::vector<uint32_t>& ix = m.indices();
  std::vector<uint32_t> ring;
  for (uint32_t c : fan) ring.push_back(ix[prev_corner(c)]);
  // turn_next (corner_table.h) from the plain opposite: the face across (vs, a) of the last one.
  const uint32_t o = m.opposite(prev_corner(fan.back()));
  const bool closed = o != kInvalidIndex && prev_corner(o) == fan.front();
  ring.push_back(closed ? ring.front() : ix[next_corner(fan.back())]);
  return ring;
}

// Every split of pm through plan_refine() + commit_refine(), checking the walk (two walks at
// once, and with set_fans_prefetched() one), and through refine(split) and refine(split, fan)
// on two other meshes: the same mesh at every step.
void check_walks(const ProgressiveMesh& pm) {
  LodMesh planned, one_way, plain, given;
  ASSERT_TRUE(planned.reset(pm.base).is_ok());
  ASSERT_TRUE(one_way.reset(pm.base).is_ok());
  one_way.set_fans_prefetched(true);
  ASSERT_TRUE(plain.reset(pm.base).is_ok());
  ASSERT_TRUE(given.reset(pm.base).is_ok());
  std::vector<uint32_t> fan;
  size_t open = 0;
  for (size_t i = 0; i < pm.vsplits.size(); ++i) {
    const VertexSplit& s = pm.vsplits[i];
    planned.corners_around(s.vs, fan);
    ASSERT_FALSE(fan.empty());
    const std::vector<uint32_t> ring = expected_ring(planned, fan);
    open += ring.front() != ring.back();
    // fan_corners(): the same corners, an open fan from its start, a closed one from anywhere.
    std::vector<uint32_t> both_ways;
    planned.fan_corners(s.vs, both_ways);
    ASSERT_EQ(both_ways.size(), fan.size()) << "split " << i;
    const auto first = std::find(fan.begin(), fan.end(), both_ways.front());
    ASSERT_TRUE(first == fan.begin() || (ring.front() == ring.back() && first != fan.end()))
        << "split " << i;
    std::rotate(both_ways.begin(), both_ways.end() - (first - fan.begin()), both_ways.end());
    ASSERT_EQ(both_ways, fan) << "split " << i;
    LodMesh::SplitPlan plan;
    Status error;
    ASSERT_TRUE(planned.plan_refine(s, &plan, &error)) << "split " << i << ": " << error.message();
    // The walk may start a closed fan anywhere (two walks at once from the corner of vs):
    // from last_fan_start() on, it is corners_around's cycle, and its ring that ring rotated.
    const std::span<const uint32_t> walked = planned.last_fan();
    const size_t start = planned.last_fan_start();
    const bool closed = ring.front() == ring.back();
    ASSERT_TRUE(start == 0 || (closed && start < walked.size())) << "split " << i;
    std::vector<uint32_t> from_start(walked.begin(), walked.end());
    std::rotate(from_start.begin(), from_start.begin() + std::ptrdiff_t(start), from_start.end());
    ASSERT_EQ(from_start, fan) << "split " << i;
    std::vector<uint32_t> walked_ring(planned.fan_ring(), planned.fan_ring() + fan.size() + 1);
    if (closed) {
      ASSERT_EQ(walked_ring.front(), walked_ring.back()) << "split " << i;
    }
    std::rotate(walked_ring.begin(), walked_ring.begin() + std::ptrdiff_t(start),
                walked_ring.end() - 1);
    walked_ring.back() = closed ? walked_ring.front() : walked_ring.back();
    ASSERT_EQ(walked_ring, ring) << "split " << i;
    planned.commit_refine(s, plan);
    LodMesh::SplitPlan plan1;
    ASSERT_TRUE(one_way.plan_refine(s, &plan1, &error)) << "split " << i;
    ASSERT_EQ(one_way.last_fan_start(), 0u) << "split " << i;
    const std::span<const uint32_t> walked1 = one_way.last_fan();
    ASSERT_EQ(std::vector<uint32_t>(walked1.begin(), walked1.end()), fan) << "split " << i;
    ASSERT_EQ(std::vector<uint32_t>(one_way.fan_ring(), one_way.fan_ring() + fan.size() + 1), ring)
        << "split " << i;
    one_way.commit_refine(s, plan1);
    ASSERT_TRUE(plain.refine(s).is_ok()) << "split " << i;
    std::vector<uint32_t> given_fan;
    given.fan_corners(s.vs, given_fan);  // a closed fan rotated: refine(split, fan) takes it too
    ASSERT_TRUE(given.refine(s, given_fan).is_ok()) << "split " << i;
    ASSERT_EQ(planned.indices(), plain.indices()) << "split " << i;
    ASSERT_EQ(planned.opposite_nexts(), plain.opposite_nexts()) << "split " << i;
    ASSERT_EQ(one_way.indices(), plain.indices()) << "split " << i;
    ASSERT_EQ(one_way.opposite_nexts(), plain.opposite_nexts()) << "split " << i;
    ASSERT_EQ(given.indices(), plain.indices()) << "split " << i;
    ASSERT_EQ(given.opposite_nexts(), plain.opposite_nexts()) << "split " << i;
  }
  EXPECT_TRUE(planned.validate().is_ok()) << planned.validate().message();
  EXPECT_EQ(planned.positions(), plain.positions());
  if (open > 0) SUCCEED() << open << " open fans";
}

TEST(LodMeshTest, PlanRefineWalksTheFanAndRingOfVsOnClosedAndOpenMeshes) {
  check_walks(build(test::uv_sphere(12, 16)));
  check_walks(build(test::open_cylinder(8, 12)));
  // A bumpy grid with random faces removed: open fans everywhere.
  const Mesh m = test::holed_bumpy_grid(16, 3);
  CleanReport report;
  auto clean = clean_mesh(m, &report);
  ASSERT_TRUE(clean.is_ok()) << clean.status().message();
  check_walks(build(*clean));
  auto sample = read_mesh(test::sample_path());
  ASSERT_TRUE(sample.is_ok()) << sample.status().message();
  auto sample_clean = clean_mesh(*sample, &report);
  ASSERT_TRUE(sample_clean.is_ok()) << sample_clean.status().message();
  check_walks(build(*sample_clean));
}

// A vertex of valence k (a cone over a k-gon, closed by the base or open), split at every pair
// of wings a few apart: fans above the 63 faces of the vectorized wing search and above the
// room the walk starts with, and fans at the most and past the most (61) that the two walks
// at once take before the one-way walk takes over.
TEST(LodMeshTest, HighValenceFansSplitAlikeOnEveryPath) {
  for (const uint32_t k : {5u, 30u, 60u, 61u, 62u, 63u, 64u, 70u, 200u}) {
    for (const bool closed : {true, false}) {
      SCOPED_TRACE(testing::Message() << "valence " << k << (closed ? " closed" : " open"));
      QuantizedMesh base;
      base.positions = {500, 500, 900};  // apex 0
      for (uint32_t i = 0; i < k; ++i) {
        const double a = 2 * M_PI * i / k;
        base.positions.push_back(int32_t(500 + 400 * std::cos(a)));
        base.positions.push_back(int32_t(500 + 400 * std::sin(a)));
        base.positions.push_back(100);
      }
      // (Listed from the middle: the apex keeps a corner of the last face listed, so the walk
      // of an open fan starts in its middle and goes both ways.)
      const uint32_t rim = closed ? k : k - 1;
      for (uint32_t j = 0; j < rim; ++j) {
        const uint32_t i = (j + rim / 2 + 1) % rim;
        base.indices.insert(base.indices.end(), {0, 1 + i, 1 + (i + 1) % k});
      }
      if (closed) {  // the base: a fan round an extra centre vertex below
        const uint32_t c = k + 1;
        base.positions.insert(base.positions.end(), {500, 500, 50});
        for (uint32_t i = 0; i < k; ++i) base.indices.insert(base.indices.end(), {c, 1 + (i + 1) % k, 1 + i});
      }
      for (const uint32_t gap : {1u, 3u, k / 2}) {
        ProgressiveMesh pm;
        pm.base = base;
        VertexSplit s;
        s.vs = 0;
        s.vl = 1;
        s.vr = 1 + std::min(gap, k - 1);
        s.vs_position = {500, 500, 950};
        s.vt_position = {510, 490, 800};
        pm.vsplits.push_back(s);
        check_walks(pm);
      }
    }
  }
}

}  // namespace
}  // namespace pm

namespace pm {
namespace {

TEST(LodMeshTest, AMeshWithoutCoarseningLogRefinesAlikeAndRefusesToCoarsen) {
  const ProgressiveMesh pm = build(test::uv_sphere(12, 16));
  ASSERT_GT(pm.vsplits.size(), 20u);
  LodMesh logged, unlogged;
  unlogged.set_coarsenable(false);
  ASSERT_TRUE(logged.reset(pm.base).is_ok());
  ASSERT_TRUE(unlogged.reset(pm.base).is_ok());
  unlogged.reserve(pm.full_vertices(), 4 * pm.full_vertices());
  for (const VertexSplit& s : pm.vsplits) {
    ASSERT_TRUE(logged.refine(s).is_ok());
    ASSERT_TRUE(unlogged.refine(s).is_ok());
  }
  EXPECT_EQ(unlogged.positions(), logged.positions());
  EXPECT_EQ(unlogged.indices(), logged.indices());
  const Status refused = unlogged.coarsen(pm.vsplits.back());
  ASSERT_FALSE(refused.is_ok());
  EXPECT_NE(refused.message().find("no coarsening log"), std::string::npos);
  EXPECT_EQ(unlogged.positions(), logged.positions());  // unchanged by the refusal
  EXPECT_TRUE(logged.coarsen(pm.vsplits.back()).is_ok());
}

}  // namespace
}  // namespace pm
