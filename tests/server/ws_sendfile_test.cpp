// Streams whose model bytes go out with sendfile(2) (--sendfile, server/net/zero_copy_stream.h):
// the same bytes as ordinary writes, a stalled reader still bounded, and `auto` sending spool
// files always and memfds by the number of open streams. pmstream_sendfile_bytes_total tells
// which path a stream took.
#include <gtest/gtest.h>

#include <sys/vfs.h>
#include <linux/magic.h>

#include <thread>

#include "server_fixture.h"

namespace pm {
namespace {

using test::ServerModels;
using test::StreamResult;
using test::WsClient;

std::unique_ptr<Server> start_with(SendfileMode mode, uint32_t min_sessions = 256,
                                   const std::string& spool = {}) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.spool_dir = spool;
  o.sendfile = mode;
  o.sendfile_sessions = min_sessions;
  o.frame_time = std::chrono::microseconds(0);  // many frames: header + slice writes each
  return test::start_server(o);
}

uint64_t sendfile_bytes(const Server& s) { return s.metrics().sendfile_bytes_total.load(); }

TEST(WsSendfileTest, StreamsAreTheFileByteForByte) {
  std::unique_ptr<Server> server = start_with(SendfileMode::kOn);
  ASSERT_TRUE(server);
  uint64_t expected_at_least = 0;
  for (const char* id : {"cube", "sphere", "bunny"}) {
    const test::TestModel& m = ServerModels::get()[id];
    const StreamResult r = test::stream(server->port(), std::string("/v1/stream/") + id);
    test::expect_whole_model(r, m, id);
    EXPECT_EQ(r.end["reason"], "complete") << id;
    // Every binary frame is a slice of the model: all of it went by sendfile.
    expected_at_least += m.bytes.size();
    EXPECT_GE(sendfile_bytes(*server), expected_at_least) << id;
  }
  EXPECT_EQ(sendfile_bytes(*server), server->metrics().bytes_sent_total.load());
}

TEST(WsSendfileTest, ResumeAfterADropGivesTheExactMesh) {
  std::unique_ptr<Server> server = start_with(SendfileMode::kOn);
  ASSERT_TRUE(server);
  const test::TestModel& m = ServerModels::get()["sphere"];
  const uint32_t k = 2;
  ASSERT_GT(m.header.batch_count, k + 1);
  StreamResult first;
  {
    WsClient c(server->port());
    ASSERT_EQ(c.handshake("/v1/stream/sphere"), 101);
    c.read_all(first, [&](WsClient&, bool, const std::string&) { return first.binary_frames < 2 + k; });
    c.drop();
  }
  ASSERT_EQ(first.bytes.size(), m.batch_offset(k));
  char sum[12];
  std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
  const StreamResult second = test::stream(
      server->port(), "/v1/stream/sphere?from_batch=" + std::to_string(k) + "&checksum=" + sum);
  ASSERT_EQ(second.status, 101);
  std::vector<uint8_t> joined = first.bytes;
  joined.insert(joined.end(), second.bytes.begin(), second.bytes.end());
  EXPECT_EQ(joined, m.bytes);
  EXPECT_EQ(test::check_stream(joined, true), "");
}

// A whole stream goes out as the stream image behind the hello (ws_image_test.cpp); a rate
// cap sends it frame by frame. Both meet the full socket in sendfile.
class WsSendfileStallTest : public ::testing::TestWithParam<const char*> {};

INSTANTIATE_TEST_SUITE_P(ImageAndFrames, WsSendfileStallTest,
                         ::testing::Values("/v1/stream/sphere", "/v1/stream/sphere?rate=1000000000"));

TEST_P(WsSendfileStallTest, AStalledReaderCostsAtMostOneFrameAndFreesOnClose) {
  const test::TestModel& m = ServerModels::get()["sphere"];
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.sendfile = SendfileMode::kOn;
  o.send_buffer = 4096;  // small kernel buffers: sendfile meets a full socket and must wait
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  test::net::io_context ioc;
  test::websocket::stream<test::tcp::socket> ws(ioc);
  ws.next_layer().open(test::tcp::v4());
  ws.next_layer().set_option(test::net::socket_base::receive_buffer_size(2048));
  ws.next_layer().connect({test::net::ip::make_address("127.0.0.1"), server->port()});
  test::set_socket_timeout(ws.next_layer(), 10);
  ws.handshake("127.0.0.1", GetParam());
  ASSERT_TRUE(test::eventually([&] { return server->metrics().bytes_in_flight.load() > 0; }, 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LE(uint64_t(server->metrics().bytes_in_flight.load()), m.largest_unit() + 12);
  EXPECT_LT(server->metrics().bytes_sent_total.load(), m.bytes.size());  // it did stall
  // Meanwhile another stream is served whole.
  const StreamResult other = test::stream(server->port(), "/v1/stream/cube");
  EXPECT_EQ(other.bytes, ServerModels::get()["cube"].bytes);
  ws.next_layer().close();
  EXPECT_TRUE(test::eventually([&] { return server->metrics().sessions_active.load() == 0; }));
  EXPECT_EQ(server->metrics().bytes_in_flight.load(), 0);
}

TEST(WsSendfileTest, AutoSendsMemfdsOnlyFromTheGivenNumberOfOpenStreams) {
  const test::TestModel& m = ServerModels::get()["cube"];
  {
    // One stream open, two needed: ordinary writes.
    std::unique_ptr<Server> server = start_with(SendfileMode::kAuto, 2, "off");
    ASSERT_TRUE(server);
    test::expect_whole_model(test::stream(server->port(), "/v1/stream/cube"), m, "cube");
    EXPECT_EQ(sendfile_bytes(*server), 0u);
  }
  {
    std::unique_ptr<Server> server = start_with(SendfileMode::kAuto, 1, "off");
    ASSERT_TRUE(server);
    test::expect_whole_model(test::stream(server->port(), "/v1/stream/cube"), m, "cube");
    EXPECT_EQ(sendfile_bytes(*server), m.bytes.size());
  }
  {
    std::unique_ptr<Server> server = start_with(SendfileMode::kOff, 1, "off");
    ASSERT_TRUE(server);
    test::expect_whole_model(test::stream(server->port(), "/v1/stream/cube"), m, "cube");
    EXPECT_EQ(sendfile_bytes(*server), 0u);
  }
}

TEST(WsSendfileTest, AutoSendsSpoolFilesWhateverTheNumberOfStreams) {
  const test::TestModel& m = ServerModels::get()["cube"];
  struct statfs where;
  ASSERT_EQ(::statfs(ServerModels::get().dir().c_str(), &where), 0);
  // The models folder is the spool folder; on tmpfs the bytes stay in memfds (model_bytes.h).
  const bool spooled = where.f_type != TMPFS_MAGIC;
  for (SendfileMode mode : {SendfileMode::kAuto, SendfileMode::kOff}) {
    std::unique_ptr<Server> server = start_with(mode, 1000);
    ASSERT_TRUE(server);
    test::expect_whole_model(test::stream(server->port(), "/v1/stream/cube"), m, "cube");
    EXPECT_EQ(sendfile_bytes(*server), mode == SendfileMode::kAuto && spooled ? m.bytes.size() : 0u);
  }
}

TEST(WsSendfileTest, MetricIsExported) {
  std::unique_ptr<Server> server = start_with(SendfileMode::kOn);
  ASSERT_TRUE(server);
  const test::TestModel& m = ServerModels::get()["cube"];
  test::expect_whole_model(test::stream(server->port(), "/v1/stream/cube"), m, "cube");
  const std::string text = server->metrics().render();
  EXPECT_NE(text.find("pmstream_sendfile_bytes_total " + std::to_string(m.bytes.size())),
            std::string::npos)
      << text;
}

}  // namespace
}  // namespace pm
