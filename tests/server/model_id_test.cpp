#include "server/net/model_id.h"

#include <gtest/gtest.h>

#include "server/net/http_routes.h"

namespace pm {
namespace {

TEST(ModelIdTest, AcceptsThePattern) {
  for (const char* id : {"bunny", "a", "Bunny_2-lowres", "scan.v2", "a.b.c", "0"}) {
    EXPECT_TRUE(is_valid_model_id(id)) << id;
  }
  EXPECT_TRUE(is_valid_model_id(std::string(64, 'x')));
}

TEST(ModelIdTest, RefusesTraversalAndOddCharacters) {
  for (const char* id : {"", ".", "..", "../etc", "a/b", "/etc/passwd", "a\\b", "..\\x", ".hidden",
                         "trailing.", "a..b", "a b", "a%2Fb", "caf\xc3\xa9", "a:b", "a?b", "~x"}) {
    EXPECT_FALSE(is_valid_model_id(id)) << id;
  }
  EXPECT_FALSE(is_valid_model_id(std::string("a\0b", 3)));
  EXPECT_FALSE(is_valid_model_id(std::string(65, 'x')));
}

TEST(ModelIdTest, PercentDecodes) {
  EXPECT_EQ(percent_decode("a%2Fb"), "a/b");
  EXPECT_EQ(percent_decode("%2e%2E"), "..");
  EXPECT_EQ(percent_decode("a+b"), "a+b");
  EXPECT_FALSE(percent_decode("%"));
  EXPECT_FALSE(percent_decode("%4"));
  EXPECT_FALSE(percent_decode("%zz"));
  EXPECT_FALSE(percent_decode("a%00b"));  // NUL
}

TEST(ModelIdTest, IdFromPathDecodesThenValidates) {
  EXPECT_EQ(model_id_from_path("/v1/stream/bunny", "/v1/stream/"), "bunny");
  EXPECT_EQ(model_id_from_path("/v1/stream/bun%6Ey", "/v1/stream/"), "bunny");
  for (const char* p : {"/v1/stream/", "/v1/stream/..", "/v1/stream/%2e%2e", "/v1/stream/..%2Fetc",
                        "/v1/stream/a%2Fb", "/v1/stream/a/b", "/v1/stream//etc/passwd",
                        "/v1/stream/%2Fetc%2Fpasswd", "/v1/stream/a%00", "/v1/stream/a%5Cb",
                        "/v1/stream/..\\..\\x", "/v1/other/bunny"}) {
    EXPECT_FALSE(model_id_from_path(p, "/v1/stream/")) << p;
  }
}

TEST(ModelIdTest, RoutesMatch) {
  using http::verb;
  EXPECT_EQ(match_route(verb::get, "/healthz").kind, RouteKind::kHealth);
  EXPECT_EQ(match_route(verb::get, "/metrics").kind, RouteKind::kMetrics);
  EXPECT_EQ(match_route(verb::get, "/v1/models").kind, RouteKind::kModelList);
  Route r = match_route(verb::get, "/v1/models/bunny");
  EXPECT_EQ(r.kind, RouteKind::kModelDetail);
  EXPECT_EQ(r.id, "bunny");
  r = match_route(verb::head, "/v1/models/scan.v2.pm");
  EXPECT_EQ(r.kind, RouteKind::kModelFile);
  EXPECT_EQ(r.id, "scan.v2");
  r = match_route(verb::get, "/v1/stream/bunny");
  EXPECT_EQ(r.kind, RouteKind::kStream);
  EXPECT_EQ(match_route(verb::post, "/v1/models").kind, RouteKind::kMethodNotAllowed);
  // The viewer's routes (--web): the path below /web/ as sent, for a table lookup only.
  EXPECT_EQ(match_route(verb::get, "/").kind, RouteKind::kRoot);
  r = match_route(verb::get, "/web/src/../x.js");
  EXPECT_EQ(r.kind, RouteKind::kWebFile);
  EXPECT_EQ(r.id, "src/../x.js");
  for (const char* p : {"/v1/models/..", "/v1/models/%2e%2e.pm", "/v1/models/..%2F..%2Fx.pm",
                        "/v1/models/a/b.pm", "/v1/stream/%2e%2e", "/healthz/x"}) {
    EXPECT_EQ(match_route(verb::get, p).kind, RouteKind::kNotFound) << p;
  }
}

TEST(ModelIdTest, SplitsTargets) {
  const RequestTarget t = split_target("/v1/stream/x?max_faces=3&rate=1");
  EXPECT_EQ(t.path, "/v1/stream/x");
  EXPECT_EQ(t.query, "max_faces=3&rate=1");
  EXPECT_EQ(split_target("/healthz").query, "");
}

TEST(AuthTest, ConstantTimeEqual) {
  EXPECT_TRUE(constant_time_equal("secret", "secret"));
  EXPECT_FALSE(constant_time_equal("secret", "secreT"));
  EXPECT_FALSE(constant_time_equal("secret", "secret2"));
  EXPECT_FALSE(constant_time_equal("", "x"));
  EXPECT_TRUE(constant_time_equal("", ""));
}

TEST(AuthTest, BearerHeaderOrQueryToken) {
  HttpRequest req;
  EXPECT_TRUE(is_authorized(req, "", ""));  // no token configured
  EXPECT_FALSE(is_authorized(req, "", "s3"));
  EXPECT_TRUE(is_authorized(req, "a=1&token=s3", "s3"));
  EXPECT_TRUE(is_authorized(req, "token=s%33", "s3"));
  EXPECT_FALSE(is_authorized(req, "token=s4", "s3"));
  req.set(http::field::authorization, "Bearer s3");
  EXPECT_TRUE(is_authorized(req, "", "s3"));
  req.set(http::field::authorization, "Bearer s4");
  EXPECT_FALSE(is_authorized(req, "", "s3"));
  req.set(http::field::authorization, "Basic s3");
  EXPECT_FALSE(is_authorized(req, "", "s3"));
}

}  // namespace
}  // namespace pm
