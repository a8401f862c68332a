// The network client against the real server (server/net, pm_server), in process on an
// ephemeral loopback port, with .pm files built in the test; and the real pmstream-client
// executable for fetch and load.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>
#include <thread>
#include <nlohmann/json.hpp>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>

#include "client/net/http_fetch.h"
#include "client/net/stream_session.h"
#include "common/checksum.h"
#include "common/lod_mesh.h"
#include "net_test_models.h"
#include "self_signed_cert.h"
#include "server/net/server.h"
#include "tools/tool_runner.h"

namespace pm::net {
namespace {

constexpr const char* kToken = "sesame";

class EndToEndTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::ScratchDir("client-net");
    // Small batches so the streams have many chunks to drop and resume between.
    EncodeOptions small;
    small.first_batch = 16;
    small.max_batch = 128;
    bunny_ = new test::EncodedModel(test::bunny_model(small));
    sphere_ = new test::EncodedModel(test::sphere_model(10, 12, small));
    const std::filesystem::path models = dir_->path() / "models";
    std::filesystem::create_directories(models);
    test::write_bytes(models / "bunny.pm", bunny_->bytes.data(), bunny_->bytes.size());
    test::write_bytes(models / "sphere.pm", sphere_->bytes.data(), sphere_->bytes.size());
    std::vector<uint8_t> bad = sphere_->bytes;
    bad[bad.size() / 2] ^= 0x20;
    test::write_bytes(models / "damaged.pm", bad.data(), bad.size());

    ServerOptions options;
    options.models_dir = models.string();
    options.host = "127.0.0.1";
    options.port = 0;
    options.threads = 1;
    options.log_level = LogLevel::kOff;
    link_server_ = start(options);  // the default frames (they grow with the link's rate)
    // Frames that only double from the base, as on a slow link: a forced drop then lands after
    // some batches, so the drop tests resume (over loopback the default puts the whole stream
    // after the base in one frame, and a drop inside it starts the stream over).
    options.frame_time = std::chrono::microseconds(0);
    server_ = start(options);
    options.token = kToken;
    token_server_ = start(options);
    options.token.clear();
    if (test::write_self_signed_cert(cert_path(), dir_->file("key.pem"))) {
      options.tls_cert = cert_path();
      options.tls_key = dir_->file("key.pem");
      tls_server_ = start(options);
    }
  }
  static void TearDownTestSuite() {
    delete server_;
    delete link_server_;
    delete token_server_;
    delete tls_server_;
    delete bunny_;
    delete sphere_;
    delete dir_;
  }

  static Server* start(const ServerOptions& options) {
    Result<std::unique_ptr<Server>> s = Server::create(options);
    if (!s) {
      ADD_FAILURE() << "server: " << s.status().message();
      return nullptr;
    }
    (*s)->start();
    return s->release();
  }

  static std::string url(const std::string& model, Server* server = server_,
                         const char* scheme = "ws") {
    return std::string(scheme) + "://127.0.0.1:" + std::to_string(server->port()) +
           "/v1/stream/" + model;
  }
  static std::string cert_path() { return dir_->file("cert.pem"); }

  struct Fetched {
    StreamResult result;
    QuantizedMesh mesh;  // the receiver's LOD at the end
    std::vector<VertexSplit> vsplits;
  };

  // Runs one session to its end on an io_context of its own.
  static Fetched fetch(const std::string& text, const SessionOptions& options = {},
                       StreamRequest request = {}, boost::asio::ssl::context* tls = nullptr) {
    Result<StreamUrl> u = parse_stream_url(text);
    EXPECT_TRUE(u) << u.status().message();
    request.url = *u;
    Fetched out;
    boost::asio::io_context ioc;
    start_stream_session(ioc, tls, request, options, nullptr,
                         [&out](const StreamResult& r, const StreamReceiver* rx) {
                           out.result = r;
                           if (rx != nullptr && rx->has_base()) out.mesh = rx->lod().to_mesh();
                         });
    ioc.run();
    return out;
  }

  // The .pm file's URL on the server's HTTP route (PROTOCOL.md 6.6).
  static std::string file_url(const std::string& model, Server* server = server_,
                              const char* scheme = "http") {
    return std::string(scheme) + "://127.0.0.1:" + std::to_string(server->port()) +
           "/v1/models/" + model + ".pm";
  }

  // Downloads one .pm file by GET (start_http_fetch), to its end.
  static Fetched fetch_file(const std::string& text, StreamRequest request = {},
                            boost::asio::ssl::context* tls = nullptr,
                            SessionOptions options = {}) {
    Result<StreamUrl> u = parse_stream_url(text);
    EXPECT_TRUE(u) << u.status().message();
    request.url = *u;
    EXPECT_TRUE(is_file_url(request.url)) << text;
    Fetched out;
    boost::asio::io_context ioc;
    options.keep_vsplits = true;
    start_http_fetch(ioc, tls, request, options, nullptr,
                     [&out](const StreamResult& r, const StreamReceiver* rx) {
                       out.result = r;
                       if (rx != nullptr && rx->has_base()) {
                         out.mesh = rx->lod().to_mesh();
                         out.vsplits = rx->pm().vsplits;
                       }
                     });
    ioc.run();
    return out;
  }

  // The whole bunny model in one connection, to its exact mesh, its times in order.
  static void expect_whole_bunny(const Fetched& f) {
    ASSERT_TRUE(f.result.status) << f.result.status.message();
    EXPECT_TRUE(f.result.complete);
    EXPECT_EQ(f.result.end_reason, "complete");
    EXPECT_EQ(f.result.bytes, bunny_->bytes.size());
    EXPECT_EQ(f.result.hello.bytes, bunny_->bytes.size());
    EXPECT_EQ(f.result.hello.finest_checksum, bunny_->checksum);
    EXPECT_EQ(f.result.vsplits, bunny_->pm.vsplits.size());
    EXPECT_EQ(f.result.connections, 1u);
    EXPECT_LE(0, f.result.t_hello);
    EXPECT_LE(f.result.t_hello, f.result.t_base);
    EXPECT_LE(f.result.t_base, f.result.t_end);
    EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
  }

  static test::RunResult client(const std::vector<std::string>& args) {
    return test::run_tool(PM_CLIENT_EXE, args, *dir_);
  }
  // Runs `pmstream-client load ... --json`, expects exit status 0, returns its report.
  static nlohmann::json load_report(std::vector<std::string> args) {
    args.insert(args.begin(), "load");
    args.push_back("--json");
    const test::RunResult r = client(args);
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    return nlohmann::json::parse(r.out, nullptr, /*allow_exceptions=*/false);
  }
  // 12 streams of `url` on 3 reused connections, counted only (--discard), all whole; then with a
  // forced drop in every stream, each going on on a new connection that later streams reuse.
  // A resumed WebSocket stream may receive part of a batch again (resends_part_batches); a download
  // resumes at the next byte.
  static void expect_reused_streams(const std::string& url, uint64_t size, bool resends_part_batches) {
    nlohmann::json j = load_report({url, "--clients", "3", "--streams", "12", "--reuse-connection", "--discard"});
    EXPECT_EQ(j["sessions_ok"], 12);
    EXPECT_EQ(j["sessions_complete"], 12);
    EXPECT_EQ(j["connections"], 3);
    EXPECT_EQ(j["bytes"], 12 * size);
    j = load_report({url, "--clients", "3", "--streams", "12", "--reuse-connection", "--drop", "1", "--seed", "5"});
    EXPECT_EQ(j["sessions_ok"], 12);
    EXPECT_EQ(j["sessions_complete"], 12);
    // (A stream dropped before its first batch starts over, without a second drop.)
    EXPECT_EQ(j["forced_drops"], 12);
    EXPECT_EQ(j["connections"], 3 + 12);
    if (resends_part_batches) {
      EXPECT_GE(j["bytes"].get<uint64_t>(), 12 * size);
    } else {
      EXPECT_EQ(j["bytes"], 12 * size);
    }
  }

  static test::ScratchDir* dir_;
  static test::EncodedModel* bunny_;
  static test::EncodedModel* sphere_;
  static Server* server_;
  static Server* link_server_;
  static Server* token_server_;
  static Server* tls_server_;
};
test::ScratchDir* EndToEndTest::dir_ = nullptr;
test::EncodedModel* EndToEndTest::bunny_ = nullptr;
test::EncodedModel* EndToEndTest::sphere_ = nullptr;
Server* EndToEndTest::server_ = nullptr;
Server* EndToEndTest::link_server_ = nullptr;
Server* EndToEndTest::token_server_ = nullptr;
Server* EndToEndTest::tls_server_ = nullptr;

TEST_F(EndToEndTest, FullStreamRebuildsTheEncodedMeshWithItsChecksum) {
  ASSERT_NE(server_, nullptr);
  const Fetched f = fetch(url("bunny"));
  expect_whole_bunny(f);
  // The same mesh as decoding the file itself, vertex for vertex.
  Result<ProgressiveMesh> local = decode_pm(bunny_->bytes.data(), bunny_->bytes.size());
  ASSERT_TRUE(local);
  Result<QuantizedMesh> expected = extract_lod(*local, local->vsplits.size());
  ASSERT_TRUE(expected);
  EXPECT_EQ(f.mesh.positions, expected->positions);
  EXPECT_EQ(f.mesh.indices, expected->indices);
}

TEST_F(EndToEndTest, ForcedDropsResumeToTheExactMesh) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    SessionOptions options;
    options.drop_probability = 1;
    options.seed = seed;
    const Fetched f = fetch(url("bunny"), options);
    ASSERT_TRUE(f.result.status) << "seed " << seed << ": " << f.result.status.message();
    EXPECT_TRUE(f.result.complete) << "seed " << seed;
    EXPECT_EQ(f.result.forced_drops, 1u) << "seed " << seed;
    EXPECT_EQ(f.result.connections, 2u) << "seed " << seed;
    EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum) << "seed " << seed;
    // A resumed connection sends exactly the bytes that were missing (a drop before the base
    // mesh starts over instead).
    if (f.result.resumes == 1) {
      EXPECT_EQ(f.result.bytes, bunny_->bytes.size()) << "seed " << seed;
    }
  }
}

TEST_F(EndToEndTest, DiscardModeCountsTheWholeStream) {
  SessionOptions options;
  options.decode = false;
  options.drop_probability = 1;
  options.seed = 3;
  const Fetched f = fetch(url("bunny"), options);
  ASSERT_TRUE(f.result.status) << f.result.status.message();
  EXPECT_TRUE(f.result.complete);
  EXPECT_EQ(f.result.forced_drops, 1u);
  if (f.result.resumes == 1) {
    EXPECT_EQ(f.result.bytes, bunny_->bytes.size());
  }
  EXPECT_EQ(f.result.batches, f.result.hello.batches);
}

TEST_F(EndToEndTest, MaxFacesStopsAtTheFirstBatchThatReachesIt) {
  StreamRequest request;
  request.max_faces = 800;
  const Fetched f = fetch(url("bunny"), {}, request);
  ASSERT_TRUE(f.result.status) << f.result.status.message();
  EXPECT_FALSE(f.result.complete);
  EXPECT_EQ(f.result.end_reason, "limit");
  EXPECT_GE(f.mesh.face_count(), 800u);
  EXPECT_LT(f.result.bytes, bunny_->bytes.size());
}

TEST_F(EndToEndTest, RateCapIsHonouredWithinTenPercent) {
  // At this rate the bunny takes about 1.5 s.
  const uint64_t rate = bunny_->bytes.size() * 2 / 3;
  StreamRequest request;
  request.rate = rate;
  const Fetched f = fetch(url("bunny"), {}, request);
  ASSERT_TRUE(f.result.status) << f.result.status.message();
  ASSERT_TRUE(f.result.complete);
  EXPECT_EQ(f.result.hello.rate, rate);
  const double seconds = f.result.t_end - f.result.t_hello;
  const double achieved = double(f.result.bytes) / seconds;
  EXPECT_GT(achieved, 0.9 * double(rate)) << seconds << " s";
  EXPECT_LT(achieved, 1.1 * double(rate)) << seconds << " s";
}

TEST_F(EndToEndTest, UnknownModelIsAClear404) {
  const Fetched f = fetch(url("no-such-model"));
  ASSERT_FALSE(f.result.status);
  EXPECT_EQ(f.result.error_kind, "http_404");
  EXPECT_EQ(f.result.http_status, 404);
  EXPECT_NE(f.result.status.message().find("404"), std::string::npos) << f.result.status.message();
  EXPECT_NE(f.result.status.message().find("no-such-model"), std::string::npos);
  EXPECT_EQ(f.result.connections, 1u) << "a refusal is not retried";
}

TEST_F(EndToEndTest, TokenIsRequiredAndAccepted) {
  ASSERT_NE(token_server_, nullptr);
  const Fetched none = fetch(url("sphere", token_server_));
  ASSERT_FALSE(none.result.status);
  EXPECT_EQ(none.result.error_kind, "http_401");
  EXPECT_NE(none.result.status.message().find("token"), std::string::npos)
      << none.result.status.message();
  StreamRequest wrong;
  wrong.token = "open";
  EXPECT_EQ(fetch(url("sphere", token_server_), {}, wrong).result.error_kind, "http_401");
  StreamRequest right;
  right.token = kToken;
  const Fetched ok = fetch(url("sphere", token_server_), {}, right);
  ASSERT_TRUE(ok.result.status) << ok.result.status.message();
  EXPECT_TRUE(ok.result.complete);
}

TEST_F(EndToEndTest, DamagedModelFileIsNeverStreamedAsAMesh) {
  // The server validates its files at start: a flipped byte keeps the model off the server.
  const Fetched f = fetch(url("damaged"));
  ASSERT_FALSE(f.result.status);
  EXPECT_TRUE(f.result.error_kind == "http_404" || f.result.error_kind == "corrupt")
      << f.result.error_kind << ": " << f.result.status.message();
}

TEST_F(EndToEndTest, NothingListeningIsAConnectError) {
  // Bind and close a port so that nothing listens on it.
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::acceptor a(ioc, {boost::asio::ip::make_address("127.0.0.1"), 0});
  const uint16_t port = a.local_endpoint().port();
  a.close();
  SessionOptions options;
  options.max_reconnects = 1;
  const Fetched f = fetch("ws://127.0.0.1:" + std::to_string(port) + "/v1/stream/x", options);
  ASSERT_FALSE(f.result.status);
  EXPECT_EQ(f.result.error_kind, "connect");
  EXPECT_NE(f.result.status.message().find("cannot connect"), std::string::npos);
}

TEST_F(EndToEndTest, WssWithTheServersCertificateStreamsTheExactMesh) {
  ASSERT_NE(tls_server_, nullptr);
  Result<std::shared_ptr<boost::asio::ssl::context>> ctx = make_tls_context(false, cert_path());
  ASSERT_TRUE(ctx) << ctx.status().message();
  SessionOptions options;
  options.drop_probability = 1;  // a resume over TLS too
  options.seed = 5;
  const Fetched f = fetch(url("bunny", tls_server_, "wss"), options, {}, ctx->get());
  ASSERT_TRUE(f.result.status) << f.result.status.message();
  EXPECT_TRUE(f.result.complete);
  EXPECT_EQ(f.result.forced_drops, 1u);
  EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
}

TEST_F(EndToEndTest, WssRefusesAnUntrustedCertificate) {
  ASSERT_NE(tls_server_, nullptr);
  Result<std::shared_ptr<boost::asio::ssl::context>> ctx = make_tls_context(false, "");
  ASSERT_TRUE(ctx) << ctx.status().message();
  const Fetched f = fetch(url("sphere", tls_server_, "wss"), {}, {}, ctx->get());
  ASSERT_FALSE(f.result.status);
  EXPECT_EQ(f.result.error_kind, "tls");
  EXPECT_NE(f.result.status.message().find("TLS handshake"), std::string::npos)
      << f.result.status.message();
  // --insecure skips the check.
  Result<std::shared_ptr<boost::asio::ssl::context>> insecure = make_tls_context(true, "");
  ASSERT_TRUE(insecure);
  EXPECT_TRUE(fetch(url("sphere", tls_server_, "wss"), {}, {}, insecure->get()).result.complete);
}

TEST_F(EndToEndTest, APmFileOverHttpRefinesToTheExactMesh) {
  // The file route by GET: the same bytes, decoded as they arrive, to the same mesh.
  const Fetched f = fetch_file(file_url("bunny"));
  expect_whole_bunny(f);
  EXPECT_EQ(f.result.hello.model, "bunny");

  // Limits are the client's: max_faces stops after the first batch that reaches it (not
  // before batch 1), max_bytes at the byte, with the complete chunks decoded.
  StreamRequest faces;
  faces.max_faces = 1500;
  const Fetched some = fetch_file(file_url("bunny"), faces);
  ASSERT_TRUE(some.result.status) << some.result.status.message();
  EXPECT_FALSE(some.result.complete);
  EXPECT_EQ(some.result.end_reason, "limit");
  EXPECT_GE(some.mesh.face_count(), 1500u);
  EXPECT_GT(some.result.batches, 0u);
  EXPECT_LT(some.result.bytes, bunny_->bytes.size());
  // What arrived is a prefix of the model's splits.
  ASSERT_LE(some.vsplits.size(), bunny_->pm.vsplits.size());
  for (size_t i = 0; i < some.vsplits.size(); i += 97) {
    EXPECT_EQ(some.vsplits[i].vs, bunny_->pm.vsplits[i].vs) << i;
  }
  StreamRequest bytes;
  bytes.max_bytes = 6000;
  const Fetched head = fetch_file(file_url("bunny"), bytes);
  ASSERT_TRUE(head.result.status) << head.result.status.message();
  EXPECT_EQ(head.result.bytes, 6000u);
  EXPECT_EQ(head.result.end_reason, "limit");
  EXPECT_GT(head.mesh.face_count(), 0u);
  StreamRequest tiny;
  tiny.max_bytes = 50;  // before the base mesh ends: no mesh, a clear error
  const Fetched none = fetch_file(file_url("bunny"), tiny);
  ASSERT_FALSE(none.result.status);
  EXPECT_NE(none.result.status.message().find("no complete base mesh"), std::string::npos)
      << none.result.status.message();

  // An older format: the server rewrites the file; the same meshes.
  StreamRequest old;
  old.format_minor = 0;
  const Fetched raw = fetch_file(file_url("bunny"), old);
  ASSERT_TRUE(raw.result.status) << raw.result.status.message();
  EXPECT_EQ(raw.result.hello.version, "1.0");
  EXPECT_GT(raw.result.bytes, bunny_->bytes.size());
  EXPECT_EQ(mesh_checksum(raw.mesh), bunny_->checksum);
}

TEST_F(EndToEndTest, AForcedDropOfAPmFileDownloadResumesOnTheRealServer) {
  // The server's file route answers the resume's Range and If-Range (its ETag) with a 206.
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE(seed);
    SessionOptions options;
    options.drop_probability = 1;
    options.seed = seed;
    const Fetched f = fetch_file(file_url("bunny"), {}, nullptr, options);
    ASSERT_TRUE(f.result.status) << f.result.status.message();
    EXPECT_TRUE(f.result.complete);
    EXPECT_EQ(f.result.forced_drops, 1u);
    EXPECT_EQ(f.result.resumes, 1u);
    EXPECT_EQ(f.result.connections, 2u);
    EXPECT_EQ(f.result.bytes, bunny_->bytes.size());
    EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
  }
}

TEST_F(EndToEndTest, APmFileOverHttpReportsRefusalsAndDamage) {
  const Fetched missing = fetch_file(file_url("nope"));
  ASSERT_FALSE(missing.result.status);
  EXPECT_EQ(missing.result.error_kind, "http_404");
  EXPECT_EQ(missing.result.http_status, 404);
  const Fetched no_token = fetch_file(file_url("sphere", token_server_));
  EXPECT_EQ(no_token.result.error_kind, "http_401");
  StreamRequest with_token;
  with_token.token = kToken;
  EXPECT_TRUE(fetch_file(file_url("sphere", token_server_), with_token).result.complete);
  // The server refuses to serve a file that failed validation at all (404, not bytes).
  EXPECT_EQ(fetch_file(file_url("damaged")).result.error_kind, "http_404");
  // Over TLS with the server's certificate, and refused without it.
  ASSERT_NE(tls_server_, nullptr);
  Result<std::shared_ptr<boost::asio::ssl::context>> ctx = make_tls_context(false, cert_path());
  ASSERT_TRUE(ctx) << ctx.status().message();
  const Fetched tls = fetch_file(file_url("bunny", tls_server_, "https"), {}, ctx->get());
  ASSERT_TRUE(tls.result.status) << tls.result.status.message();
  EXPECT_EQ(mesh_checksum(tls.mesh), bunny_->checksum);
  Result<std::shared_ptr<boost::asio::ssl::context>> system = make_tls_context(false, "");
  ASSERT_TRUE(system);
  EXPECT_EQ(fetch_file(file_url("bunny", tls_server_, "https"), {}, system->get()).result.error_kind, "tls");
  // Nothing listening.
  const Fetched refused = fetch_file("http://127.0.0.1:1/v1/models/bunny.pm");
  ASSERT_FALSE(refused.result.status);
  EXPECT_NE(refused.result.status.message().find("cannot connect"), std::string::npos)
      << refused.result.status.message();
}

// A web server for the download tests, on a thread and an ephemeral loopback port: each of
// `connections` connections in turn gets its request read and reply(i, request) written, then
// is shut down, or with `hold` kept until the client closes it.
class ScriptedWebServer {
 public:
  using Reply = std::function<std::string(int connection, const std::string& request)>;
  ScriptedWebServer(int connections, Reply reply, bool hold = false)
      : acceptor_(ioc_, {boost::asio::ip::make_address("127.0.0.1"), 0}) {
    thread_ = std::thread([this, connections, reply = std::move(reply), hold] {
      for (int i = 0; i < connections; ++i) {
        boost::asio::ip::tcp::socket s(ioc_);
        boost::system::error_code ec;
        acceptor_.accept(s, ec);
        if (ec) return;
        boost::asio::streambuf request;
        boost::asio::read_until(s, request, "\r\n\r\n", ec);
        requests_.emplace_back(boost::asio::buffers_begin(request.data()), boost::asio::buffers_end(request.data()));
        boost::asio::write(s, boost::asio::buffer(reply(i, requests_.back())), ec);
        char byte;
        if (hold) s.read_some(boost::asio::buffer(&byte, 1), ec);  // until the client closes
        s.shutdown(boost::asio::ip::tcp::socket::shutdown_both, ec);
      }
    });
  }
  ~ScriptedWebServer() { join(); }
  void join() {
    if (thread_.joinable()) thread_.join();
  }
  std::string url(const std::string& path) const {
    return "http://127.0.0.1:" + std::to_string(acceptor_.local_endpoint().port()) + path;
  }
  const std::vector<std::string>& requests() const { return requests_; }  // after join()

 private:
  boost::asio::io_context ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::vector<std::string> requests_;
  std::thread thread_;
};

std::string http_reply(const std::string& status_and_headers, const std::string& body) {
  return "HTTP/1.1 " + status_and_headers + "\r\n\r\n" + body;
}

// A web server that sends half of the file, then hangs up: with its Content-Length (the
// download is cut) and without one (the body "ends" early). Never a mesh taken as complete.
TEST_F(EndToEndTest, APmFileCutShortIsAnErrorNotAMesh) {
  const std::string file(reinterpret_cast<const char*>(bunny_->bytes.data()), bunny_->bytes.size());
  for (const bool with_length : {true, false}) {
    SCOPED_TRACE(with_length ? "Content-Length" : "no Content-Length");
    ScriptedWebServer web(1, [&](int, const std::string&) {
      return http_reply("200 OK\r\nConnection: close" +
                            (with_length ? "\r\nContent-Length: " + std::to_string(file.size()) : ""),
                        file.substr(0, file.size() / 2));
    });
    const Fetched f = fetch_file(web.url("/files/bunny.pm"));
    ASSERT_FALSE(f.result.status);
    EXPECT_FALSE(f.result.complete);
    EXPECT_EQ(f.result.error_kind, with_length ? "dropped" : "truncated") << f.result.status.message();
    EXPECT_GT(f.result.batches, 0u);  // what came was decoded, and it is said to be partial
    EXPECT_LT(f.result.vsplits, bunny_->pm.vsplits.size());
  }
}

// A web server that drops the connection half-way: the download resumes at the next byte
// on a new connection (Range + If-Range), or, if the file changed meanwhile, stops with an
// error instead of mixing two files.
TEST_F(EndToEndTest, ADroppedPmFileDownloadResumesWithARange) {
  const std::string file(reinterpret_cast<const char*>(bunny_->bytes.data()), bunny_->bytes.size());
  const size_t half = file.size() / 2 + 7;  // inside a chunk
  const std::string length = "\r\nContent-Length: ";
  // The second answer: the rest (206), the same file whole (a server without ranges), or
  // another file.
  enum class Second { kRange, kWhole, kChanged };
  for (const Second second : {Second::kRange, Second::kWhole, Second::kChanged}) {
    SCOPED_TRACE(int(second));
    ScriptedWebServer web(2, [&](int connection, const std::string&) {
      if (connection == 0) {
        return http_reply("200 OK\r\nETag: \"v1\"" + length + std::to_string(file.size()), file.substr(0, half));
      }
      if (second == Second::kRange) {
        return http_reply("206 Partial Content\r\nETag: \"v1\"\r\nContent-Range: bytes " +
                              std::to_string(half) + "-" + std::to_string(file.size() - 1) + "/" +
                              std::to_string(file.size()) + length + std::to_string(file.size() - half),
                          file.substr(half));
      }
      const std::string etag = second == Second::kChanged ? "\"v2\"" : "\"v1\"";
      return http_reply("200 OK\r\nETag: " + etag + length + std::to_string(file.size()), file);
    });
    const Fetched f = fetch_file(web.url("/bunny.pm"));
    web.join();
    ASSERT_EQ(web.requests().size(), 2u);
    EXPECT_NE(web.requests()[1].find("Range: bytes=" + std::to_string(half) + "-\r\n"), std::string::npos)
        << web.requests()[1];
    EXPECT_NE(web.requests()[1].find("If-Range: \"v1\""), std::string::npos) << web.requests()[1];
    EXPECT_EQ(f.result.connections, 2u);
    EXPECT_EQ(f.result.resumes, 1u);
    if (second == Second::kChanged) {
      ASSERT_FALSE(f.result.status);
      EXPECT_EQ(f.result.error_kind, "changed") << f.result.status.message();
      EXPECT_FALSE(f.result.complete);
    } else {
      ASSERT_TRUE(f.result.status) << f.result.status.message();
      EXPECT_TRUE(f.result.complete);
      EXPECT_EQ(f.result.bytes, bunny_->bytes.size());
      EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
    }
  }
}

// A web server that sends the file in chunked transfer coding (no Content-Length), or
// compressed although asked for identity: the first is the same mesh, the second a clear error.
TEST_F(EndToEndTest, APmFileInChunksDecodesAndACompressedOneIsRefused) {
  const std::string file(reinterpret_cast<const char*>(bunny_->bytes.data()), bunny_->bytes.size());
  std::string chunked;
  for (size_t at = 0; at < file.size(); at += 3001) {
    const std::string piece = file.substr(at, 3001);
    char size[16];
    std::snprintf(size, sizeof size, "%zx", piece.size());
    chunked += std::string(size) + "\r\n" + piece + "\r\n";
  }
  chunked += "0\r\n\r\n";
  {
    ScriptedWebServer web(1, [&](int, const std::string&) {
      return http_reply("200 OK\r\nTransfer-Encoding: chunked", chunked);
    });
    const Fetched f = fetch_file(web.url("/bunny.pm"));
    ASSERT_TRUE(f.result.status) << f.result.status.message();
    EXPECT_TRUE(f.result.complete);
    EXPECT_EQ(f.result.bytes, file.size());
    EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
  }
  {
    ScriptedWebServer web(1, [&](int, const std::string&) {
      return http_reply("200 OK\r\nContent-Encoding: gzip\r\nContent-Length: 20", std::string(20, 'x'));
    });
    const Fetched f = fetch_file(web.url("/bunny.pm"));
    ASSERT_FALSE(f.result.status);
    EXPECT_EQ(f.result.error_kind, "protocol");
    EXPECT_NE(f.result.status.message().find("Content-Encoding gzip"), std::string::npos) << f.result.status.message();
  }
}

// A web server that stops sending in the middle of the body: the download times out.
TEST_F(EndToEndTest, AStalledPmFileDownloadTimesOut) {
  const std::string file(reinterpret_cast<const char*>(bunny_->bytes.data()), bunny_->bytes.size());
  ScriptedWebServer web(
      1,
      [&](int, const std::string&) {
        return http_reply("200 OK\r\nContent-Length: " + std::to_string(file.size()), file.substr(0, 3000));
      },
      /*hold=*/true);
  SessionOptions options;
  options.idle_timeout = std::chrono::milliseconds(300);
  const auto t0 = std::chrono::steady_clock::now();
  const Fetched f = fetch_file(web.url("/bunny.pm"), {}, nullptr, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(f.result.status);
  EXPECT_EQ(f.result.error_kind, "timeout") << f.result.status.message();
  EXPECT_EQ(f.result.bytes, 3000u);
  EXPECT_LT(seconds, 5.0);
}

// A web server that sends the file elsewhere: the download follows the Location (relative here,
// then to another origin, the real server's file route) on a new connection, sends the token
// only to the same origin, and gives up on a loop or a redirect without a Location.
TEST_F(EndToEndTest, APmFileDownloadFollowsRedirects) {
  const std::string file(reinterpret_cast<const char*>(bunny_->bytes.data()), bunny_->bytes.size());
  const std::string no_body = "\r\nContent-Length: 0";
  {
    ScriptedWebServer web(2, [&](int connection, const std::string&) {
      if (connection == 0) return http_reply("302 Found\r\nLocation: ../files/./bunny.pm" + no_body, "");
      return http_reply("200 OK\r\nETag: \"v1\"\r\nContent-Length: " + std::to_string(file.size()), file);
    });
    StreamRequest request;
    request.token = kToken;
    const Fetched f = fetch_file(web.url("/cdn/bunny.pm"), request);
    web.join();
    ASSERT_TRUE(f.result.status) << f.result.status.message();
    EXPECT_TRUE(f.result.complete);
    EXPECT_EQ(f.result.redirects, 1u);
    EXPECT_EQ(f.result.connections, 2u);
    EXPECT_EQ(f.result.hello.model, "bunny");
    EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
    ASSERT_EQ(web.requests().size(), 2u);
    EXPECT_EQ(web.requests()[1].rfind("GET /files/bunny.pm?format=", 0), 0u) << web.requests()[1];
    EXPECT_NE(web.requests()[1].find("Authorization: Bearer sesame"), std::string::npos) << web.requests()[1];
  }
  for (Server* target : {server_, token_server_}) {
    // 301 and 307 to an absolute URL on another port: the token is not sent there, so the
    // server that wants it refuses.
    ScriptedWebServer web(1, [&](int, const std::string&) {
      return http_reply(std::string(target == server_ ? "301 Moved Permanently" : "307 Temporary Redirect") +
                            "\r\nLocation: " + file_url("bunny", target) + no_body,
                        "");
    });
    StreamRequest request;
    request.token = kToken;
    const Fetched f = fetch_file(web.url("/bunny.pm"), request);
    EXPECT_EQ(f.result.redirects, 1u);
    if (target == server_) {
      ASSERT_TRUE(f.result.status) << f.result.status.message();
      EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
    } else {
      EXPECT_EQ(f.result.error_kind, "http_401") << f.result.status.message();
    }
  }
  {
    ScriptedWebServer web(6, [&](int, const std::string&) {
      return http_reply("302 Found\r\nLocation: /loop/bunny.pm" + no_body, "");
    });
    const Fetched f = fetch_file(web.url("/bunny.pm"));
    web.join();
    ASSERT_FALSE(f.result.status);
    EXPECT_EQ(f.result.error_kind, "redirect");
    EXPECT_NE(f.result.status.message().find("more than 5 redirects"), std::string::npos) << f.result.status.message();
    EXPECT_EQ(f.result.connections, 6u);
  }
  {
    ScriptedWebServer web(1, [&](int, const std::string&) { return http_reply("302 Found" + no_body, ""); });
    const Fetched f = fetch_file(web.url("/bunny.pm"));
    ASSERT_FALSE(f.result.status);
    EXPECT_EQ(f.result.error_kind, "redirect");
    EXPECT_NE(f.result.status.message().find("without a Location"), std::string::npos) << f.result.status.message();
  }
}

// --- the pmstream-client executable --------------------------------------------------------

TEST_F(EndToEndTest, FetchFacesIsByteIdenticalToDecodeFaces) {
  const std::string pm = dir_->file("models/bunny.pm");
  for (const char* faces : {"500", "2000"}) {
    const std::string a = dir_->file(std::string("decode-") + faces + ".ply");
    const std::string b = dir_->file(std::string("fetch-") + faces + ".ply");
    const test::RunResult d = client({"decode", pm, "--faces", faces, "-o", a});
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const test::RunResult f = client({"fetch", url("bunny"), "--faces", faces, "-o", b});
    ASSERT_EQ(f.exit_code, 0) << f.err;
    EXPECT_NE(f.out.find("partial"), std::string::npos) << f.out;
    const std::vector<uint8_t> da = test::read_bytes(a), fb = test::read_bytes(b);
    ASSERT_FALSE(da.empty());
    EXPECT_EQ(da, fb) << "--faces " << faces;
  }
}

TEST_F(EndToEndTest, FetchOfAPmFileIsByteIdenticalToDecode) {
  // fetch of the file's URL downloads it by GET; the outputs are decode's.
  const std::string pm = dir_->file("models/bunny.pm");
  for (const char* faces : {"", "700"}) {
    SCOPED_TRACE(faces);
    const std::string a = dir_->file(std::string("decode-http") + faces + ".ply");
    const std::string b = dir_->file(std::string("fetch-http") + faces + ".ply");
    std::vector<std::string> decode = {"decode", pm, "-o", a};
    std::vector<std::string> fetch = {"fetch", file_url("bunny"), "-o", b, "--json"};
    if (*faces) {
      for (auto* v : {&decode, &fetch}) v->insert(v->end(), {"--faces", faces});
    }
    ASSERT_EQ(client(decode).exit_code, 0);
    const test::RunResult f = client(fetch);
    ASSERT_EQ(f.exit_code, 0) << f.err;
    const nlohmann::json j = nlohmann::json::parse(f.out);
    EXPECT_EQ(j["checksum_ok"], !*faces) << f.out;
    EXPECT_EQ(j["connections"], 1) << f.out;
    EXPECT_EQ(j["end_reason"], *faces ? "limit" : "complete") << f.out;
    EXPECT_EQ(test::read_bytes(a), test::read_bytes(b));
  }
  // No pacing for a file download: --rate is a usage error there.
  const test::RunResult rate = client({"fetch", file_url("bunny"), "--rate", "10k"});
  EXPECT_EQ(rate.exit_code, 2);
  EXPECT_NE(rate.err.find("--rate needs a stream URL"), std::string::npos) << rate.err;
  const test::RunResult missing = client({"fetch", file_url("nope")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("HTTP 404"), std::string::npos) << missing.err;
}

TEST_F(EndToEndTest, AnOlderClientsFormatGetsTheSameMeshes) {
  // As a 1.M client would: the server rewrites the model, the meshes are the same.
  const std::string pm = dir_->file("models/bunny.pm");
  const std::string a = dir_->file("decode-full.ply");
  ASSERT_EQ(client({"decode", pm, "-o", a}).exit_code, 0);
  for (const char* format : {"1.0", "1.3"}) {
    const std::string b = dir_->file(std::string("fetch-") + format + ".ply");
    const test::RunResult f = client({"fetch", url("bunny"), "--format", format, "-o", b, "--json"});
    ASSERT_EQ(f.exit_code, 0) << f.err;
    const nlohmann::json j = nlohmann::json::parse(f.out);
    EXPECT_EQ(j["checksum_ok"], true) << f.out;
    EXPECT_EQ(j["version"], format) << f.out;
    EXPECT_EQ(test::read_bytes(b), test::read_bytes(a)) << format;
  }
  // The library session too, with a forced drop: the resume continues the rewritten stream.
  StreamRequest request;
  request.format_minor = 2;
  SessionOptions options;
  options.drop_probability = 1;
  options.seed = 4;
  const Fetched f = fetch(url("bunny"), options, request);
  ASSERT_TRUE(f.result.status) << f.result.status.message();
  EXPECT_TRUE(f.result.complete);
  EXPECT_EQ(f.result.forced_drops, 1u);
  EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum);
  EXPECT_NE(f.result.hello.bytes, bunny_->bytes.size());  // another stream of the same meshes
}

TEST_F(EndToEndTest, FetchWritesSnapshotsAndAJsonSummary) {
  const std::string out = dir_->file("snap.ply");
  const test::RunResult r =
      client({"fetch", url("bunny"), "-o", out, "--snapshots", "5,25,100", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["checksum_ok"], true);
  EXPECT_EQ(j["bytes"], bunny_->bytes.size());
  ASSERT_EQ(j["snapshots"].size(), 3u);
  double last_ms = 0;
  for (const auto& s : j["snapshots"]) {
    EXPECT_TRUE(std::filesystem::exists(s["file"].get<std::string>())) << s.dump();
    EXPECT_GE(s["ms"].get<double>(), last_ms);
    last_ms = s["ms"].get<double>();
  }
  EXPECT_TRUE(std::filesystem::exists(dir_->file("snap-5pct.ply")));
  // The 100 % snapshot and the output are both the full mesh, as decode writes it.
  const std::string full = dir_->file("decode-full.ply");
  ASSERT_EQ(client({"decode", dir_->file("models/bunny.pm"), "-o", full}).exit_code, 0);
  EXPECT_EQ(test::read_bytes(full), test::read_bytes(out));
  EXPECT_EQ(test::read_bytes(full), test::read_bytes(dir_->file("snap-100pct.ply")));
}

TEST_F(EndToEndTest, FetchErrorsExitOneWithAMessage) {
  const test::RunResult missing = client({"fetch", url("nope"), "--quiet"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("404"), std::string::npos) << missing.err;
  const test::RunResult token = client({"fetch", url("sphere", token_server_)});
  EXPECT_EQ(token.exit_code, 1);
  EXPECT_NE(token.err.find("401"), std::string::npos) << token.err;
  const test::RunResult usage = client({"fetch", url("sphere"), "--faces", "x"});
  EXPECT_EQ(usage.exit_code, 2);
  EXPECT_NE(usage.err.find("--faces"), std::string::npos) << usage.err;
}

TEST_F(EndToEndTest, FetchOverWssTrustsTheGivenCa) {
  ASSERT_NE(tls_server_, nullptr);
  const test::RunResult r =
      client({"fetch", url("sphere", tls_server_, "wss"), "--ca", cert_path(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["checksum_ok"], true);
  const test::RunResult untrusted = client({"fetch", url("sphere", tls_server_, "wss")});
  EXPECT_EQ(untrusted.exit_code, 1);
  EXPECT_NE(untrusted.err.find("TLS handshake"), std::string::npos) << untrusted.err;
}

TEST_F(EndToEndTest, LoadWith200SessionsAndDropsAllOk) {
  const test::RunResult r = client({"load", url("sphere"), "--clients", "200", "--drop", "0.3",
                                    "--json", "--seed", "11"});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sessions_ok"], 200);
  EXPECT_EQ(j["sessions_failed"], 0);
  EXPECT_EQ(j["sessions_complete"], 200);
  const uint64_t drops = j["forced_drops"];
  EXPECT_GT(drops, 20u);   // about 60 of 200
  EXPECT_LT(drops, 120u);
  EXPECT_GE(j["resumes"].get<uint64_t>(), drops / 2);
  EXPECT_GE(j["bytes"].get<uint64_t>(), 200 * sphere_->bytes.size());
  EXPECT_EQ(j["latency_ms"]["full"]["count"], 200);
  EXPECT_GT(j["cpu_seconds"].get<double>(), 0);
  EXPECT_GE(j["latency_ms"]["full"]["p99"].get<double>(), j["latency_ms"]["full"]["p50"].get<double>());
}

TEST_F(EndToEndTest, ReusedConnectionStreamsTheExactMeshEachTime) {
  ASSERT_NE(server_, nullptr);
  Result<StreamUrl> u = parse_stream_url(url("bunny"));
  ASSERT_TRUE(u);
  StreamRequest request;
  request.url = *u;
  const uint64_t reused_before = server_->metrics().streams_reused_total.load();
  for (const bool decode : {true, false}) {
    SessionOptions options;
    options.decode = decode;
    int more = 2;
    options.again = [&more] { return more-- > 0; };
    std::vector<StreamResult> results;
    std::vector<uint32_t> checksums;
    boost::asio::io_context ioc;
    start_stream_session(ioc, nullptr, request, options, nullptr,
                         [&](const StreamResult& r, const StreamReceiver* rx) {
                           results.push_back(r);
                           if (rx != nullptr && rx->has_base()) {
                             checksums.push_back(mesh_checksum(rx->lod().to_mesh()));
                           }
                         });
    ioc.run();  // returns once the client closed the WebSocket after the third stream
    ASSERT_EQ(results.size(), 3u) << "decode " << decode;
    for (size_t i = 0; i < results.size(); ++i) {
      const StreamResult& r = results[i];
      ASSERT_TRUE(r.status) << i << ": " << r.status.message();
      EXPECT_TRUE(r.complete) << i;
      EXPECT_TRUE(r.reusable) << i;
      EXPECT_EQ(r.end_reason, "complete") << i;
      EXPECT_EQ(r.bytes, bunny_->bytes.size()) << i;
      EXPECT_EQ(r.hello.finest_checksum, bunny_->checksum) << i;
      EXPECT_EQ(r.connections, i == 0 ? 1u : 0u) << i;
      EXPECT_LE(0, r.t_hello) << i;
      EXPECT_LE(r.t_hello, r.t_base) << i;
      EXPECT_LE(r.t_base, r.t_end) << i;
      if (decode) {
        EXPECT_EQ(r.vsplits, bunny_->pm.vsplits.size()) << i;
      } else {
        EXPECT_EQ(r.batches, r.hello.batches) << i;
      }
    }
    if (decode) {
      EXPECT_EQ(checksums, std::vector<uint32_t>(3, bunny_->checksum));
    }
  }
  EXPECT_EQ(server_->metrics().streams_reused_total.load() - reused_before, 4u);
  // The client closed each connection: the server holds none of them.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (server_->metrics().sessions_active.load() != 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(server_->metrics().sessions_active.load(), 0);
}

// load of a .pm file URL: HTTP downloads from the server's file route, decoded and verified,
// resumed with Range requests at the exact byte, and with --reuse-connection on kept-alive
// connections.
TEST_F(EndToEndTest, LoadDownloadsAPmFileOverHttp) {
  const uint64_t size = bunny_->bytes.size();
  nlohmann::json j = load_report({file_url("bunny"), "--clients", "40", "--drop", "0.5", "--seed", "3"});
  EXPECT_EQ(j["sessions_ok"], 40);
  EXPECT_EQ(j["sessions_complete"], 40);  // decoded, checksum verified
  const uint64_t drops = j["forced_drops"];
  EXPECT_GT(drops, 5u);  // about 20 of 40
  EXPECT_LT(drops, 35u);
  EXPECT_EQ(j["resumes"], drops);  // any byte is a place to resume a download from
  EXPECT_EQ(j["connections"], 40 + drops);
  EXPECT_EQ(j["bytes"], 40 * size);  // nothing received twice
  EXPECT_EQ(j["latency_ms"]["base"]["count"], 40);
  // Reused (kept-alive) connections, counting only; then with every download dropped once.
  expect_reused_streams(file_url("bunny"), size, /*resends_part_batches=*/false);
  // A file that is not there: every download fails, by kind.
  const test::RunResult r = client({"load", file_url("nope"), "--clients", "2", "--json"});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
}


TEST_F(EndToEndTest, LoadReusesConnectionsAndResumesOnNewOnes) {
  expect_reused_streams(url("sphere"), sphere_->bytes.size(), /*resends_part_batches=*/true);
  // The same in discard mode, whose later streams on a connection read without Beast
  // (stream_session_impl.h, raw_read): every stream still whole, counted and resumed.
  const nlohmann::json j = load_report({url("bunny"), "--clients", "3", "--streams", "30", "--reuse-connection",
                                        "--discard", "--drop", "0.5", "--seed", "7"});
  EXPECT_EQ(j["sessions_ok"], 30);
  EXPECT_EQ(j["sessions_complete"], 30);
  EXPECT_GT(j["forced_drops"].get<uint64_t>(), 5u);
  EXPECT_EQ(j["connections"], 3 + j["forced_drops"].get<uint64_t>());
  EXPECT_GE(j["bytes"].get<uint64_t>(), 30 * bunny_->bytes.size());  // a resume resends a part batch
}

TEST_F(EndToEndTest, LinkSizedFramesDecodeExactlyAndRestartAfterADrop) {
  // Decoded and verified streams, one after another on each connection.
  test::RunResult r = client({"load", url("bunny", link_server_), "--clients", "2", "--streams", "6",
                              "--reuse-connection", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sessions_ok"], 6);
  EXPECT_EQ(j["sessions_complete"], 6);
  EXPECT_EQ(j["bytes"], 6 * bunny_->bytes.size());
  // A drop inside the one large frame after the base: the stream starts over once and ends
  // with the exact mesh.
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    SessionOptions options;
    options.drop_probability = 1;
    options.seed = seed;
    const Fetched f = fetch(url("bunny", link_server_), options);
    ASSERT_TRUE(f.result.status) << "seed " << seed << ": " << f.result.status.message();
    EXPECT_TRUE(f.result.complete) << "seed " << seed;
    EXPECT_EQ(f.result.forced_drops, 1u) << "seed " << seed;
    EXPECT_EQ(f.result.connections, 2u) << "seed " << seed;
    EXPECT_EQ(mesh_checksum(f.mesh), bunny_->checksum) << "seed " << seed;
  }
}

TEST_F(EndToEndTest, LoadReportsFailuresByKind) {
  const test::RunResult r =
      client({"load", url("nope"), "--clients", "3", "--streams", "5", "--discard", "--json"});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sessions_ok"], 0);
  EXPECT_EQ(j["sessions_failed"], 5);
  EXPECT_EQ(j["errors"]["http_404"], 5);
}

}  // namespace
}  // namespace pm::net
