// How the default server groups chunks into WebSocket frames (stream_cursor.h: frame_budget),
// over real loopback sockets: the bytes are the file's whatever the grouping, every frame ends
// on a chunk boundary, frames grow only as the stream gets under way, and the stop limits and
// the rate cap still hold.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <map>
#include <set>

#include "server/net/stream_cursor.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::ServerModels;
using test::StreamResult;

TEST(FrameBudgetTest, GrowsWithTheStreamAndStaysUnderTheCaps) {
  EXPECT_EQ(frame_budget(0, 0, 1u << 20, 300), 0u);           // coalescing off
  EXPECT_EQ(frame_budget(256000, 0, 0, 300), 300u);           // the first frame: HEAD + BASE
  EXPECT_EQ(frame_budget(256000, 0, 0, 0), 0u);               // (nothing before: one unit)
  EXPECT_EQ(frame_budget(256000, 0, 5000, 300), 5000u);       // at most what went before it
  EXPECT_EQ(frame_budget(256000, 0, 1u << 30, 300), 256000u); // at most the maximum
  EXPECT_EQ(frame_budget(256000, 0, 0, 1u << 20), 256000u);   // a huge base: in a frame of its own
  EXPECT_EQ(frame_budget(256000, 20000, 1u << 30, 300), 2000u);  // a tenth of a second at the cap
  // What the link delivers in the frame time, when that is more than doubling allows.
  EXPECT_EQ(frame_budget(256000, 0, 5000, 300, 40000), 40000u);
  EXPECT_EQ(frame_budget(256000, 0, 50000, 300, 40000), 50000u);
  EXPECT_EQ(frame_budget(256000, 0, 5000, 300, 1u << 30), 256000u);
  EXPECT_EQ(frame_budget(256000, 20000, 5000, 300, 1u << 30), 2000u);
  EXPECT_EQ(frame_budget(0, 0, 5000, 300, 1u << 30), 0u);
}

class WsFramesTest : public test::SuiteServerTest {
 protected:
  static void SetUpTestSuite() {
    ServerOptions o = test::test_options(ServerModels::get().dir());
    o.max_frame_bytes = ServerOptions().max_frame_bytes;  // the default grouping,
    o.frame_time = std::chrono::microseconds(0);          // frames growing by doubling alone
    start(o);
  }

  // Every frame ends where a chunk ends (the signature rides with HEAD); a frame is no larger
  // than its first chunk or `cap(bytes before it)`, whichever is larger (DONE rides with the
  // last batch in any case), and it is as large as that allows: the next chunk would not fit.
  static void expect_whole_chunks(const test::TestModel& m, const StreamResult& r,
                                  const std::function<uint64_t(uint64_t)>& cap) {
    std::map<uint64_t, uint64_t> chunk_at;  // offset -> size
    for (const ChunkSpan& c : m.chunks) chunk_at[c.offset] = c.size;
    const uint64_t done_size = m.chunks.back().size;
    uint64_t offset = 0;
    for (size_t i = 0; i < r.frame_sizes.size(); ++i) {
      const uint64_t first = i == 0 ? m.chunks[0].offset + m.chunks[0].size : chunk_at[offset];
      const uint64_t allowed = std::max(first, cap(offset));
      const uint64_t end = offset + r.frame_sizes[i];
      const bool last = end == m.bytes.size();
      EXPECT_LE(r.frame_sizes[i], allowed + (last ? done_size : 0)) << "frame " << i;
      if (!last && i > 0) {
        ASSERT_TRUE(chunk_at.count(end)) << "frame " << i << " ends inside a chunk, at " << end;
        EXPECT_GT(r.frame_sizes[i] + chunk_at[end], allowed) << "frame " << i << " could take more";
      }
      offset = end;
    }
  }

};

TEST_F(WsFramesTest, FewerFramesSameBytes) {
  for (const char* id : {"cube", "sphere", "bunny"}) {
    const test::TestModel& m = model(id);
    const StreamResult r = test::stream(port(), std::string("/v1/stream/") + id);
    test::expect_whole_model(r, m, id);
    EXPECT_EQ(r.end["reason"], "complete") << id;
    EXPECT_EQ(r.end["batches_sent"], m.header.batch_count) << id;
    // Never more frames than one chunk a frame; cube has many small batches: far fewer. (The
    // others have few batches, each about as large as all before it: little to group.)
    EXPECT_LE(r.binary_frames, 2 + m.header.batch_count) << id;
    if (std::string(id) == "cube") {
      EXPECT_LT(r.binary_frames, (2 + m.header.batch_count) / 2) << id;
    }
    // The first frame is signature + HEAD + BASE: the base mesh after one write.
    ASSERT_FALSE(r.frame_sizes.empty()) << id;
    EXPECT_EQ(r.frame_sizes[0], m.batch_offset(0)) << id;
    const uint64_t max_frame = ServerOptions().max_frame_bytes;
    const uint64_t opening = m.batch_offset(0);
    expect_whole_chunks(m, r, [&](uint64_t before) { return std::min(std::max(before, opening), max_frame); });
  }
}

TEST_F(WsFramesTest, StopLimitsEndTheFrameAtTheirBatch) {
  const test::TestModel& m = model("sphere");
  const uint32_t target = m.header.base_faces + (m.header.full_faces - m.header.base_faces) / 3;
  const StreamResult r = test::stream(port(), "/v1/stream/sphere?max_faces=" + std::to_string(target));
  ASSERT_EQ(r.status, 101);
  EXPECT_EQ(r.end["reason"], "limit");
  // The same prefix as one chunk a frame: up to the first batch that reaches the target.
  DecodeInfo info;
  Result<ProgressiveMesh> pm = decode_pm(r.bytes.data(), r.bytes.size(), &info);
  ASSERT_TRUE(pm) << pm.status().message();
  EXPECT_GE(lod_face_counts(*pm).back(), target);
  ASSERT_GE(info.batches_received, 1u);
  EXPECT_EQ(r.bytes.size(), m.batch_offset(info.batches_received));
  Result<ProgressiveMesh> shorter = decode_pm(m.bytes.data(), m.batch_offset(info.batches_received - 1));
  ASSERT_TRUE(shorter);
  EXPECT_LT(lod_face_counts(*shorter).back(), target);
  EXPECT_TRUE(std::equal(r.bytes.begin(), r.bytes.end(), m.bytes.begin()));

  const uint64_t limit = m.batch_offset(5) + 3;
  const StreamResult b = test::stream(port(), "/v1/stream/sphere?max_bytes=" + std::to_string(limit));
  ASSERT_EQ(b.status, 101);
  EXPECT_EQ(b.bytes.size(), m.batch_offset(5));
  EXPECT_EQ(b.end["next_batch"], 5);
}

TEST_F(WsFramesTest, ResumeAndRateCapKeepTheirShape) {
  const test::TestModel& m = model("sphere");
  const uint32_t k = m.header.batch_count / 2;
  char sum[12];
  std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
  const StreamResult resumed = test::stream(
      port(), "/v1/stream/sphere?from_batch=" + std::to_string(k) + "&checksum=" + sum);
  ASSERT_EQ(resumed.status, 101);
  EXPECT_EQ(resumed.bytes, std::vector<uint8_t>(m.bytes.begin() + m.batch_offset(k), m.bytes.end()));

  // Under a cap, frames hold at most a tenth of a second of it beyond their first chunk.
  const uint64_t rate = m.bytes.size() * 2;  // about half a second
  const StreamResult capped = test::stream(port(), "/v1/stream/sphere?rate=" + std::to_string(rate));
  ASSERT_EQ(capped.status, 101);
  EXPECT_EQ(capped.bytes, m.bytes);
  const uint64_t opening = m.batch_offset(0);
  expect_whole_chunks(m, capped, [&](uint64_t before) { return std::min(std::max(before, opening), rate / 10); });
}

// The default server also lets a frame grow to what the link delivers in frame_time: over
// loopback (gigabytes a second) the stream after the opening frame goes in frames of the
// largest size, still whole chunks and the same bytes.
class WsLinkFramesTest : public test::SuiteServerTest {
 protected:
  static void SetUpTestSuite() {
    ServerOptions o = test::test_options(ServerModels::get().dir());
    o.max_frame_bytes = ServerOptions().max_frame_bytes;
    o.frame_time = ServerOptions().frame_time;
    start(o);
  }
};

TEST_F(WsLinkFramesTest, AFastLinkGetsLargeFramesAtOnce) {
  for (const char* id : {"cube", "bunny"}) {
    const test::TestModel& m = model(id);
    const StreamResult r = test::stream(port(), std::string("/v1/stream/") + id);
    test::expect_whole_model(r, m, id);
    ASSERT_FALSE(r.frame_sizes.empty()) << id;
    EXPECT_EQ(r.frame_sizes[0], m.batch_offset(0)) << id;  // the base mesh first, alone
    // Doubling from the opening frame would need about log2(rest / opening) frames.
    const uint64_t max_frame = ServerOptions().max_frame_bytes;
    const uint64_t rest = m.bytes.size() - m.batch_offset(0);
    EXPECT_LE(r.binary_frames, 2 + rest / max_frame + 1) << id;
    size_t doubling_frames = 1;
    for (uint64_t sent = m.batch_offset(0); sent < m.bytes.size(); sent *= 2) ++doubling_frames;
    if (rest > 4 * m.batch_offset(0)) {
      EXPECT_LT(r.binary_frames, doubling_frames) << id;
    }
  }
}

}  // namespace
}  // namespace pm
