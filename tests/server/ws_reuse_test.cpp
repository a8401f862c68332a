// More streams on one WebSocket (keep_open=1 and the stream message, PROTOCOL.md 6.7), against
// the server in process over real loopback sockets.
#include <gtest/gtest.h>

#include <thread>

#include "server/net/ws_session.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::json;
using test::ServerModels;
using test::StreamResult;
using test::WsClient;

// Reads one stream of a keep_open connection: from its hello to its end (the connection stays
// open). Returns false if the connection closed or failed first (r.close_code / r.error).
bool read_stream(WsClient& c, StreamResult& r,
                 const std::function<void(WsClient&, const StreamResult&)>& after_binary = {}) {
  std::string msg;
  bool binary = false;
  while (c.read(msg, &binary, r)) {
    if (binary) {
      r.bytes.insert(r.bytes.end(), msg.begin(), msg.end());
      ++r.binary_frames;
      r.frame_sizes.push_back(msg.size());
      if (after_binary) after_binary(c, r);
      continue;
    }
    const json j = json::parse(msg, nullptr, false);
    if (!j.is_object()) return false;
    if (j.value("type", "") == "hello") {
      if (!r.hello.is_null()) return false;  // a second hello inside one stream
      r.hello = j;
    }
    if (j.value("type", "") == "end") {
      r.end = j;
      return true;
    }
  }
  return false;
}

std::string checksum_hex(uint32_t sum) {
  char text[12];
  std::snprintf(text, sizeof text, "%08x", sum);
  return text;
}

class WsReuseTest : public test::SuiteServerTest {};

TEST_F(WsReuseTest, StreamsAgainOnTheSameConnectionByteForByte) {
  const test::TestModel& m = model("bunny");
  const uint64_t reused_before = server_->metrics().streams_reused_total.load();
  const uint64_t sessions_before = server_->metrics().sessions_total.load();
  WsClient c(port());
  ASSERT_EQ(c.handshake("/v1/stream/bunny?keep_open=1"), 101);
  for (int i = 0; i < 3; ++i) {
    if (i > 0) c.send_text(R"({"type":"stream"})");
    StreamResult r;
    ASSERT_TRUE(read_stream(c, r)) << "stream " << i << ": close " << r.close_code << " " << r.error;
    r.status = 101;
    r.close_code = 1000;  // the whole-model check wants a clean end; the close comes at the end
    test::expect_whole_model(r, m, "bunny stream " + std::to_string(i));
    EXPECT_EQ(r.hello["from_batch"], 0);
    EXPECT_EQ(r.hello["bytes"], m.bytes.size());
    EXPECT_EQ(r.end["reason"], "complete");
    EXPECT_EQ(r.end["bytes_sent"], m.bytes.size());
    EXPECT_EQ(r.end["batches_sent"], m.header.batch_count);
    EXPECT_EQ(r.end["next_batch"], m.header.batch_count);
  }
  EXPECT_EQ(server_->metrics().streams_reused_total.load() - reused_before, 2u);
  EXPECT_EQ(server_->metrics().sessions_total.load() - sessions_before, 1u);
  // The client ends it: the server answers the close.
  test::beast::error_code ec;
  c.ws().close(test::websocket::close_code::normal, ec);
  EXPECT_FALSE(ec) << ec.message();
}

TEST_F(WsReuseTest, WithoutKeepOpenTheServerClosesAfterEnd) {
  WsClient c(port());
  ASSERT_EQ(c.handshake("/v1/stream/cube"), 101);
  StreamResult r;
  ASSERT_TRUE(read_stream(c, r));
  std::string msg;
  bool binary = false;
  EXPECT_FALSE(c.read(msg, &binary, r));
  EXPECT_EQ(r.close_code, 1000);
}

TEST_F(WsReuseTest, EachStreamHasItsOwnLimitsResumeAndRate) {
  const test::TestModel& m = model("cube");
  ASSERT_GT(m.header.batch_count, 4u);
  WsClient c(port());
  // The first stream's limit and rate do not carry over.
  ASSERT_EQ(c.handshake("/v1/stream/cube?keep_open=1&max_bytes=" +
                        std::to_string(m.batch_offset(1)) + "&rate=1000000"),
            101);
  StreamResult first;
  ASSERT_TRUE(read_stream(c, first));
  EXPECT_EQ(first.end["reason"], "limit");
  EXPECT_EQ(first.bytes.size(), m.batch_offset(1));
  EXPECT_EQ(first.hello["rate"], 1000000);

  // max_bytes counts this stream's bytes only.
  const uint64_t limit = m.batch_offset(3) + 5;
  c.send_text(json{{"type", "stream"}, {"max_bytes", limit}}.dump());
  StreamResult second;
  ASSERT_TRUE(read_stream(c, second));
  EXPECT_EQ(second.hello["rate"], 0);
  EXPECT_EQ(second.end["reason"], "limit");
  EXPECT_EQ(second.bytes.size(), m.batch_offset(3));
  EXPECT_EQ(second.end["bytes_sent"], m.batch_offset(3));
  EXPECT_EQ(second.end["next_batch"], 3);

  // Resume from there: the two together are the file.
  c.send_text(json{{"type", "stream"}, {"from_batch", 3}, {"checksum", checksum_hex(m.header.finest_checksum)}}
                  .dump());
  StreamResult third;
  ASSERT_TRUE(read_stream(c, third));
  EXPECT_EQ(third.hello["from_batch"], 3);
  EXPECT_EQ(third.end["reason"], "complete");
  std::vector<uint8_t> joined = second.bytes;
  joined.insert(joined.end(), third.bytes.begin(), third.bytes.end());
  EXPECT_EQ(joined, m.bytes);
  EXPECT_EQ(test::check_stream(joined, true), "");

  // max_faces and a rate cap of its own.
  const uint32_t target = m.header.base_faces + (m.header.full_faces - m.header.base_faces) / 3;
  c.send_text(json{{"type", "stream"}, {"max_faces", target}, {"rate", 500000}}.dump());
  StreamResult fourth;
  ASSERT_TRUE(read_stream(c, fourth));
  EXPECT_EQ(fourth.hello["rate"], 500000);
  EXPECT_EQ(fourth.end["reason"], "limit");
  EXPECT_LT(fourth.bytes.size(), m.bytes.size());
  EXPECT_TRUE(std::equal(fourth.bytes.begin(), fourth.bytes.end(), m.bytes.begin()));
  DecodeInfo info;
  Result<ProgressiveMesh> pm = decode_pm(fourth.bytes.data(), fourth.bytes.size(), &info);
  ASSERT_TRUE(pm) << pm.status().message();
  EXPECT_GE(lod_face_counts(*pm).back(), target);
}

TEST_F(WsReuseTest, StreamWhileRunningStopsItThenStartsTheNewOne) {
  const test::TestModel& m = model("sphere");
  for (const bool pause_first : {false, true}) {
    WsClient c(port());
    ASSERT_EQ(c.handshake("/v1/stream/sphere?keep_open=1&rate=20000"), 101);
    StreamResult running;
    bool sent = false;
    ASSERT_TRUE(read_stream(c, running, [&](WsClient& client, const StreamResult& r) {
      if (sent || r.binary_frames != 2) return;
      if (pause_first) client.send_text(R"({"type":"pause"})");
      client.send_text(R"({"type":"stream"})");
      sent = true;
    }));
    EXPECT_EQ(running.end["reason"], "stopped") << pause_first;
    EXPECT_EQ(running.end["bytes_sent"], running.bytes.size());
    EXPECT_LT(running.bytes.size(), m.bytes.size());
    EXPECT_EQ(test::check_stream(running.bytes, false), "");
    // Then the new stream, whole and uncapped (no rate in the stream message), unpaused.
    StreamResult next;
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(read_stream(c, next)) << next.close_code;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
    EXPECT_EQ(next.hello["rate"], 0);
    EXPECT_EQ(next.end["reason"], "complete");
    EXPECT_EQ(next.bytes, m.bytes);
  }
}

TEST_F(WsReuseTest, BadStreamMessagesCloseWith1008) {
  const test::TestModel& m = model("cube");
  const std::string good_sum = checksum_hex(m.header.finest_checksum);
  const std::string bad_sum = checksum_hex(m.header.finest_checksum ^ 1);
  // Sent after the first stream's end; the server closes with 1008 instead of streaming.
  const auto after_end = [&](const std::string& target, const std::string& message) {
    WsClient c(port());
    StreamResult r;
    r.status = c.handshake(target);
    if (r.status != 101) return r;
    EXPECT_TRUE(read_stream(c, r));
    c.send_text(message);
    StreamResult rest;
    EXPECT_FALSE(read_stream(c, rest)) << message;
    EXPECT_TRUE(rest.hello.is_null()) << message;
    r.close_code = rest.close_code;
    return r;
  };
  const std::string open = "/v1/stream/cube?keep_open=1";
  EXPECT_EQ(after_end(open, R"({"type":"stream","max_faces":"many"})").close_code, 1008);
  EXPECT_EQ(after_end(open, R"({"type":"stream","rate":-1})").close_code, 1008);
  EXPECT_EQ(after_end(open, R"({"type":"stream","max_error":-0.5})").close_code, 1008);
  EXPECT_EQ(after_end(open, R"({"type":"stream","from_batch":2})").close_code, 1008);
  EXPECT_EQ(after_end(open, R"({"type":"stream","from_batch":2,"checksum":")" + bad_sum + "\"}")
                .close_code,
            1008);
  EXPECT_EQ(after_end(open, R"({"type":"stream","from_batch":2,"checksum":"xyz"})").close_code, 1008);
  EXPECT_EQ(after_end(open, R"({"type":"stream","from_batch":)" +
                                std::to_string(m.header.batch_count + 1) + R"(,"checksum":")" +
                                good_sum + "\"}")
                .close_code,
            1008);
  // A from_batch past 32 bits is beyond the batches too (2^32 + 1 is not batch 1).
  EXPECT_EQ(after_end(open, R"({"type":"stream","from_batch":4294967297,"checksum":")" + good_sum + "\"}")
                .close_code,
            1008);

  // A stream message on a connection opened without keep_open, while it streams: 1008.
  WsClient c(port());
  ASSERT_EQ(c.handshake("/v1/stream/sphere?rate=20000"), 101);
  StreamResult r;
  c.read_all(r, [&](WsClient& client, bool binary, const std::string&) {
    if (binary && r.binary_frames == 2) client.send_text(R"({"type":"stream"})");
    return true;
  });
  EXPECT_EQ(r.close_code, 1008);
  EXPECT_TRUE(r.end.is_null());

  // keep_open takes 0 or 1 only.
  EXPECT_EQ(test::stream(port(), "/v1/stream/cube?keep_open=yes").status, 400);
}

TEST(WsReuseLimitsTest, AnOpenConnectionHoldsItsSessionSlotAndTheServerCap) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.max_sessions = 1;
  o.rate_limit = 400000;
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  const test::TestModel& m = ServerModels::get()["cube"];
  WsClient c(server->port());
  ASSERT_EQ(c.handshake("/v1/stream/cube?keep_open=1"), 101);
  StreamResult first;
  ASSERT_TRUE(read_stream(c, first));
  EXPECT_EQ(first.bytes, m.bytes);
  // Between streams the connection still counts: a second one is refused.
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube").status, 503);
  // A stream message asking no cap gets the server's.
  c.send_text(R"({"type":"stream","rate":0})");
  StreamResult second;
  ASSERT_TRUE(read_stream(c, second));
  EXPECT_EQ(second.hello["rate"], 400000);
  EXPECT_EQ(second.bytes, m.bytes);
  test::beast::error_code ec;
  c.ws().close(test::websocket::close_code::normal, ec);
  ASSERT_TRUE(test::eventually([&] { return server->context().registry.streams() == 0; }));
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube").status, 101);
}

}  // namespace
}  // namespace pm
