#include "client/net/stream_receiver.h"

#include <gtest/gtest.h>

#include <optional>
#include <string>

#include "client/net/chunk_counter.h"
#include "common/checksum.h"
#include "common/crc32c.h"
#include "common/lod_mesh.h"
#include "net_test_models.h"
#include "stream_tamper.h"

namespace pm::net {
namespace {

class StreamReceiverTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { model_ = new test::EncodedModel(test::sphere_model(12, 16)); }
  static void TearDownTestSuite() { delete model_; }
  static const test::EncodedModel& model() { return *model_; }

 private:
  static test::EncodedModel* model_;
};
test::EncodedModel* StreamReceiverTest::model_ = nullptr;

TEST_F(StreamReceiverTest, OddSlicesRebuildTheExactMesh) {
  const std::vector<uint8_t>& bytes = model().bytes;
  ASSERT_FALSE(bytes.empty());
  StreamReceiver rx(/*keep_vsplits=*/true);
  uint32_t batches = 0;
  bool base = false, done = false;
  for (size_t at = 0; at < bytes.size();) {
    const size_t n = std::min<size_t>(37, bytes.size() - at);
    Result<PayloadEffect> e = rx.feed(bytes.data() + at, n);
    ASSERT_TRUE(e) << e.status().message();
    base |= e->base;
    batches += e->batches;
    done |= e->done;
    at += n;
  }
  EXPECT_TRUE(base);
  EXPECT_TRUE(done);
  EXPECT_TRUE(rx.complete());
  EXPECT_EQ(batches, rx.header()->batch_count);
  EXPECT_EQ(rx.vsplits(), model().pm.vsplits.size());
  EXPECT_EQ(mesh_checksum(rx.lod().to_mesh()), model().checksum);
  EXPECT_EQ(rx.pm().vsplits.size(), model().pm.vsplits.size());
  EXPECT_EQ(rx.pm().base.indices, model().pm.base.indices);
  EXPECT_TRUE(rx.at_chunk_boundary());
}

TEST_F(StreamReceiverTest, KnowsWhenItStopsInsideAChunk) {
  const std::vector<uint8_t>& bytes = model().bytes;
  StreamReceiver rx;
  // Signature + HEAD is 100 bytes; 110 is inside BASE.
  ASSERT_TRUE(rx.feed(bytes.data(), 100));
  EXPECT_TRUE(rx.at_chunk_boundary());
  ASSERT_TRUE(rx.feed(bytes.data() + 100, 10));
  EXPECT_FALSE(rx.at_chunk_boundary());
  EXPECT_FALSE(rx.has_base());
}

TEST_F(StreamReceiverTest, FlippedByteIsACorruptStreamNamingTheByte) {
  std::vector<uint8_t> bytes = model().bytes;
  const size_t at = bytes.size() / 2;
  bytes[at] ^= 0x40;
  StreamReceiver rx;
  Result<PayloadEffect> e = rx.feed(bytes.data(), bytes.size());
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kCorrupt) << e.status().message();
  EXPECT_NE(e.status().message().find("byte"), std::string::npos) << e.status().message();
  // Dead from now on.
  EXPECT_FALSE(rx.feed(bytes.data(), 1));
  EXPECT_FALSE(rx.complete());
}

// A stream whose CRCs are right but whose checksum is not (a server serving another mesh
// under the header of this one) is refused at DONE.
TEST_F(StreamReceiverTest, WrongFinestChecksumIsRefusedAtDone) {
  std::vector<uint8_t> bytes = model().bytes;
  // HEAD payload starts at 8 + 8; finest_checksum is at payload offset 68; re-sign the chunk.
  const size_t payload = 16, head = 8;
  bytes[payload + 68] ^= 0x01;
  const uint32_t crc = crc32c(bytes.data() + head, 8 + 80);
  for (int b = 0; b < 4; ++b) bytes[head + 8 + 80 + b] = uint8_t(crc >> (8 * b));
  StreamReceiver rx;
  Result<PayloadEffect> e = rx.feed(bytes.data(), bytes.size());
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kCorrupt);
  EXPECT_NE(e.status().message().find("checksum mismatch"), std::string::npos) << e.status().message();
}

// The receiver shows the decoder's own mesh; a raw split that this mesh cannot take (its CRC
// right, its indices in range, but vl not beside vs) is refused naming the split, and the
// chunks before it stay applied.
TEST_F(StreamReceiverTest, RawSplitThatDoesNotApplyIsRefusedNamingIt) {
  EncodeOptions raw;
  raw.base_encoding = BaseEncoding::kRaw;
  raw.vsplit_encoding = VsplitEncoding::kRaw;
  const test::EncodedModel m = test::sphere_model(12, 16, raw);
  std::vector<uint8_t> bytes = m.bytes;
  const std::optional<test::BrokenSplit> broken = test::break_last_raw_split(bytes, m.pm);
  ASSERT_TRUE(broken);

  StreamReceiver rx;
  ASSERT_TRUE(rx.feed(bytes.data(), broken->chunk)) << "every chunk before it";
  EXPECT_EQ(rx.vsplits(), broken->split);
  EXPECT_EQ(rx.lod().to_mesh().indices, broken->before.indices);
  Result<PayloadEffect> e = rx.feed(bytes.data() + broken->chunk, bytes.size() - broken->chunk);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kCorrupt) << e.status().message();
  const std::string expected = "vertex split " + std::to_string(broken->split) + ": ";
  EXPECT_EQ(e.status().message().rfind(expected, 0), 0u) << e.status().message();
  EXPECT_FALSE(rx.feed(bytes.data(), 1)) << "dead from now on";
}

TEST_F(StreamReceiverTest, NewerMajorVersionIsUnsupported) {
  std::vector<uint8_t> bytes = model().bytes;
  bytes[16] = 2;  // version_major
  const uint32_t crc = crc32c(bytes.data() + 8, 8 + 80);
  for (int b = 0; b < 4; ++b) bytes[8 + 8 + 80 + b] = uint8_t(crc >> (8 * b));
  StreamReceiver rx;
  Result<PayloadEffect> e = rx.feed(bytes.data(), bytes.size());
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(e.status().message().find("version"), std::string::npos) << e.status().message();
}

TEST_F(StreamReceiverTest, ChunkCounterFindsTheSameBoundaries) {
  const std::vector<uint8_t>& bytes = model().bytes;
  ChunkCounter counter;
  StreamReceiver rx;
  for (size_t at = 0; at < bytes.size();) {
    const size_t n = std::min<size_t>(101, bytes.size() - at);
    ASSERT_TRUE(counter.feed(bytes.data() + at, n));
    ASSERT_TRUE(rx.feed(bytes.data() + at, n));
    at += n;
    EXPECT_EQ(counter.batches(), rx.batches()) << "at byte " << at;
    EXPECT_EQ(counter.has_base(), rx.has_base()) << "at byte " << at;
    EXPECT_EQ(counter.at_chunk_boundary(), rx.at_chunk_boundary()) << "at byte " << at;
  }
  EXPECT_TRUE(counter.done());
  EXPECT_EQ(counter.bytes(), bytes.size());
}

TEST(ChunkCounterTest, RejectsBadSignatureTypeAndLength) {
  const std::vector<uint8_t> junk(16, 'x');
  ChunkCounter a;
  Status s = a.feed(junk.data(), junk.size());
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("signature"), std::string::npos);

  std::vector<uint8_t> bytes(kPmSignature.begin(), kPmSignature.end());
  bytes.insert(bytes.end(), {'H', 'E', '1', 'D', 0, 0, 0, 0});
  ChunkCounter b;
  s = b.feed(bytes.data(), bytes.size());
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("at byte 8"), std::string::npos) << s.message();

  bytes.resize(8);
  bytes.insert(bytes.end(), {'V', 'S', 'P', 'L', 0xFF, 0xFF, 0xFF, 0xFF});
  ChunkCounter c;
  s = c.feed(bytes.data(), bytes.size());
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("cap"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace pm::net
