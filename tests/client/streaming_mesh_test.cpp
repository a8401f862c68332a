#include "client/lib/streaming_mesh.h"

#include <gtest/gtest.h>

#include <random>

#include "client_test_util.h"
#include "proto/pm_test_helpers.h"

namespace pm {
namespace {

using test::same_floats;

// The mesh's buffers (after take_changes) must be those of extract_lod at its LOD.
void expect_at_lod(StreamingMesh& m, const ProgressiveMesh& pm, size_t lod) {
  ASSERT_EQ(m.lod(), lod);
  m.take_changes();
  Result<QuantizedMesh> q = extract_lod(pm, lod);
  ASSERT_TRUE(q.is_ok()) << q.status().message();
  const test::Buffers ref = test::rebuild(*q, pm.quantizer);
  EXPECT_TRUE(same_floats(m.render().positions(), ref.positions)) << "LOD " << lod;
  EXPECT_TRUE(same_floats(m.render().normals(), ref.normals)) << "LOD " << lod;
  EXPECT_EQ(m.render().faces(), ref.faces) << "LOD " << lod;
}

size_t splits_in_first_batches(const std::vector<uint8_t>& bytes, size_t batches) {
  PmStreamDecoder d;
  EXPECT_TRUE(d.feed(bytes.data(), bytes.size()).is_ok());
  size_t n = 0, seen = 0;
  while (auto e = d.next_event()) {
    if (auto* b = std::get_if<VsplitBatch>(&*e); b && seen++ < batches) n += b->vsplits.size();
  }
  return n;
}

TEST(StreamingMeshTest, FeedingWholeGivesTheFullMesh) {
  for (const test::NamedPm& p : test::test_pms()) {
    SCOPED_TRACE(p.name);
    StreamingMesh m;
    ASSERT_TRUE(m.feed(p.bytes.data(), p.bytes.size()).is_ok()) << m.status().message();
    ASSERT_TRUE(m.finish().is_ok());
    EXPECT_TRUE(m.complete());
    EXPECT_EQ(m.splits_received(), p.pm.vsplits.size());
    expect_at_lod(m, p.pm, p.pm.vsplits.size());
  }
}

// Byte by byte (and in random slices) the mesh refines as each batch completes, and ends
// with bitwise the buffers of the whole feed.
TEST(StreamingMeshTest, FeedingByteByByteEqualsFeedingWhole) {
  const test::NamedPm& p = test::test_pms()[3];  // the bundled sample
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  StreamingMesh whole;
  ASSERT_TRUE(whole.feed(p.bytes.data(), p.bytes.size()).is_ok());
  whole.take_changes();

  StreamingMesh bytewise;
  size_t last_lod = 0, lod_changes = 0;
  for (size_t i = 0; i < p.bytes.size(); ++i) {
    ASSERT_TRUE(bytewise.feed(&p.bytes[i], 1).is_ok()) << "byte " << i << ": " << bytewise.status().message();
    if (bytewise.has_mesh() && bytewise.lod() != last_lod) {
      EXPECT_GT(bytewise.lod(), last_lod);
      EXPECT_EQ(bytewise.lod(), bytewise.splits_received()) << "follows the stream";
      last_lod = bytewise.lod();
      ++lod_changes;
    }
  }
  ASSERT_TRUE(bytewise.finish().is_ok());
  EXPECT_GT(lod_changes, 3u) << "refined batch by batch";
  bytewise.take_changes();
  EXPECT_TRUE(same_floats(bytewise.render().positions(), whole.render().positions()));
  EXPECT_TRUE(same_floats(bytewise.render().normals(), whole.render().normals()));
  EXPECT_EQ(bytewise.render().faces(), whole.render().faces());

  std::mt19937 rng(3);
  StreamingMesh sliced;
  for (size_t at = 0; at < p.bytes.size();) {
    const size_t n = std::min<size_t>(p.bytes.size() - at, 1 + rng() % 700);
    ASSERT_TRUE(sliced.feed(&p.bytes[at], n).is_ok());
    at += n;
  }
  sliced.take_changes();
  EXPECT_EQ(sliced.render().faces(), whole.render().faces());
  EXPECT_TRUE(same_floats(sliced.render().positions(), whole.render().positions()));
}

TEST(StreamingMeshTest, DecodedEventsEqualBytes) {
  const test::NamedPm& p = test::test_pms()[2];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  PmStreamDecoder d;
  ASSERT_TRUE(d.feed(p.bytes.data(), p.bytes.size()).is_ok());
  StreamingMesh m;
  while (auto e = d.next_event()) ASSERT_TRUE(m.push(std::move(*e)).is_ok()) << m.status().message();
  EXPECT_TRUE(m.complete());
  expect_at_lod(m, p.pm, p.pm.vsplits.size());
}

// A damaged byte in the third batch: the decoder refuses the chunk, the mesh keeps the first
// two batches, and every later feed returns the same error.
TEST(StreamingMeshTest, CorruptBatchKeepsTheLastGoodLod) {
  const test::NamedPm& p = test::test_pms()[3];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  std::vector<uint8_t> bytes = p.bytes;
  std::vector<test::RawChunk> vspl;
  for (const test::RawChunk& c : test::walk_chunks(bytes)) {
    if (c.type == kChunkVspl) vspl.push_back(c);
  }
  ASSERT_GT(vspl.size(), 3u);
  bytes[vspl[2].payload() + vspl[2].length / 2] ^= 0x10;
  StreamingMesh m;
  const Status st = m.feed(bytes.data(), bytes.size());
  EXPECT_EQ(st.code(), StatusCode::kCorrupt);
  EXPECT_NE(st.message().find("CRC"), std::string::npos) << st.message();
  const size_t good = splits_in_first_batches(p.bytes, 2);
  EXPECT_EQ(m.splits_received(), good);
  expect_at_lod(m, p.pm, good);
  EXPECT_EQ(m.feed(bytes.data(), 1).message(), st.message()) << "the error sticks";
  EXPECT_TRUE(m.go_to_lod(good / 2).is_ok()) << "the LODs received stay usable";
  expect_at_lod(m, p.pm, good / 2);
}

// A batch that is valid for the format but whose split does not fit the mesh (vl is not next
// to vs): found when applied; the whole batch is undone.
TEST(StreamingMeshTest, SplitThatDoesNotFitUndoesItsBatch) {
  const test::NamedPm& p = test::test_pms()[3];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  PmStreamDecoder d;
  ASSERT_TRUE(d.feed(p.bytes.data(), p.bytes.size()).is_ok());
  StreamingMesh m;
  size_t batches = 0, good = 0;
  Status st;
  while (auto e = d.next_event()) {
    if (auto* b = std::get_if<VsplitBatch>(&*e); b && batches++ == 3) {
      // vl := a vertex of the mesh at that point that is not next to vs.
      const size_t k = b->first_index + b->vsplits.size() / 2;
      VertexSplit& s = b->vsplits[k - b->first_index];
      LodMesh probe;
      ASSERT_TRUE(probe.reset(p.pm.base).is_ok());
      for (size_t i = 0; i < k; ++i) ASSERT_TRUE(probe.refine(p.pm.vsplits[i]).is_ok());
      std::vector<uint32_t> fan;
      probe.corners_around(s.vs, fan);
      std::vector<bool> near(probe.vertex_count(), false);
      for (uint32_t c : fan) {
        for (uint32_t j = 0; j < 3; ++j) near[probe.corner_vertex(c - c % 3 + j)] = true;
      }
      uint32_t far = 0;
      while (near[far] || far == s.vr) ++far;
      s.vl = far;
      good = m.splits_received();
      st = m.push(std::move(*e));
      break;
    }
    ASSERT_TRUE(m.push(std::move(*e)).is_ok()) << m.status().message();
  }
  ASSERT_FALSE(st.is_ok()) << "the bad split was applied";
  EXPECT_EQ(st.code(), StatusCode::kCorrupt);
  EXPECT_NE(st.message().find("batch 3"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("kept at LOD " + std::to_string(good)), std::string::npos) << st.message();
  EXPECT_EQ(m.splits_received(), good);
  expect_at_lod(m, p.pm, good);
  EXPECT_TRUE(m.render().lod().validate().is_ok());
}

TEST(StreamingMeshTest, EventsOutOfOrderAreRefused) {
  const test::NamedPm& p = test::test_pms()[0];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  PmStreamDecoder d;
  ASSERT_TRUE(d.feed(p.bytes.data(), p.bytes.size()).is_ok());
  std::vector<PmEvent> events;
  while (auto e = d.next_event()) events.push_back(std::move(*e));
  ASSERT_GE(events.size(), 4u);
  {
    StreamingMesh m;
    const Status st = m.push(events[1]);  // base before header
    EXPECT_NE(st.message().find("before the header"), std::string::npos) << st.message();
    EXPECT_FALSE(m.has_mesh());
  }
  {
    StreamingMesh m;
    ASSERT_TRUE(m.push(events[0]).is_ok());
    ASSERT_TRUE(m.push(events[1]).is_ok());
    const Status st = m.push(events[3]);  // skips batch 0
    EXPECT_NE(st.message().find("expected the batch starting at split 0"), std::string::npos)
        << st.message();
    EXPECT_EQ(m.lod(), 0u);
  }
  {
    StreamingMesh m;
    ASSERT_TRUE(m.push(events[0]).is_ok());
    ASSERT_TRUE(m.push(events[1]).is_ok());
    const Status st = m.push(PmDone{});
    EXPECT_NE(st.message().find("DONE after 0 of"), std::string::npos) << st.message();
  }
}

TEST(StreamingMeshTest, TruncatedStreamIsAnErrorAtFinish) {
  const test::NamedPm& p = test::test_pms()[3];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  const std::vector<test::RawChunk> chunks = test::walk_chunks(p.bytes);
  StreamingMesh m;
  const size_t cut = chunks[4].offset + 5;  // inside a VSPL chunk
  ASSERT_TRUE(m.feed(p.bytes.data(), cut).is_ok());
  const size_t lod = m.lod();
  const Status st = m.finish();
  EXPECT_EQ(st.code(), StatusCode::kTruncated) << st.message();
  EXPECT_EQ(m.lod(), lod);
  expect_at_lod(m, p.pm, lod);
}

// set_target / go_to_lod choose as choose_lod over the whole PM does, and give extract_lod.
TEST(StreamingMeshTest, JumpsByFacesVerticesAndErrorMatchExtractLod) {
  for (const test::NamedPm& p : test::test_pms()) {
    SCOPED_TRACE(p.name);
    StreamingMesh m;
    ASSERT_TRUE(m.feed(p.bytes.data(), p.bytes.size()).is_ok());
    const std::vector<uint32_t> faces = lod_face_counts(p.pm);
    const size_t n = p.pm.vsplits.size();
    std::vector<LodTarget> targets;
    for (double f : {0.0, 0.1, 0.5, 0.9}) {
      targets.push_back({LodTarget::Kind::kMaxFaces, uint64_t(faces[size_t(f * n)]) + 1, 0});
      targets.push_back({LodTarget::Kind::kMaxVertices, p.pm.base_vertices() + uint64_t(f * n), 0});
      targets.push_back({LodTarget::Kind::kMaxError, 0, lod_error_model(p.pm, size_t(f * n))});
    }
    targets.push_back({LodTarget::Kind::kMaxFaces, 1, 0});  // below the base: unsatisfied
    targets.push_back({LodTarget::Kind::kAll, 0, 0});
    for (const LodTarget& t : targets) {
      const LodChoice expected = choose_lod(p.pm, t);
      EXPECT_EQ(m.choose(t).vsplits, expected.vsplits);
      EXPECT_EQ(m.choose(t).satisfied, expected.satisfied);
      ASSERT_TRUE(m.set_target(t).is_ok());
      expect_at_lod(m, p.pm, expected.vsplits);
    }
    EXPECT_FALSE(m.go_to_lod(n + 1).is_ok());
    ASSERT_TRUE(m.go_to_lod(n / 3).is_ok());
    expect_at_lod(m, p.pm, n / 3);
  }
}

// A target set before the data stops refinement there while the rest keeps arriving.
TEST(StreamingMeshTest, TargetHoldsWhileTheStreamGoesOn) {
  const test::NamedPm& p = test::test_pms()[3];
  ASSERT_FALSE(p.pm.vsplits.empty()) << p.name << ": the fixture did not build";
  const std::vector<uint32_t> faces = lod_face_counts(p.pm);
  LodTarget t{LodTarget::Kind::kMaxFaces, faces[p.pm.vsplits.size() / 4], 0};
  StreamingMesh m;
  ASSERT_TRUE(m.set_target(t).is_ok());
  for (size_t at = 0; at < p.bytes.size(); at += 997) {
    ASSERT_TRUE(m.feed(&p.bytes[at], std::min<size_t>(997, p.bytes.size() - at)).is_ok());
    if (m.has_mesh()) {
      EXPECT_LE(m.render().face_count(), t.count);
    }
  }
  EXPECT_EQ(m.splits_received(), p.pm.vsplits.size());
  expect_at_lod(m, p.pm, choose_lod(p.pm, t).vsplits);
}

}  // namespace
}  // namespace pm
