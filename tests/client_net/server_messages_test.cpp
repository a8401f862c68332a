#include "client/net/server_messages.h"

#include <gtest/gtest.h>

namespace pm::net {
namespace {

TEST(ServerMessagesTest, ParsesHello) {
  Result<ServerMessage> m = parse_server_message(
      R"({"type":"hello","model":"bunny","version":"1.0","bytes":82539,"batches":12,)"
      R"("from_batch":3,"finest_checksum":"1a2b3c4d","rate":500,"extra":[1]})");
  ASSERT_TRUE(m) << m.status().message();
  const ServerHello& h = std::get<ServerHello>(*m);
  EXPECT_EQ(h.model, "bunny");
  EXPECT_EQ(h.version, "1.0");
  EXPECT_EQ(h.bytes, 82539u);
  EXPECT_EQ(h.batches, 12u);
  EXPECT_EQ(h.from_batch, 3u);
  EXPECT_EQ(h.finest_checksum, 0x1a2b3c4du);
  EXPECT_EQ(h.rate, 500u);
}

TEST(ServerMessagesTest, ParsesEnd) {
  Result<ServerMessage> m = parse_server_message(
      R"({"type":"end","reason":"limit","bytes_sent":100,"batches_sent":2,"next_batch":2})");
  ASSERT_TRUE(m) << m.status().message();
  const ServerEnd& e = std::get<ServerEnd>(*m);
  EXPECT_EQ(e.reason, "limit");
  EXPECT_EQ(e.bytes_sent, 100u);
  EXPECT_EQ(e.next_batch, 2u);
}

TEST(ServerMessagesTest, RejectsMalformedMessagesNamingTheProblem) {
  const std::pair<const char*, const char*> cases[] = {
      {"not json", "not a JSON object"},
      {"[1,2]", "not a JSON object"},
      {R"({"model":"x"})", "no string \"type\""},
      {R"({"type":5})", "no string \"type\""},
      {R"({"type":"hi"})", "unknown message type 'hi'"},
      {R"({"type":"hello","bytes":-1})", "'bytes'"},
      {R"({"type":"hello","batches":"3"})", "'batches'"},
      {R"({"type":"hello","batches":5000000000})", "out of range"},
      {R"({"type":"hello","finest_checksum":"xyz"})", "8 hex digits"},
      {R"({"type":"hello","finest_checksum":"1a2b3c4d5"})", "8 hex digits"},
      {R"({"type":"end","reason":1})", "'reason'"},
  };
  for (const auto& [text, what] : cases) {
    Result<ServerMessage> m = parse_server_message(text);
    ASSERT_FALSE(m) << text;
    EXPECT_EQ(m.status().code(), StatusCode::kParseError);
    EXPECT_NE(m.status().message().find(what), std::string::npos) << text << ": " << m.status().message();
  }
}

TEST(ServerMessagesTest, VersionMajor) {
  EXPECT_EQ(version_major("1.0"), 1);
  EXPECT_EQ(version_major("12.3"), 12);
  EXPECT_EQ(version_major("1"), -1);
  EXPECT_EQ(version_major(""), -1);
  EXPECT_EQ(version_major("x.1"), -1);
}

}  // namespace
}  // namespace pm::net
