// Connections that go wrong under the client, against scripted Beast WebSocket peers on
// loopback (the real server never cuts its own frames or stays silent). One dies in the middle
// of a binary message: the client must resume from its last complete batch, and the cut-short
// bytes must not prefix the next connection's messages. One never answers the upgrade: that
// is a handshake timeout, not a refusal.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <thread>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "client/net/stream_session.h"
#include "common/checksum.h"
#include "net_test_models.h"

namespace pm::net {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

std::string hello_text(const test::EncodedModel& m, const DecodeInfo& info, uint32_t from_batch) {
  char sum[12];
  std::snprintf(sum, sizeof sum, "%08x", m.checksum);
  return nlohmann::json{{"type", "hello"},
                        {"model", "sphere"},
                        {"version", std::to_string(info.header.version_major) + "." +
                                        std::to_string(info.header.version_minor)},
                        {"bytes", m.bytes.size()},
                        {"batches", info.header.batch_count},
                        {"from_batch", from_batch},
                        {"finest_checksum", sum},
                        {"rate", 0}}
      .dump();
}

// A sphere in batches of 16 to 64 splits: many chunks for a few bytes.
test::EncodedModel small_sphere() {
  EncodeOptions small;
  small.first_batch = 16;
  small.max_batch = 64;
  return test::sphere_model(10, 12, small);
}

TEST(LostConnectionTest, ResumeAfterAConnectionLostInsideAMessage) {
  const test::EncodedModel m = small_sphere();
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(m.bytes.data(), m.bytes.size(), &info));
  // Offsets of VSPL 1 and 2: the first connection sends everything before VSPL 1 whole, then
  // the first half of VSPL 1 as an unfinished message, and dies.
  std::vector<uint64_t> vspl;
  for (const ChunkSpan& c : info.chunks) {
    if (c.type == kChunkVspl) vspl.push_back(c.offset);
  }
  ASSERT_GE(vspl.size(), 3u);
  const uint64_t cut_begin = vspl[1];
  const uint64_t cut_end = (vspl[1] + vspl[2]) / 2;

  asio::io_context server_ioc;
  tcp::acceptor acceptor(server_ioc, {asio::ip::make_address("127.0.0.1"), 0});
  const uint16_t port = acceptor.local_endpoint().port();
  std::string second_target;
  std::string server_error;
  std::thread server([&] {
    try {
      {
        websocket::stream<tcp::socket> ws(acceptor.accept());
        ws.accept();
        ws.text(true);
        ws.write(asio::buffer(hello_text(m, info, 0)));
        ws.binary(true);
        ws.write(asio::buffer(m.bytes.data(), cut_begin));
        ws.write_some(false, asio::buffer(m.bytes.data() + cut_begin, cut_end - cut_begin));
        ws.next_layer().close();  // no close frame, no rest of the message
      }
      websocket::stream<tcp::socket> ws(acceptor.accept());
      beast::flat_buffer buffer;
      beast::http::request<beast::http::string_body> req;
      beast::http::read(ws.next_layer(), buffer, req);
      second_target = std::string(req.target());
      ws.accept(req);
      ws.text(true);
      ws.write(asio::buffer(hello_text(m, info, 1)));
      ws.binary(true);
      ws.write(asio::buffer(m.bytes.data() + cut_begin, m.bytes.size() - cut_begin));
      ws.text(true);
      ws.write(asio::buffer(nlohmann::json{{"type", "end"},
                                           {"reason", "complete"},
                                           {"bytes_sent", m.bytes.size() - cut_begin},
                                           {"batches_sent", info.header.batch_count - 1},
                                           {"next_batch", info.header.batch_count}}
                                .dump()));
      ws.close(websocket::close_code::normal);
    } catch (const std::exception& e) {
      server_error = e.what();
    }
  });

  Result<StreamUrl> url = parse_stream_url("ws://127.0.0.1:" + std::to_string(port) + "/v1/stream/sphere");
  ASSERT_TRUE(url);
  StreamRequest request;
  request.url = *url;
  StreamResult result;
  QuantizedMesh mesh;
  asio::io_context ioc;
  start_stream_session(ioc, nullptr, request, SessionOptions{}, nullptr,
                       [&](const StreamResult& r, const StreamReceiver* rx) {
                         result = r;
                         if (rx != nullptr && rx->has_base()) mesh = rx->lod().to_mesh();
                       });
  ioc.run();
  server.join();

  EXPECT_EQ(server_error, "");
  EXPECT_TRUE(result.status) << result.error_kind << ": " << result.status.message();
  EXPECT_TRUE(result.complete);
  EXPECT_EQ(result.connections, 2u);
  EXPECT_EQ(result.resumes, 1u);
  EXPECT_NE(second_target.find("from_batch=1"), std::string::npos) << second_target;
  EXPECT_EQ(mesh_checksum(mesh), m.checksum);
}

// A peer that takes the connection and never answers the upgrade: a handshake timeout, not a
// refusal (no HTTP status was ever received).
TEST(LostConnectionTest, SilentPeerIsAHandshakeTimeoutNotARefusal) {
  asio::io_context server_ioc;
  tcp::acceptor acceptor(server_ioc, {asio::ip::make_address("127.0.0.1"), 0});  // never accepts
  Result<StreamUrl> url = parse_stream_url(
      "ws://127.0.0.1:" + std::to_string(acceptor.local_endpoint().port()) + "/v1/stream/m");
  ASSERT_TRUE(url);
  StreamRequest request;
  request.url = *url;
  SessionOptions options;
  options.handshake_timeout = std::chrono::milliseconds(300);
  options.response_timeout = std::chrono::milliseconds(300);
  options.max_reconnects = 0;
  StreamResult result;
  asio::io_context ioc;
  start_stream_session(ioc, nullptr, request, options, nullptr,
                       [&](const StreamResult& r, const StreamReceiver*) { result = r; });
  ioc.run();
  EXPECT_FALSE(result.status);
  EXPECT_EQ(result.http_status, 0);
  EXPECT_EQ(result.error_kind.rfind("http_", 0), std::string::npos) << result.error_kind;
}

// Discard mode keeps the idle timeout itself (stream_session.cpp, watch_idle): a peer that
// sends nothing for longer than the idle timeout but answers the client's keep-alive ping keeps
// the stream alive; one that answers nothing is a timeout.
TEST(LostConnectionTest, DiscardModeIdleTimeoutPingsAndTimesOut) {
  const test::EncodedModel m = small_sphere();
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(m.bytes.data(), m.bytes.size(), &info));
  const std::string end = nlohmann::json{{"type", "end"},
                                         {"reason", "complete"},
                                         {"bytes_sent", m.bytes.size()},
                                         {"batches_sent", info.header.batch_count},
                                         {"next_batch", info.header.batch_count}}
                              .dump();
  for (const bool answers : {true, false}) {
    asio::io_context server_ioc;
    tcp::acceptor acceptor(server_ioc, {asio::ip::make_address("127.0.0.1"), 0});
    const uint16_t port = acceptor.local_endpoint().port();
    int pings = 0;
    std::string server_error;
    std::thread server([&] {
      try {
        websocket::stream<tcp::socket> ws(acceptor.accept());
        ws.accept();
        ws.text(true);
        ws.write(asio::buffer(hello_text(m, info, 0)));
        if (!answers) {
          // Reads nothing (so answers no ping) and sends nothing, well past the idle timeout.
          std::this_thread::sleep_for(std::chrono::milliseconds(1200));
          return;
        }
        // Silent for 1.75 idle timeouts, reading meanwhile (Beast answers pings), then the stream.
        ws.control_callback([&](websocket::frame_type kind, beast::string_view) {
          if (kind == websocket::frame_type::ping) ++pings;
        });
        beast::flat_buffer buffer;
        ws.async_read(buffer, [](beast::error_code, size_t) {});
        asio::steady_timer quiet(server_ioc, std::chrono::milliseconds(700));
        quiet.async_wait([&](beast::error_code) {
          ws.binary(true);
          ws.async_write(asio::buffer(m.bytes), [&](beast::error_code ec, size_t) {
            if (ec) return;
            ws.text(true);
            ws.async_write(asio::buffer(end), [&](beast::error_code e, size_t) {
              if (!e) ws.async_close(websocket::close_code::normal, [](beast::error_code) {});
            });
          });
        });
        server_ioc.run();
      } catch (const std::exception& e) {
        server_error = e.what();
      }
    });
    Result<StreamUrl> url =
        parse_stream_url("ws://127.0.0.1:" + std::to_string(port) + "/v1/stream/sphere");
    ASSERT_TRUE(url);
    StreamRequest request;
    request.url = *url;
    SessionOptions options;
    options.decode = false;
    options.idle_timeout = std::chrono::milliseconds(400);
    options.max_reconnects = 0;
    StreamResult result;
    asio::io_context ioc;
    start_stream_session(ioc, nullptr, request, options, nullptr,
                         [&](const StreamResult& r, const StreamReceiver*) { result = r; });
    ioc.run();
    server.join();
    EXPECT_EQ(server_error, "") << answers;
    if (answers) {
      EXPECT_TRUE(result.status) << result.error_kind << ": " << result.status.message();
      EXPECT_TRUE(result.complete);
      EXPECT_EQ(result.bytes, m.bytes.size());
      EXPECT_GE(pings, 1);
    } else {
      EXPECT_FALSE(result.status);
      EXPECT_EQ(result.error_kind, "timeout") << result.status.message();
    }
  }
}

}  // namespace
}  // namespace pm::net
