// WebSocket streams against the server in process, over real loopback sockets.
#include "server/net/ws_session.h"

#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <mutex>
#include <thread>

#include "server/net/model.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::json;
using test::ServerModels;
using test::StreamResult;
using test::WsClient;

class WsStreamTest : public test::SuiteServerTest {
 protected:

  // After any hostile client: the server still streams a whole model.
  static void expect_still_serving() {
    const StreamResult r = test::stream(port(), "/v1/stream/cube");
    EXPECT_EQ(r.status, 101);
    EXPECT_EQ(r.bytes, model("cube").bytes);
    EXPECT_EQ(r.close_code, 1000);
  }

};

TEST_F(WsStreamTest, FullStreamIsTheFileAndDecodes) {
  for (const char* id : {"cube", "sphere", "bunny"}) {
    const test::TestModel& m = model(id);
    const StreamResult r = test::stream(port(), std::string("/v1/stream/") + id);
    test::expect_whole_model(r, m, id);
    // Frames: signature + HEAD, BASE, one per batch (DONE rides with the last).
    EXPECT_EQ(r.binary_frames, 2 + m.header.batch_count) << id;
    EXPECT_EQ(r.hello["model"], id);
    EXPECT_EQ(r.hello["version"], std::to_string(m.header.version_major) + "." +
                                      std::to_string(m.header.version_minor));
    EXPECT_EQ(r.hello["bytes"], m.bytes.size());
    EXPECT_EQ(r.hello["batches"], m.header.batch_count);
    EXPECT_EQ(r.hello["from_batch"], 0);
    EXPECT_EQ(r.hello["rate"], 0);
    char sum[12];
    std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
    EXPECT_EQ(r.hello["finest_checksum"], sum);
    EXPECT_EQ(r.end["reason"], "complete");
    EXPECT_EQ(r.end["bytes_sent"], m.bytes.size());
    EXPECT_EQ(r.end["batches_sent"], m.header.batch_count);
    EXPECT_EQ(r.end["next_batch"], m.header.batch_count);
    EXPECT_EQ(r.close_code, 1000);
  }
}

TEST_F(WsStreamTest, MaxFacesStopsAfterTheFirstBatchThatReachesIt) {
  const test::TestModel& m = model("cube");
  DecodeInfo info;
  const uint32_t target = m.header.base_faces + (m.header.full_faces - m.header.base_faces) / 3;
  const StreamResult r = test::stream(port(), "/v1/stream/cube?max_faces=" + std::to_string(target));
  ASSERT_EQ(r.status, 101);
  EXPECT_EQ(r.end["reason"], "limit");
  ASSERT_EQ(test::check_stream(r.bytes, false), "");
  // A prefix of the file, ending right after the batch that reached the target.
  ASSERT_LT(r.bytes.size(), m.bytes.size());
  EXPECT_TRUE(std::equal(r.bytes.begin(), r.bytes.end(), m.bytes.begin()));
  Result<ProgressiveMesh> pm = decode_pm(r.bytes.data(), r.bytes.size(), &info);
  ASSERT_TRUE(pm);
  std::vector<uint32_t> faces = lod_face_counts(*pm);
  EXPECT_GE(faces.back(), target);
  const uint32_t batches = info.batches_received;
  EXPECT_EQ(r.end["batches_sent"], batches);
  EXPECT_EQ(r.end["next_batch"], batches);
  // The batch before did not reach it.
  const uint64_t before = m.batch_offset(batches - 1);
  Result<ProgressiveMesh> shorter = decode_pm(m.bytes.data(), before);
  ASSERT_TRUE(shorter);
  EXPECT_LT(lod_face_counts(*shorter).back(), target);
}

TEST_F(WsStreamTest, MaxBytesNeverExceeded) {
  const test::TestModel& m = model("cube");
  const uint64_t limit = m.batch_offset(3) + 5;  // three batches and a few bytes
  const StreamResult r = test::stream(port(), "/v1/stream/cube?max_bytes=" + std::to_string(limit));
  ASSERT_EQ(r.status, 101);
  EXPECT_EQ(r.end["reason"], "limit");
  EXPECT_EQ(r.bytes.size(), m.batch_offset(3));
  EXPECT_EQ(r.end["next_batch"], 3);
}

TEST_F(WsStreamTest, ResumeAfterADroppedConnectionGivesTheExactMesh) {
  const test::TestModel& m = model("cube");
  const uint32_t k = 3;
  ASSERT_GT(m.header.batch_count, k + 1);
  // First connection: read signature+HEAD, BASE and k batches, then drop it.
  StreamResult first;
  {
    WsClient c(port());
    ASSERT_EQ(c.handshake("/v1/stream/cube"), 101);
    c.read_all(first, [&](WsClient&, bool, const std::string&) {
      return first.binary_frames < 2 + k;
    });
    c.drop();
  }
  ASSERT_EQ(first.bytes.size(), m.batch_offset(k));
  char sum[12];
  std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
  const StreamResult second = test::stream(
      port(), "/v1/stream/cube?from_batch=" + std::to_string(k) + "&checksum=" + sum);
  ASSERT_EQ(second.status, 101);
  EXPECT_EQ(second.hello["from_batch"], k);
  EXPECT_EQ(second.end["reason"], "complete");
  EXPECT_EQ(second.bytes, std::vector<uint8_t>(m.bytes.begin() + m.batch_offset(k), m.bytes.end()));
  std::vector<uint8_t> joined = first.bytes;
  joined.insert(joined.end(), second.bytes.begin(), second.bytes.end());
  EXPECT_EQ(joined, m.bytes);
  EXPECT_EQ(test::check_stream(joined, true), "");
}

TEST_F(WsStreamTest, ResumeRefusals) {
  const test::TestModel& m = model("cube");
  char sum[12];
  std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
  char wrong[12];
  std::snprintf(wrong, sizeof wrong, "%08x", m.header.finest_checksum ^ 1u);
  EXPECT_EQ(test::stream(port(), std::string("/v1/stream/cube?from_batch=1&checksum=") + wrong).status, 409);
  EXPECT_EQ(test::stream(port(), "/v1/stream/cube?from_batch=" +
                                     std::to_string(m.header.batch_count + 1) + "&checksum=" + sum)
                .status,
            416);
  const StreamResult no_sum = test::stream(port(), "/v1/stream/cube?from_batch=1");
  EXPECT_EQ(no_sum.status, 400);
  EXPECT_NE(no_sum.refusal_body.find("checksum"), std::string::npos) << no_sum.refusal_body;
  EXPECT_EQ(test::stream(port(), "/v1/stream/cube?max_faces=lots").status, 400);
  // From the last batch: DONE alone.
  const StreamResult done = test::stream(
      port(), "/v1/stream/cube?from_batch=" + std::to_string(m.header.batch_count) + "&checksum=" + sum);
  ASSERT_EQ(done.status, 101);
  EXPECT_EQ(done.bytes, std::vector<uint8_t>(m.bytes.end() - 12, m.bytes.end()));
  EXPECT_EQ(done.end["reason"], "complete");
}

TEST_F(WsStreamTest, TraversalAndUnknownIdsAre404) {
  for (const char* target :
       {"/v1/stream/nope", "/v1/stream/..", "/v1/stream/%2e%2e", "/v1/stream/..%2Fcube",
        "/v1/stream/%2Fetc%2Fpasswd", "/v1/stream//etc/passwd", "/v1/stream/cube%00",
        "/v1/stream/..%5Ccube", "/v1/stream/.pmcache", "/v1/stream/cube.pm", "/v1/stream/",
        "/v1/stream/cube/..", "/v1/models/cube", "/v1/stream/a%2"}) {
    const StreamResult r = test::stream(port(), target);
    EXPECT_EQ(r.status, 404) << target;
  }
  expect_still_serving();
}

// A stream slow enough (rate-capped) that a client's message, sent once the base mesh is in,
// arrives while it runs.
StreamResult hostile(uint16_t port, const std::function<void(WsClient&)>& send) {
  StreamResult r;
  WsClient c(port);
  r.status = c.handshake("/v1/stream/sphere?rate=20000");
  if (r.status != 101) return r;
  bool sent = false;
  c.read_all(r, [&](WsClient& client, bool, const std::string&) {
    if (!sent && r.binary_frames == 2) {
      send(client);
      sent = true;
    }
    return true;
  });
  return r;
}

TEST_F(WsStreamTest, HostileMessagesCloseWithTheirCode) {
  const uint64_t too_big_before = server_->metrics().error_count(ErrorKind::kMessageTooBig);
  StreamResult r = hostile(port(), [](WsClient& c) { c.send_text(std::string(5000, ' ')); });
  EXPECT_EQ(r.close_code, 1009);
  EXPECT_TRUE(r.end.is_null());
  EXPECT_TRUE(test::eventually([&] {
    return server_->metrics().error_count(ErrorKind::kMessageTooBig) > too_big_before;
  }));

  r = hostile(port(), [](WsClient& c) { c.send_text("{not json"); });
  EXPECT_EQ(r.close_code, 1007);
  r = hostile(port(), [](WsClient& c) { c.send_text("[1,2]"); });
  EXPECT_EQ(r.close_code, 1007);
  r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":7})"); });
  EXPECT_EQ(r.close_code, 1007);
  r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":"explode"})"); });
  EXPECT_EQ(r.close_code, 1008);
  r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":"rate","bytes_per_s":"fast"})"); });
  EXPECT_EQ(r.close_code, 1008);
  r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":"limit","max_error":-1})"); });
  EXPECT_EQ(r.close_code, 1008);
  r = hostile(port(), [](WsClient& c) { c.send_binary("\x89PMS"); });
  EXPECT_EQ(r.close_code, 1003);
  expect_still_serving();
}

TEST_F(WsStreamTest, ControlMessages) {
  // stop: end with "stopped" after the chunk in progress.
  StreamResult r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":"stop"})"); });
  EXPECT_EQ(r.close_code, 1000);
  EXPECT_EQ(r.end["reason"], "stopped");
  EXPECT_EQ(r.end["bytes_sent"], r.bytes.size());
  EXPECT_LT(r.bytes.size(), model("sphere").bytes.size());
  EXPECT_EQ(test::check_stream(r.bytes, false), "");

  // limit: a face target already met by the batch sent stops the stream at once.
  r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":"limit","max_faces":1})"); });
  EXPECT_EQ(r.end["reason"], "limit");
  EXPECT_EQ(test::check_stream(r.bytes, false), "");

  // rate 0 lifts the cap: the rest arrives at once and the stream completes.
  const auto t0 = std::chrono::steady_clock::now();
  r = hostile(port(), [](WsClient& c) { c.send_text(R"({"type":"rate","bytes_per_s":0})"); });
  EXPECT_EQ(r.end["reason"], "complete");
  EXPECT_EQ(r.bytes, model("sphere").bytes);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));

  // pause: nothing arrives until resume.
  WsClient c(port());
  ASSERT_EQ(c.handshake("/v1/stream/cube?rate=4000"), 101);
  StreamResult p;
  std::string msg;
  bool binary = false;
  ASSERT_TRUE(c.read(msg, &binary, p));  // hello
  c.send_text(R"({"type":"pause"})");
  // Whatever was in flight may still come; then silence.
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const uint64_t sent_paused = server_->metrics().bytes_sent_total.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  EXPECT_EQ(server_->metrics().bytes_sent_total.load(), sent_paused);
  c.send_text(R"({"type":"rate","bytes_per_s":0})");
  c.send_text(R"({"type":"resume"})");
  c.read_all(p);
  EXPECT_EQ(p.end["reason"], "complete");
  EXPECT_EQ(p.bytes.size() + msg.size() * binary, model("cube").bytes.size());
}

TEST_F(WsStreamTest, RateCapPacesTheStream) {
  const test::TestModel& m = model("cube");
  // Every frame is paid for before it starts, so the whole stream takes size / rate.
  const uint64_t rate = m.bytes.size();  // bytes per second: about a second
  const auto t0 = std::chrono::steady_clock::now();
  const StreamResult r = test::stream(port(), "/v1/stream/cube?rate=" + std::to_string(rate));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.status, 101);
  EXPECT_EQ(r.hello["rate"], rate);
  EXPECT_EQ(r.bytes, m.bytes);
  EXPECT_NEAR(seconds, double(m.bytes.size()) / double(rate), 0.25) << "rate " << rate;
}

// The base mesh is paid for like any other frame: a capped stream cannot deliver it faster
// than the cap, however short the stream.
TEST_F(WsStreamTest, RateCapHoldsForTheBaseMesh) {
  const test::TestModel& m = model("cube");
  const uint64_t through_base = m.batch_offset(0);  // header and base chunks
  const uint64_t rate = through_base * 4;           // a quarter of a second for them
  WsClient c(port());
  ASSERT_EQ(c.handshake("/v1/stream/cube?rate=" + std::to_string(rate)), 101);
  StreamResult r;
  std::string msg;
  bool binary = false;
  ASSERT_TRUE(c.read(msg, &binary, r));  // hello
  ASSERT_FALSE(binary);
  const auto t0 = std::chrono::steady_clock::now();
  uint64_t received = 0;
  while (received < through_base) {
    ASSERT_TRUE(c.read(msg, &binary, r));
    ASSERT_TRUE(binary) << msg;
    received += msg.size();
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(seconds, 0.9 * double(through_base) / double(rate));
}

TEST_F(WsStreamTest, TwoHundredConcurrentSessionsAllComplete) {
  const test::TestModel& m = model("cube");
  constexpr int kSessions = 200;
  // Async clients on one thread: all 200 are open at once.
  test::net::io_context ioc;
  struct Client {
    explicit Client(test::net::io_context& ioc) : ws(ioc) {}
    test::websocket::stream<test::beast::tcp_stream> ws;
    test::beast::flat_buffer buffer;
    std::vector<uint8_t> bytes;
    bool got_end = false;
    int close_code = -1;
  };
  std::vector<std::unique_ptr<Client>> clients;
  const test::tcp::endpoint ep(test::net::ip::make_address("127.0.0.1"), port());
  std::function<void(Client&)> read_next = [&](Client& c) {
    c.ws.async_read(c.buffer, [&, pc = &c](test::beast::error_code ec, size_t) {
      if (ec) {
        if (ec == test::websocket::error::closed) pc->close_code = int(pc->ws.reason().code);
        return;
      }
      const auto* p = static_cast<const uint8_t*>(pc->buffer.data().data());
      if (pc->ws.got_binary()) {
        pc->bytes.insert(pc->bytes.end(), p, p + pc->buffer.size());
      } else if (std::string_view(reinterpret_cast<const char*>(p), pc->buffer.size())
                     .find("\"end\"") != std::string_view::npos) {
        pc->got_end = true;
      }
      pc->buffer.consume(pc->buffer.size());
      read_next(*pc);
    });
  };
  for (int i = 0; i < kSessions; ++i) {
    clients.push_back(std::make_unique<Client>(ioc));
    Client& c = *clients.back();
    test::beast::get_lowest_layer(c.ws).expires_after(std::chrono::seconds(30));
    test::beast::get_lowest_layer(c.ws).async_connect(ep, [&, pc = &c](test::beast::error_code ec) {
      if (ec) return;
      pc->ws.async_handshake("127.0.0.1", "/v1/stream/cube", [&, pc](test::beast::error_code ec2) {
        if (ec2) return;
        test::beast::get_lowest_layer(pc->ws).expires_never();
        read_next(*pc);
      });
    });
  }
  ioc.run_for(std::chrono::seconds(60));
  int complete = 0;
  for (const auto& c : clients) complete += c->bytes == m.bytes && c->got_end && c->close_code == 1000;
  EXPECT_EQ(complete, kSessions);
  EXPECT_TRUE(test::eventually([] { return server_->metrics().sessions_active.load() == 0; }));
}

TEST(WsStalledTest, AStalledReaderCostsAtMostOneFrame) {
  const test::TestModel& m = ServerModels::get()["sphere"];
  // Small kernel buffers on both sides, so the stream stalls long before its end.
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.send_buffer = 4096;
  std::unique_ptr<Server> server_ = test::start_server(o);
  ASSERT_TRUE(server_);
  const auto port = [&] { return server_->port(); };
  // A client that never reads, with a tiny receive window.
  test::net::io_context ioc;
  test::websocket::stream<test::tcp::socket> ws(ioc);
  ws.next_layer().open(test::tcp::v4());
  ws.next_layer().set_option(test::net::socket_base::receive_buffer_size(2048));
  ws.next_layer().connect({test::net::ip::make_address("127.0.0.1"), port()});
  test::set_socket_timeout(ws.next_layer(), 10);
  ws.handshake("127.0.0.1", "/v1/stream/sphere");
  ASSERT_TRUE(test::eventually([&] { return server_->metrics().bytes_in_flight.load() > 0; }, 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // One write in flight, no queue: at most the largest frame, however long it stalls.
  EXPECT_LE(uint64_t(server_->metrics().bytes_in_flight.load()), m.largest_unit() + 12);
  EXPECT_EQ(server_->metrics().sessions_active.load(), 1);
  EXPECT_LT(server_->metrics().bytes_sent_total.load(), m.bytes.size());  // it did stall
  // Meanwhile everybody else is served.
  const StreamResult other = test::stream(port(), "/v1/stream/cube");
  EXPECT_EQ(other.bytes, ServerModels::get()["cube"].bytes);
  ws.next_layer().close();
  EXPECT_TRUE(test::eventually([&] { return server_->metrics().sessions_active.load() == 0; }));
  EXPECT_EQ(server_->metrics().bytes_in_flight.load(), 0);
}

TEST(WsLimitsTest, TooManySessionsIs503AndFreesUp) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.max_sessions = 2;
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  auto a = std::make_unique<WsClient>(server->port());
  auto b = std::make_unique<WsClient>(server->port());
  ASSERT_EQ(a->handshake("/v1/stream/sphere?rate=1000"), 101);
  ASSERT_EQ(b->handshake("/v1/stream/sphere?rate=1000"), 101);
  const StreamResult refused = test::stream(server->port(), "/v1/stream/cube");
  EXPECT_EQ(refused.status, 503);
  EXPECT_EQ(server->metrics().error_count(ErrorKind::kTooManySessions), 1u);
  a->drop();
  a.reset();
  ASSERT_TRUE(test::eventually([&] { return server->context().registry.streams() < 2; }));
  const StreamResult ok = test::stream(server->port(), "/v1/stream/cube");
  EXPECT_EQ(ok.status, 101);
  EXPECT_EQ(ok.bytes, ServerModels::get()["cube"].bytes);
}

// A stream request that waits for its model (still loading) holds a stream slot, so the caps
// bound waiting connections too; once the model is there it streams as usual.
TEST(WsLimitsTest, RequestsWaitingForAModelCountAgainstTheCap) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.max_sessions = 1;
  std::promise<void> started, release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> held{false};
  o.load_model = [&](const std::string& id, const std::string& path) {
    if (id == "sphere" && !held.exchange(true)) {
      started.set_value();
      released.wait();
    }
    return load_model(id, path);
  };
  std::once_flag once;
  auto release_load = [&] { std::call_once(once, [&] { release.set_value(); }); };
  // Released on every way out, so that a failed assertion does not leave the loader waiting.
  const std::shared_ptr<void> guard(nullptr, [&](void*) { release_load(); });
  // Started without waiting for the models (test::start_server waits: here "sphere" is held).
  Result<std::unique_ptr<Server>> created = Server::create(o);
  ASSERT_TRUE(created) << created.status().message();
  std::unique_ptr<Server> server = std::move(*created);
  server->start();
  started.get_future().wait();
  std::future<StreamResult> waiting =
      std::async(std::launch::async, [&] { return test::stream(server->port(), "/v1/stream/sphere"); });
  ASSERT_TRUE(test::eventually([&] { return server->context().registry.streams() == 1; }))
      << "the waiting request holds the one slot";
  const StreamResult refused = test::stream(server->port(), "/v1/stream/cube");
  EXPECT_EQ(refused.status, 503);
  EXPECT_EQ(waiting.wait_for(std::chrono::milliseconds(0)), std::future_status::timeout);
  release_load();
  const StreamResult streamed = waiting.get();
  EXPECT_EQ(streamed.status, 101);
  EXPECT_EQ(streamed.bytes, ServerModels::get()["sphere"].bytes);
  EXPECT_TRUE(test::eventually([&] { return server->context().registry.streams() == 0; }));
}

TEST(WsLimitsTest, PerAddressCap) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.max_sessions_per_ip = 1;
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  WsClient a(server->port());
  ASSERT_EQ(a.handshake("/v1/stream/sphere?rate=1000"), 101);
  StreamResult r = test::stream(server->port(), "/v1/stream/cube");
  EXPECT_EQ(r.status, 503);
  EXPECT_NE(r.refusal_body.find("address"), std::string::npos) << r.refusal_body;
}

TEST(WsLimitsTest, ServerRateLimitCapsTheClient) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.rate_limit = 50000;
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  WsClient a(server->port());
  ASSERT_EQ(a.handshake("/v1/stream/cube?rate=90000000"), 101);
  StreamResult r;
  std::string msg;
  bool binary = true;
  ASSERT_TRUE(a.read(msg, &binary, r));
  EXPECT_EQ(json::parse(msg)["rate"], 50000);
  WsClient b(server->port());
  ASSERT_EQ(b.handshake("/v1/stream/cube"), 101);
  ASSERT_TRUE(b.read(msg, &binary, r));
  EXPECT_EQ(json::parse(msg)["rate"], 50000);  // asking for no cap gets the server's
}

TEST(WsLimitsTest, TokenRequired) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.token = "s3cret";
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube").status, 401);
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube", "Bearer wrong").status, 401);
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube?token=s3cre").status, 401);
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube", "Bearer s3cret").bytes,
            ServerModels::get()["cube"].bytes);
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube?token=s3cret").bytes,
            ServerModels::get()["cube"].bytes);
  EXPECT_EQ(server->metrics().error_count(ErrorKind::kUnauthorized), 3u);
}

TEST(WsLimitsTest, SlowlorisIsDroppedAfterTheHandshakeTimeout) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.handshake_timeout = std::chrono::milliseconds(300);
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  test::net::io_context ioc;
  test::tcp::socket s(ioc);
  s.connect({test::net::ip::make_address("127.0.0.1"), server->port()});
  test::set_socket_timeout(s, 5);
  const auto t0 = std::chrono::steady_clock::now();
  // Half a request, then a byte now and then: never a whole one.
  test::net::write(s, test::net::buffer(std::string("GET /v1/stream/cube HTTP/1.1\r\nHost: x\r\n")));
  test::beast::error_code ec;
  for (int i = 0; i < 20 && !ec; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    test::net::write(s, test::net::buffer("X", 1), ec);
  }
  char byte;
  s.read_some(test::net::buffer(&byte, 1), ec);  // the server hangs up
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(ec == test::net::error::eof || ec == test::net::error::connection_reset ||
              ec == test::net::error::broken_pipe) << ec.message();
  EXPECT_LT(seconds, 1.5);
  EXPECT_GE(server->metrics().error_count(ErrorKind::kHandshakeTimeout), 1u);
  EXPECT_EQ(test::stream(server->port(), "/v1/stream/cube").bytes, ServerModels::get()["cube"].bytes);
}

TEST(WsShutdownTest, StopClosesStreamsWith1001) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  constexpr int kClients = 3;
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.push_back(std::make_unique<WsClient>(server->port()));
    ASSERT_EQ(clients.back()->handshake("/v1/stream/sphere?rate=5000"), 101);
  }
  std::vector<StreamResult> results(kClients);
  std::vector<std::thread> readers;
  for (int i = 0; i < kClients; ++i) {
    readers.emplace_back([&, i] { clients[i]->read_all(results[i]); });
  }
  ASSERT_TRUE(test::eventually([&] { return server->metrics().sessions_active.load() == kClients; }));
  const auto t0 = std::chrono::steady_clock::now();
  server->stop();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (auto& t : readers) t.join();
  EXPECT_LT(seconds, 4.0);  // the closes take milliseconds; the grace period is 3 s
  const std::vector<uint8_t>& file = ServerModels::get()["sphere"].bytes;
  for (const StreamResult& r : results) {
    EXPECT_EQ(r.close_code, 1001);
    EXPECT_TRUE(r.end.is_null());
    ASSERT_LT(r.bytes.size(), file.size());
    EXPECT_TRUE(std::equal(r.bytes.begin(), r.bytes.end(), file.begin()));  // a prefix
  }
}

}  // namespace
}  // namespace pm
