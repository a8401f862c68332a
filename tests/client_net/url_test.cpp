#include "client/net/url.h"

#include <gtest/gtest.h>

namespace pm::net {
namespace {

TEST(UrlTest, ParsesWsUrlWithPortAndQuery) {
  Result<StreamUrl> u = parse_stream_url("ws://127.0.0.1:8080/v1/stream/bunny?max_faces=10");
  ASSERT_TRUE(u) << u.status().message();
  EXPECT_FALSE(u->tls);
  EXPECT_EQ(u->host, "127.0.0.1");
  EXPECT_EQ(u->port, 8080);
  EXPECT_EQ(u->path, "/v1/stream/bunny");
  EXPECT_EQ(u->query, "max_faces=10");
  EXPECT_EQ(u->model, "bunny");
  EXPECT_EQ(u->host_header, "127.0.0.1:8080");
}

TEST(UrlTest, DefaultPortsAndSchemeAliases) {
  Result<StreamUrl> wss = parse_stream_url("wss://example.com/v1/stream/a.b");
  ASSERT_TRUE(wss);
  EXPECT_TRUE(wss->tls);
  EXPECT_EQ(wss->port, 443);
  EXPECT_EQ(wss->model, "a.b");
  Result<StreamUrl> http = parse_stream_url("HTTP://example.com/v1/stream/x");
  ASSERT_TRUE(http);
  EXPECT_FALSE(http->tls);
  EXPECT_EQ(http->port, 80);
  Result<StreamUrl> https = parse_stream_url("https://h:9/v1/stream/x");
  ASSERT_TRUE(https);
  EXPECT_TRUE(https->tls);
  EXPECT_EQ(https->port, 9);
}

TEST(UrlTest, ParsesIpv6Literal) {
  Result<StreamUrl> u = parse_stream_url("ws://[::1]:8080/v1/stream/m");
  ASSERT_TRUE(u) << u.status().message();
  EXPECT_EQ(u->host, "::1");
  EXPECT_EQ(u->host_header, "[::1]:8080");
}

TEST(UrlTest, RejectsBadUrlsNamingThePart) {
  const std::pair<const char*, const char*> cases[] = {
      {"127.0.0.1:8080/v1/stream/x", "no scheme"},
      {"ftp://h/v1/stream/x", "unknown scheme 'ftp'"},
      {"ws:///v1/stream/x", "no host"},
      {"ws://h:0/v1/stream/x", "port"},
      {"ws://h:65536/v1/stream/x", "port"},
      {"ws://h:80x/v1/stream/x", "port"},
      {"ws://h:/v1/stream/x", "empty port"},
      {"ws://user@h/v1/stream/x", "user info"},
      {"ws://h/v1/stream/x#frag", "fragment"},
      {"ws://h", "no model id"},
      {"ws://h/v1/stream/", "no model id"},
      {"ws://h/v1/stream/..x", "not a model id"},
      {"ws://h/v1/stream/a%2Fb", "not a model id"},
      {"ws://h/v1/stream/a b", "percent-encoded"},
      {"ws://[::1/v1/stream/x", "unclosed"},
      {"ws://h$t/v1/stream/x", "bad character"},
  };
  for (const auto& [url, what] : cases) {
    Result<StreamUrl> u = parse_stream_url(url);
    ASSERT_FALSE(u) << url;
    EXPECT_EQ(u.status().code(), StatusCode::kInvalidArgument) << url;
    EXPECT_NE(u.status().message().find(what), std::string::npos) << url << ": " << u.status().message();
    EXPECT_NE(u.status().message().find(url), std::string::npos) << "names the URL: " << url;
  }
}

TEST(UrlTest, ModelIdRules) {
  EXPECT_TRUE(is_valid_model_id("bunny"));
  EXPECT_TRUE(is_valid_model_id("a-b_C.9"));
  EXPECT_TRUE(is_valid_model_id(std::string(64, 'x')));
  EXPECT_FALSE(is_valid_model_id(std::string(65, 'x')));
  EXPECT_FALSE(is_valid_model_id(""));
  EXPECT_FALSE(is_valid_model_id(".a"));
  EXPECT_FALSE(is_valid_model_id("a."));
  EXPECT_FALSE(is_valid_model_id("a..b"));
  EXPECT_FALSE(is_valid_model_id("a/b"));
}

TEST(UrlTest, RequestTargetJoinsQueries) {
  StreamUrl u = *parse_stream_url("ws://h/v1/stream/x");
  EXPECT_EQ(request_target(u, ""), "/v1/stream/x");
  EXPECT_EQ(request_target(u, "rate=5"), "/v1/stream/x?rate=5");
  u = *parse_stream_url("ws://h/v1/stream/x?token=t");
  EXPECT_EQ(request_target(u, ""), "/v1/stream/x?token=t");
  EXPECT_EQ(request_target(u, "from_batch=2"), "/v1/stream/x?token=t&from_batch=2");
}

TEST(UrlTest, RedirectLocationsResolveAgainstTheRedirectedUrl) {
  const StreamUrl base = *parse_stream_url("http://h:8080/v1/models/bunny.pm?format=1.5");
  const std::pair<const char*, const char*> cases[] = {
      // Location -> host_header + path + ?query of the URL to follow
      {"https://cdn.example/m/bunny.pm", "https cdn.example:443 /m/bunny.pm"},
      {"//cdn.example:81/m/x.pm?sig=a%2Fb", "http cdn.example:81 /m/x.pm?sig=a%2Fb"},
      {"/files/bunny.pm", "http h:8080 /files/bunny.pm"},
      {"other.pm", "http h:8080 /v1/models/other.pm"},
      {"../v2/bunny.pm#frag", "http h:8080 /v1/v2/bunny.pm"},
      {"./../../../../x.pm", "http h:8080 /x.pm"},
      {"?sig=1", "http h:8080 /v1/models/bunny.pm?sig=1"},
      {"/blob/0a1b2c%2B", "http h:8080 /blob/0a1b2c%2B"},  // any file name, not a model id
      {"/dir/.", "http h:8080 /dir/"},
  };
  for (const auto& [location, expected] : cases) {
    Result<StreamUrl> u = resolve_redirect(base, location);
    ASSERT_TRUE(u) << location << ": " << u.status().message();
    const std::string got = std::string(u->tls ? "https " : "http ") + u->host_header + " " + u->path +
                            (u->query.empty() ? "" : "?" + u->query);
    EXPECT_EQ(got, expected) << location;
  }
  const StreamUrl tls = *parse_stream_url("https://h/a/b.pm");
  EXPECT_EQ(resolve_redirect(tls, "//other/c.pm")->host_header, "other:443");
  EXPECT_TRUE(resolve_redirect(tls, "/c.pm")->tls);
  for (const char* bad : {"", "#only", "ftp://h/x.pm", "http://user@h/x.pm", "http://h:0/x.pm", "/a b"}) {
    EXPECT_FALSE(resolve_redirect(base, bad)) << bad;
  }
}

}  // namespace
}  // namespace pm::net
