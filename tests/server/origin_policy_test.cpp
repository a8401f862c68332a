// --allow-origin: parsing, matching and the CORS headers, then a real browser's view of it over
// loopback (a preflight, reads from allowed and other pages, WebSocket upgrades with Origin).
#include "server/net/origin_policy.h"

#include <gtest/gtest.h>

#include <map>

#include "server/net/server_args.h"
#include "server_fixture.h"

namespace pm {
namespace {

namespace bhttp = boost::beast::http;

std::map<bhttp::field, std::string> as_map(
    const std::vector<std::pair<bhttp::field, std::string>>& headers) {
  std::map<bhttp::field, std::string> m;
  for (const auto& [f, v] : headers) EXPECT_TRUE(m.emplace(f, v).second) << "twice: " << v;
  return m;
}

TEST(OriginPolicyTest, ParsesListsAndWords) {
  OriginPolicy p;
  EXPECT_EQ(p.mode, OriginPolicy::Mode::kAny);  // the default
  ASSERT_TRUE(parse_origin_policy("https://Viewer.Example.com/, http://localhost:5173", &p).is_ok());
  EXPECT_EQ(p.mode, OriginPolicy::Mode::kList);
  EXPECT_EQ(p.origins, (std::vector<std::string>{"https://viewer.example.com", "http://localhost:5173"}));
  // A second --allow-origin adds to the list; a word cannot join it.
  ASSERT_TRUE(parse_origin_policy("http://[::1]:8000", &p).is_ok());
  EXPECT_EQ(p.origins.size(), 3u);
  EXPECT_FALSE(parse_origin_policy("*", &p).is_ok());

  OriginPolicy none;
  ASSERT_TRUE(parse_origin_policy("none", &none).is_ok());
  EXPECT_EQ(none.mode, OriginPolicy::Mode::kNone);
  EXPECT_FALSE(parse_origin_policy("https://a.example", &none).is_ok());
  OriginPolicy file_pages;
  ASSERT_TRUE(parse_origin_policy("null", &file_pages).is_ok());
  EXPECT_TRUE(origin_allowed(file_pages, "null"));

  for (const char* bad : {"", "viewer.example.com", "https://", "https://a.example/viewer",
                          "https://a.example:", "https://a.example:123456", "1http://a",
                          "https://a b", "https://a.example,", "https://[::1", "https://a?x"}) {
    OriginPolicy q;
    const Status st = parse_origin_policy(bad, &q);
    EXPECT_FALSE(st.is_ok()) << bad;
    EXPECT_NE(st.message().find("--allow-origin"), std::string::npos) << st.message();
  }
}

TEST(OriginPolicyTest, MatchesOriginsIgnoringCase) {
  OriginPolicy p;
  ASSERT_TRUE(parse_origin_policy("https://viewer.example.com", &p).is_ok());
  EXPECT_TRUE(origin_allowed(p, "https://viewer.example.com"));
  EXPECT_TRUE(origin_allowed(p, "HTTPS://VIEWER.example.com"));
  EXPECT_FALSE(origin_allowed(p, "http://viewer.example.com"));       // another scheme
  EXPECT_FALSE(origin_allowed(p, "https://viewer.example.com:8443"));  // another port
  EXPECT_FALSE(origin_allowed(p, "https://viewer.example.com.evil"));
  EXPECT_FALSE(origin_allowed(p, "null"));
  EXPECT_TRUE(origin_allowed(OriginPolicy{}, "https://anything.example"));
  OriginPolicy none;
  ASSERT_TRUE(parse_origin_policy("none", &none).is_ok());
  EXPECT_FALSE(origin_allowed(none, "https://viewer.example.com"));
}

TEST(OriginPolicyTest, HeadersByMode) {
  // Any: the same answer whatever the origin, so no Vary.
  auto any = as_map(cors_headers(OriginPolicy{}, "", false));
  EXPECT_EQ(any[bhttp::field::access_control_allow_origin], "*");
  EXPECT_EQ(any.count(bhttp::field::vary), 0u);
  EXPECT_NE(any[bhttp::field::access_control_expose_headers].find("Content-Range"), std::string::npos);
  EXPECT_EQ(any.count(bhttp::field::access_control_allow_headers), 0u);
  auto pre = as_map(cors_headers(OriginPolicy{}, "https://a.example", true));
  EXPECT_NE(pre[bhttp::field::access_control_allow_headers].find("Authorization"), std::string::npos);
  EXPECT_NE(pre[bhttp::field::access_control_allow_headers].find("Range"), std::string::npos);
  EXPECT_EQ(pre[bhttp::field::access_control_allow_methods], "GET, HEAD");

  // A list: the origin echoed when allowed, and Vary: Origin on every answer.
  OriginPolicy list;
  ASSERT_TRUE(parse_origin_policy("https://a.example", &list).is_ok());
  auto allowed = as_map(cors_headers(list, "https://a.example", false));
  EXPECT_EQ(allowed[bhttp::field::access_control_allow_origin], "https://a.example");
  EXPECT_EQ(allowed[bhttp::field::vary], "Origin");
  auto other = as_map(cors_headers(list, "https://b.example", true));
  EXPECT_EQ(other.count(bhttp::field::access_control_allow_origin), 0u);
  EXPECT_EQ(other.count(bhttp::field::access_control_allow_headers), 0u);
  EXPECT_EQ(other[bhttp::field::vary], "Origin");
  EXPECT_EQ(as_map(cors_headers(list, "", false)).count(bhttp::field::access_control_allow_origin), 0u);

  OriginPolicy none;
  ASSERT_TRUE(parse_origin_policy("none", &none).is_ok());
  EXPECT_TRUE(cors_headers(none, "https://a.example", true).empty());
}

TEST(OriginPolicyTest, ServerArgsTakeTheOption) {
  Result<ServerOptions> o = parse_server_args(
      {"--models", "m", "--allow-origin", "https://a.example", "--allow-origin", "http://localhost:5173"});
  ASSERT_TRUE(o) << o.status().message();
  EXPECT_EQ(o->allowed_origins.origins.size(), 2u);
  o = parse_server_args({"--models", "m", "--allow-origin", "a.example"});
  ASSERT_FALSE(o);
  EXPECT_NE(o.status().message().find("got 'a.example'"), std::string::npos) << o.status().message();
  o = parse_server_args({"--models", "m"});
  ASSERT_TRUE(o);
  EXPECT_EQ(o->allowed_origins.mode, OriginPolicy::Mode::kAny);
}

// Over loopback, with the server in process.
class OriginServerTest : public test::SuiteServerTest {
 protected:
  static bhttp::response<bhttp::string_body> request(
      const std::string& target, const std::string& origin, bhttp::verb method = bhttp::verb::get,
      std::vector<std::pair<bhttp::field, std::string>> headers = {}) {
    if (!origin.empty()) headers.emplace_back(bhttp::field::origin, origin);
    return test::http_request(port(), target, headers, method);
  }
  static int upgrade(const std::string& origin, std::string* body = nullptr) {
    test::WsClient c(port());
    c.set_origin(origin);
    std::string ignored;
    return c.handshake("/v1/stream/cube", {}, body ? body : &ignored);
  }
};

// The default (any page): what a viewer on another origin needs to read the file by ranges.
class AnyOriginTest : public OriginServerTest {};

TEST_F(AnyOriginTest, APageOnAnyOriginMayReadAndStream) {
  auto r = request("/v1/models/cube.pm", "http://localhost:5173", bhttp::verb::get,
                   {{bhttp::field::range, "bytes=0-99"}});
  ASSERT_EQ(r.result_int(), 206);
  EXPECT_EQ(r[bhttp::field::access_control_allow_origin], "*");
  EXPECT_NE(r[bhttp::field::access_control_expose_headers].find("Content-Range"), std::string::npos);
  EXPECT_NE(r[bhttp::field::access_control_expose_headers].find("ETag"), std::string::npos);
  // Refusals too, so that the page can read why.
  r = request("/v1/models/nope", "http://localhost:5173");
  EXPECT_EQ(r.result_int(), 404);
  EXPECT_EQ(r[bhttp::field::access_control_allow_origin], "*");

  // The preflight of a ranged, conditional read with a token: no token needed for it.
  r = request("/v1/models/cube.pm", "http://localhost:5173", bhttp::verb::options,
              {{bhttp::field::access_control_request_method, "GET"},
               {bhttp::field::access_control_request_headers, "authorization, if-none-match, range"}});
  EXPECT_EQ(r.result_int(), 204);
  EXPECT_EQ(r.body(), "");
  EXPECT_EQ(r[bhttp::field::allow], "GET, HEAD, OPTIONS");
  EXPECT_EQ(r[bhttp::field::access_control_allow_origin], "*");
  EXPECT_NE(r[bhttp::field::access_control_allow_headers].find("If-None-Match"), std::string::npos);
  // Other methods are still refused, now naming OPTIONS among the allowed ones.
  r = request("/v1/models", "", bhttp::verb::post);
  EXPECT_EQ(r.result_int(), 405);
  EXPECT_EQ(r[bhttp::field::allow], "GET, HEAD, OPTIONS");

  EXPECT_EQ(upgrade("https://anywhere.example"), 101);
  EXPECT_EQ(upgrade(""), 101);
}

// A list: only its pages; programs (no Origin) as before.
class ListedOriginTest : public OriginServerTest {
 protected:
  static void SetUpTestSuite() {
    ServerOptions o = test::test_options(test::ServerModels::get().dir());
    ASSERT_TRUE(parse_origin_policy("https://viewer.example.com", &o.allowed_origins).is_ok());
    start(o);
  }
};

TEST_F(ListedOriginTest, OnlyTheListedPagesMayReadOrStream) {
  auto r = request("/v1/models", "https://viewer.example.com");
  ASSERT_EQ(r.result_int(), 200);
  EXPECT_EQ(r[bhttp::field::access_control_allow_origin], "https://viewer.example.com");
  EXPECT_EQ(r[bhttp::field::vary], "Origin");
  // Another page's read is answered (the request was made) but without the header that would
  // let its script see the answer.
  r = request("/v1/models", "https://evil.example");
  ASSERT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.count(bhttp::field::access_control_allow_origin), 0u);
  EXPECT_EQ(r[bhttp::field::vary], "Origin");
  r = request("/v1/models/cube.pm", "https://evil.example", bhttp::verb::options);
  EXPECT_EQ(r.result_int(), 403);
  EXPECT_NE(r.body().find("https://evil.example is not allowed"), std::string::npos) << r.body();
  r = request("/v1/models/cube.pm", "");
  EXPECT_EQ(r.result_int(), 200);  // not a browser

  const uint64_t refused = server_->metrics().error_count(ErrorKind::kForbiddenOrigin);
  EXPECT_EQ(upgrade("https://viewer.example.com"), 101);
  std::string body;
  EXPECT_EQ(upgrade("https://evil.example", &body), 403);
  EXPECT_NE(body.find("origin https://evil.example is not allowed"), std::string::npos) << body;
  EXPECT_EQ(upgrade(""), 101);
  EXPECT_EQ(server_->metrics().error_count(ErrorKind::kForbiddenOrigin), refused + 1);
  EXPECT_NE(request("/metrics", "").body().find("pmstream_errors_total{kind=\"forbidden_origin\"} "), std::string::npos);
}

// A malformed request on a kept-alive connection is answered for itself: not with the CORS
// headers or the HTTP version of the listed page's request before it.
TEST_F(ListedOriginTest, AMalformedRequestAfterAPagesRequestGetsNoneOfItsHeaders) {
  namespace net = boost::asio;
  net::io_context io;
  net::ip::tcp::socket socket(io);
  socket.connect({net::ip::make_address("127.0.0.1"), port()});
  net::write(socket, net::buffer(std::string(
      "GET /healthz HTTP/1.0\r\nHost: x\r\nConnection: keep-alive\r\n"
      "Origin: https://viewer.example.com\r\n\r\n")));
  boost::beast::flat_buffer buffer;
  bhttp::response<bhttp::string_body> r;
  bhttp::read(socket, buffer, r);
  ASSERT_EQ(r.result_int(), 200);
  ASSERT_EQ(r.version(), 10);
  ASSERT_EQ(r[bhttp::field::access_control_allow_origin], "https://viewer.example.com");

  net::write(socket, net::buffer(std::string("NOT HTTP AT ALL\r\n\r\n")));
  bhttp::response<bhttp::string_body> bad;
  bhttp::read(socket, buffer, bad);
  EXPECT_EQ(bad.result_int(), 400);
  EXPECT_NE(bad.body().find("malformed HTTP request"), std::string::npos) << bad.body();
  EXPECT_EQ(bad.version(), 11);
  EXPECT_EQ(bad.count(bhttp::field::access_control_allow_origin), 0u);
}

}  // namespace
}  // namespace pm
