#include "server/net/server_args.h"

#include <gtest/gtest.h>

namespace pm {
namespace {

TEST(ServerArgsTest, ParsesEveryOption) {
  Result<ServerOptions> o = parse_server_args(
      {"--models", "m", "--listen", "127.0.0.1:9000", "--threads", "4", "--tls-cert", "c.pem",
       "--tls-key", "k.pem", "--token", "t", "--max-sessions", "50", "--max-sessions-per-ip", "5",
       "--rate-limit", "2M", "--send-buffer", "65536", "--frame-bytes", "64k", "--frame-time", "10ms", "--idle-timeout", "2.5s", "--handshake-timeout", "500ms", "--cache",
       "cache", "--spool", "off", "--log-level", "warn", "--rewrite-cache", "300M", "--web", "client/web"});
  ASSERT_TRUE(o) << o.status().message();
  EXPECT_EQ(o->models_dir, "m");
  EXPECT_EQ(o->host, "127.0.0.1");
  EXPECT_EQ(o->port, 9000);
  EXPECT_EQ(o->threads, 4u);
  EXPECT_EQ(o->tls_cert, "c.pem");
  EXPECT_EQ(o->token, "t");
  EXPECT_EQ(o->max_sessions, 50u);
  EXPECT_EQ(o->max_sessions_per_ip, 5u);
  EXPECT_EQ(o->rate_limit, 2000000u);
  EXPECT_EQ(o->send_buffer, 65536u);
  EXPECT_EQ(o->max_frame_bytes, 64000u);
  EXPECT_EQ(o->frame_time.count(), 10000);
  EXPECT_EQ(o->idle_timeout.count(), 2500);
  EXPECT_EQ(o->handshake_timeout.count(), 500);
  EXPECT_EQ(o->cache_dir, "cache");
  EXPECT_EQ(o->spool_dir, "off");
  EXPECT_EQ(o->rewrite_cache_bytes, 300000000u);
  EXPECT_EQ(o->log_level, LogLevel::kWarn);
  EXPECT_EQ(o->web_dir, "client/web");
}

TEST(ServerArgsTest, ListenForms) {
  Result<ServerOptions> o = parse_server_args({"--models", "m", "--listen", "[::1]:0"});
  ASSERT_TRUE(o);
  EXPECT_EQ(o->host, "::1");
  EXPECT_EQ(o->port, 0);
  o = parse_server_args({"--models", "m", "--listen", ":8081"});
  ASSERT_TRUE(o);
  EXPECT_EQ(o->host, "0.0.0.0");
}

TEST(ServerArgsTest, FrameTimeZeroMeansDoublingOnly) {
  Result<ServerOptions> o = parse_server_args({"--models", "m", "--frame-time", "0"});
  ASSERT_TRUE(o) << o.status().message();
  EXPECT_EQ(o->frame_time.count(), 0);
  o = parse_server_args({"--models", "m"});
  ASSERT_TRUE(o);
  EXPECT_GT(o->frame_time.count(), 0);  // on by default
}

TEST(ServerArgsTest, SendfileModes) {
  Result<ServerOptions> o = parse_server_args({"--models", "m"});
  ASSERT_TRUE(o);
  EXPECT_EQ(o->sendfile, SendfileMode::kAuto);
  for (const auto& [text, mode] : {std::pair{"on", SendfileMode::kOn}, {"off", SendfileMode::kOff},
                                   {"auto", SendfileMode::kAuto}}) {
    o = parse_server_args({"--models", "m", "--sendfile", text});
    ASSERT_TRUE(o) << text;
    EXPECT_EQ(o->sendfile, mode) << text;
  }
}

TEST(ServerArgsTest, HelpWinsOverEverything) {
  Result<ServerOptions> o = parse_server_args({"--bogus", "--help"});
  EXPECT_FALSE(o);  // the unknown option comes first
  o = parse_server_args({"--help", "--bogus"});
  ASSERT_TRUE(o);
  EXPECT_TRUE(o->help);
  EXPECT_NE(server_usage().find("--rate-limit"), std::string::npos);
}

TEST(ServerArgsTest, UsageErrorsNameTheOption) {
  const std::vector<std::vector<std::string>> bad = {
      {},
      {"--listen", "1.2.3.4:80"},
      {"--models", "m", "--listen", "nohost"},
      {"--models", "m", "--listen", "h:70000"},
      {"--models", "m", "--threads", "0"},
      {"--models", "m", "--threads"},
      {"--models", "m", "--rate-limit", "fast"},
      {"--models", "m", "--frame-bytes", "17M"},
      {"--models", "m", "--rewrite-cache", "lots"},
      {"--models", "m", "--frame-time", "2s"},
      {"--models", "m", "--frame-time", "soon"},
      {"--models", "m", "--sendfile", "yes"},
      {"--models", "m", "--idle-timeout", "-1"},
      {"--models", "m", "--handshake-timeout", "0"},
      {"--models", "m", "--log-level", "loud"},
      {"--models", "m", "--tls-cert", "c.pem"},
      {"--models", "m", "--wat", "1"},
      {"--models", "m", "--web", ""},
      {"--models", "m", "stray"},
  };
  for (const auto& args : bad) {
    Result<ServerOptions> o = parse_server_args(args);
    ASSERT_FALSE(o) << (args.empty() ? "(none)" : args.back());
    EXPECT_EQ(o.status().code(), StatusCode::kInvalidArgument);
    EXPECT_FALSE(o.status().message().empty());
  }
}

}  // namespace
}  // namespace pm
