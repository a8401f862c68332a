// The plain HTTP routes over real loopback sockets.
#include "server/net/http_routes.h"

#include <gtest/gtest.h>

#include "server_fixture.h"

namespace pm {
namespace {

using test::json;
using test::ServerModels;
namespace bhttp = boost::beast::http;

class HttpTest : public test::SuiteServerTest {
 protected:
  static bhttp::response<bhttp::string_body> get(
      const std::string& target,
      const std::vector<std::pair<bhttp::field, std::string>>& headers = {},
      bhttp::verb method = bhttp::verb::get) {
    return test::http_request(server_->port(), target, headers, method);
  }
  static std::string file_text(const std::string& id) {
    const std::vector<uint8_t>& b = ServerModels::get()[id].bytes;
    return std::string(b.begin(), b.end());
  }
};

TEST_F(HttpTest, HealthAndMetrics) {
  auto r = get("/healthz");
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body(), "ok\n");
  test::stream(server_->port(), "/v1/stream/cube");
  r = get("/metrics");
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_NE(r[bhttp::field::content_type].find("text/plain"), std::string::npos);
  EXPECT_NE(r.body().find("pmstream_sessions_total "), std::string::npos);
  EXPECT_NE(r.body().find("pmstream_bytes_sent_total "), std::string::npos);
  EXPECT_NE(r.body().find("pmstream_base_latency_seconds_bucket"), std::string::npos);
  EXPECT_EQ(r.body().find("pmstream_bytes_sent_total 0\n"), std::string::npos);
  EXPECT_NE(r.body().find("pmstream_models{state=\"ready\"} " +
                          std::to_string(ServerModels::get().size()) + "\n"),
            std::string::npos)
      << r.body();
  EXPECT_NE(r.body().find("pmstream_models{state=\"loading\"} 0\n"), std::string::npos);
}

TEST_F(HttpTest, ModelListAndDetail) {
  auto r = get("/v1/models");
  ASSERT_EQ(r.result_int(), 200);
  EXPECT_EQ(r[bhttp::field::content_type], "application/json");
  const json list = json::parse(r.body());
  ASSERT_EQ(list["models"].size(), 3u);
  for (const json& m : list["models"]) {
    const test::TestModel& t = ServerModels::get()[m["id"].get<std::string>()];
    EXPECT_EQ(m["state"], "ready");
    EXPECT_EQ(m["bytes"], t.bytes.size());
    EXPECT_EQ(m["batches"], t.header.batch_count);
    EXPECT_EQ(m["full_faces"], t.header.full_faces);
    EXPECT_EQ(m["base_faces"], t.header.base_faces);
    EXPECT_GE(m["error_range"]["base"].get<double>(), m["error_range"]["finest"].get<double>());
  }
  r = get("/v1/models/cube");
  ASSERT_EQ(r.result_int(), 200);
  const json d = json::parse(r.body());
  const test::TestModel& cube = ServerModels::get()["cube"];
  const json& table = d["rate_distortion"];
  ASSERT_EQ(table.size(), cube.header.batch_count + 1);
  EXPECT_EQ(table[0]["faces"], cube.header.base_faces);
  EXPECT_EQ(table[0]["bytes"], cube.batch_offset(0));
  for (uint32_t k = 1; k <= cube.header.batch_count; ++k) {
    EXPECT_EQ(table[k]["batches"], k);
    EXPECT_EQ(table[k]["bytes"], cube.batch_offset(k));  // bytes so far, through batch k - 1
    EXPECT_GT(table[k]["faces"].get<uint32_t>(), table[k - 1]["faces"].get<uint32_t>());
    EXPECT_LE(table[k]["error"].get<double>(), table[k - 1]["error"].get<double>());
  }
  EXPECT_EQ(table.back()["faces"], cube.header.full_faces);
  EXPECT_EQ(table.back()["vertices"], cube.header.full_vertices);
}

TEST_F(HttpTest, PmFileWithRangeAndEtag) {
  const std::string file = file_text("bunny");
  auto r = get("/v1/models/bunny.pm");
  ASSERT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body(), file);
  EXPECT_EQ(r[bhttp::field::accept_ranges], "bytes");
  EXPECT_EQ(r[bhttp::field::cache_control], "public, max-age=60");  // no token: a CDN may keep it
  const std::string etag(r[bhttp::field::etag]);
  ASSERT_FALSE(etag.empty());

  r = get("/v1/models/bunny.pm", {{bhttp::field::if_none_match, etag}});
  EXPECT_EQ(r.result_int(), 304);
  EXPECT_TRUE(r.body().empty());
  r = get("/v1/models/bunny.pm", {{bhttp::field::if_none_match, "\"other\""}});
  EXPECT_EQ(r.result_int(), 200);

  r = get("/v1/models/bunny.pm", {{bhttp::field::range, "bytes=0-99"}});
  ASSERT_EQ(r.result_int(), 206);
  EXPECT_EQ(r.body(), file.substr(0, 100));
  EXPECT_EQ(r[bhttp::field::content_range], "bytes 0-99/" + std::to_string(file.size()));
  r = get("/v1/models/bunny.pm", {{bhttp::field::range, "bytes=100-"}});
  ASSERT_EQ(r.result_int(), 206);
  EXPECT_EQ(r.body(), file.substr(100));
  r = get("/v1/models/bunny.pm", {{bhttp::field::range, "bytes=-12"}});
  ASSERT_EQ(r.result_int(), 206);
  EXPECT_EQ(r.body(), file.substr(file.size() - 12));
  r = get("/v1/models/bunny.pm", {{bhttp::field::range, "bytes=" + std::to_string(file.size()) + "-"}});
  EXPECT_EQ(r.result_int(), 416);
  EXPECT_EQ(r[bhttp::field::content_range], "bytes */" + std::to_string(file.size()));
  // If-Range with a stale ETag: the whole file.
  r = get("/v1/models/bunny.pm", {{bhttp::field::range, "bytes=0-9"}, {bhttp::field::if_range, "\"old\""}});
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body().size(), file.size());

  r = get("/v1/models/bunny.pm", {}, bhttp::verb::head);
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r[bhttp::field::content_length], std::to_string(file.size()));
  EXPECT_EQ(r[bhttp::field::etag], etag);
}

TEST_F(HttpTest, NotFoundAndBadRequests) {
  for (const char* target : {"/", "/nope", "/v1/models/nope", "/v1/models/nope.pm",
                             "/v1/models/..%2F..%2Fetc%2Fpasswd", "/v1/models/%2e%2e.pm",
                             "/v1/models/.pmcache", "/v1/models/..", "/etc/passwd",
                             "/v1/models/bunny.pm/..", "/v1/models/bunny%00.pm",
                             "/v1/models/..\\bunny.pm"}) {
    EXPECT_EQ(get(target).result_int(), 404) << target;
  }
  EXPECT_EQ(get("/v1/models", {}, bhttp::verb::post).result_int(), 405);
  EXPECT_EQ(get("/v1/stream/cube").result_int(), 426);  // not an upgrade
  // A header over the cap is refused, and the server carries on.
  EXPECT_EQ(get("/healthz", {{bhttp::field::user_agent, std::string(20000, 'a')}}).result_int(), 431);
  EXPECT_EQ(get("/healthz").result_int(), 200);
}

TEST_F(HttpTest, KeepAliveServesSeveralRequests) {
  test::net::io_context ioc;
  test::tcp::socket s(ioc);
  s.connect({test::net::ip::make_address("127.0.0.1"), server_->port()});
  test::set_socket_timeout(s, 10);
  test::beast::flat_buffer buf;
  for (const char* target : {"/healthz", "/v1/models/cube", "/v1/models/cube.pm"}) {
    bhttp::request<bhttp::empty_body> req(bhttp::verb::get, target, 11);
    req.set(bhttp::field::host, "x");
    bhttp::write(s, req);
    bhttp::response<bhttp::string_body> res;
    bhttp::read(s, buf, res);
    EXPECT_EQ(res.result_int(), 200) << target;
  }
}

TEST(HttpTokenTest, TokenGuardsTheApiButNotHealth) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.token = "tok";
  std::unique_ptr<Server> server = test::start_server(o);
  ASSERT_TRUE(server);
  EXPECT_EQ(test::http_request(server->port(), "/healthz").result_int(), 200);
  EXPECT_EQ(test::http_request(server->port(), "/v1/models").result_int(), 401);
  EXPECT_EQ(test::http_request(server->port(), "/v1/models/cube.pm").result_int(), 401);
  EXPECT_EQ(test::http_request(server->port(), "/v1/models",
                               {{bhttp::field::authorization, "Bearer tok"}}).result_int(),
            200);
  const auto file = test::http_request(server->port(), "/v1/models/cube.pm?token=tok");
  EXPECT_EQ(file.result_int(), 200);
  // A shared cache must not hand a protected file to requests without the token.
  EXPECT_EQ(file[bhttp::field::cache_control], "private, max-age=60");
}

TEST(HttpBuildTest, MeshFilesAreBuiltOnFirstUse) {
  test::TempDir dir("build-on-use");
  std::filesystem::copy_file(test::sample_path(), dir.path() / "lowres.ply");
  std::unique_ptr<Server> server = test::start_server(test::test_options(dir.str()));
  ASSERT_TRUE(server);
  json list = json::parse(test::http_request(server->port(), "/v1/models").body());
  ASSERT_EQ(list["models"].size(), 1u);
  EXPECT_EQ(list["models"][0]["state"], "not_built");
  // The stream waits for the build, then streams the built file.
  const test::StreamResult r = test::stream(server->port(), "/v1/stream/lowres");
  ASSERT_EQ(r.status, 101);
  EXPECT_EQ(r.end["reason"], "complete");
  EXPECT_EQ(test::check_stream(r.bytes, true), "");
  Result<std::vector<uint8_t>> cached = read_file((dir.path() / ".pmcache" / "lowres.pm").string());
  ASSERT_TRUE(cached);
  EXPECT_EQ(r.bytes, *cached);
  list = json::parse(test::http_request(server->port(), "/v1/models").body());
  EXPECT_EQ(list["models"][0]["state"], "ready");
  EXPECT_EQ(list["models"][0]["full_faces"], 3674);
}

// A port already in use fails Server::create with a message naming it; the half-built server
// is then destroyed without ever having listened, which must not crash.
TEST_F(HttpTest, PortInUseIsAStartupErrorNotACrash) {
  ServerOptions o = test::test_options(ServerModels::get().dir());
  o.port = server_->port();
  Result<std::unique_ptr<Server>> second = Server::create(o);
  ASSERT_FALSE(second);
  EXPECT_NE(second.status().message().find(std::to_string(o.port)), std::string::npos)
      << second.status().message();
  EXPECT_EQ(get("/healthz").result_int(), 200) << "the first server keeps serving";
}

}  // namespace
}  // namespace pm
