// Streams for older clients (the `format` query parameter, PROTOCOL.md 6.1): the server sends
// the model rewritten for the format asked for, over real loopback WebSockets.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "proto/pm_transcode.h"
#include "server_fixture.h"

namespace pm {
namespace {

using test::StreamResult;

class WsFormatTest : public test::SuiteServerTest {
 protected:
  static std::string checksum_hex(const test::TestModel& m) {
    char sum[12];
    std::snprintf(sum, sizeof sum, "%08x", m.header.finest_checksum);
    return sum;
  }
  // pmstream_model_rewrites_total{outcome="..."} of /metrics.
  static uint64_t rewrites(const std::string& outcome) {
    const std::string metrics = test::http_request(port(), "/metrics").body();
    const std::string key = "pmstream_model_rewrites_total{outcome=\"" + outcome + "\"} ";
    const size_t at = metrics.find(key);
    EXPECT_NE(at, std::string::npos) << metrics;
    return at == std::string::npos ? 0 : std::stoull(metrics.substr(at + key.size()));
  }
};

TEST_F(WsFormatTest, AnOlderFormatGetsTheModelRewrittenBatchForBatch) {
  for (const char* id : {"bunny", "cube"}) {
    SCOPED_TRACE(id);
    const test::TestModel& m = model(id);
    ASSERT_GE(minor_needed(m.bytes.data(), m.chunks), 4);
    for (uint16_t minor : {0, 1, 3}) {
      SCOPED_TRACE("format 1." + std::to_string(minor));
      const StreamResult r =
          test::stream(port(), std::string("/v1/stream/") + id + "?format=1." + std::to_string(minor));
      ASSERT_EQ(r.status, 101);
      // What the transcoder writes, which decodes to the model's meshes (proto tests).
      Result<std::vector<uint8_t>> expected = transcode_pm(m.bytes.data(), m.bytes.size(), minor);
      ASSERT_TRUE(expected.is_ok());
      EXPECT_EQ(r.bytes, *expected);
      EXPECT_EQ(test::check_stream(r.bytes, true), "");
      EXPECT_EQ(r.hello["version"], "1." + std::to_string(minor));
      EXPECT_EQ(r.hello["bytes"], expected->size());
      EXPECT_EQ(r.hello["batches"], m.header.batch_count);
      EXPECT_EQ(r.hello["finest_checksum"], checksum_hex(m));
      EXPECT_EQ(r.end["reason"], "complete");
      EXPECT_EQ(r.close_code, 1000);
    }
  }
}

TEST_F(WsFormatTest, TheModelsOwnFormatAndNewerOnesGetTheFileItself) {
  const test::TestModel& m = model("sphere");
  for (const char* format : {"", "?format=1.5", "?format=1.9", "?format=1.400"}) {
    SCOPED_TRACE(format);
    const StreamResult r = test::stream(port(), std::string("/v1/stream/sphere") + format);
    test::expect_whole_model(r, m, "sphere");
    EXPECT_EQ(r.hello["version"], "1." + std::to_string(m.header.version_minor));
  }
}

TEST_F(WsFormatTest, ConcurrentOlderClientsShareOneRewrite) {
  // Sessions that arrive while the rewrite runs wait for it, then all get the same bytes.
  const test::TestModel& m = model("sphere");
  const uint64_t done_before = rewrites("done");
  std::vector<StreamResult> results(6);
  std::vector<std::thread> threads;
  for (StreamResult& r : results) {
    threads.emplace_back([&r] { r = test::stream(port(), "/v1/stream/sphere?format=1.2"); });
  }
  for (std::thread& t : threads) t.join();
  Result<std::vector<uint8_t>> expected = transcode_pm(m.bytes.data(), m.bytes.size(), 2);
  ASSERT_TRUE(expected.is_ok());
  for (const StreamResult& r : results) {
    ASSERT_EQ(r.status, 101);
    EXPECT_EQ(r.bytes, *expected);
  }
  // One rewrite for all of them (no other test asks for the sphere in 1.2).
  EXPECT_EQ(rewrites("done"), done_before + 1);
  EXPECT_EQ(rewrites("failed"), 0u);
}

TEST_F(WsFormatTest, ResumeInAnOlderFormatContinuesTheRewrittenStream) {
  const test::TestModel& m = model("cube");
  Result<std::vector<uint8_t>> full = transcode_pm(m.bytes.data(), m.bytes.size(), 2);
  ASSERT_TRUE(full.is_ok());
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(full->data(), full->size(), &info).is_ok());
  const uint32_t k = 3;
  ASSERT_GT(info.header.batch_count, k + 1);
  uint64_t batch_k = 0;  // where batch k starts in the rewritten stream
  uint32_t seen = 0;
  for (const ChunkSpan& c : info.chunks) {
    if (c.type == kChunkVspl && seen++ == k) batch_k = c.offset;
  }
  ASSERT_GT(batch_k, 0u);
  const StreamResult rest =
      test::stream(port(), "/v1/stream/cube?format=1.2&from_batch=" + std::to_string(k) +
                               "&checksum=" + checksum_hex(m));
  ASSERT_EQ(rest.status, 101);
  EXPECT_EQ(rest.hello["from_batch"], k);
  EXPECT_EQ(rest.bytes, std::vector<uint8_t>(full->begin() + batch_k, full->end()));
}

TEST_F(WsFormatTest, FormatsThatAreNotOneDotMAre400) {
  for (const char* bad : {"2.0", "0.9", "1", "1.", "1.x", "1.-1", "15", "1.5.1", "%31.3x"}) {
    SCOPED_TRACE(bad);
    const StreamResult r = test::stream(port(), std::string("/v1/stream/cube?format=") + bad);
    EXPECT_EQ(r.status, 400);
    EXPECT_NE(r.refusal_body.find("format"), std::string::npos) << r.refusal_body;
  }
}

TEST_F(WsFormatTest, TheFileAndDetailRoutesServeTheFormatAskedFor) {
  // GET /v1/models/{id}.pm?format=1.M is what a stream of that format sends (PROTOCOL.md 6.6).
  const test::TestModel& m = model("bunny");
  Result<std::vector<uint8_t>> expected = transcode_pm(m.bytes.data(), m.bytes.size(), 3);
  ASSERT_TRUE(expected.is_ok());
  const auto file = test::http_request(port(), "/v1/models/bunny.pm?format=1.3");
  ASSERT_EQ(file.result_int(), 200) << file.body();
  EXPECT_EQ(std::vector<uint8_t>(file.body().begin(), file.body().end()), *expected);
  const auto plain = test::http_request(port(), "/v1/models/bunny.pm");
  ASSERT_EQ(plain.result_int(), 200);
  EXPECT_EQ(std::vector<uint8_t>(plain.body().begin(), plain.body().end()), m.bytes);
  EXPECT_NE(file[boost::beast::http::field::etag], plain[boost::beast::http::field::etag]);
  // A range of the rewritten file, and its ETag for If-None-Match.
  const auto part = test::http_request(port(), "/v1/models/bunny.pm?format=1.3",
                                       {{boost::beast::http::field::range, "bytes=10-99"}});
  ASSERT_EQ(part.result_int(), 206);
  EXPECT_EQ(std::vector<uint8_t>(part.body().begin(), part.body().end()),
            std::vector<uint8_t>(expected->begin() + 10, expected->begin() + 100));
  const std::string etag(file[boost::beast::http::field::etag]);
  EXPECT_EQ(test::http_request(port(), "/v1/models/bunny.pm?format=1.3",
                               {{boost::beast::http::field::if_none_match, etag}})
                .result_int(),
            304);

  const auto detail = test::http_request(port(), "/v1/models/bunny?format=1.3");
  ASSERT_EQ(detail.result_int(), 200) << detail.body();
  const nlohmann::json j = nlohmann::json::parse(detail.body());
  EXPECT_EQ(j["version"], "1.3");
  EXPECT_EQ(j["bytes"], expected->size());
  DecodeInfo info;
  ASSERT_TRUE(decode_pm(expected->data(), expected->size(), &info).is_ok());
  EXPECT_EQ(j["rate_distortion"].back()["bytes"], info.chunks.back().offset);  // up to DONE
  EXPECT_EQ(j["file"], "/v1/models/bunny.pm?format=1.3");
  EXPECT_EQ(j["stream"], "/v1/stream/bunny?format=1.3");
  EXPECT_EQ(j["finest_checksum"], checksum_hex(m));

  // The model's own format and newer ones: the file itself.
  const auto own = test::http_request(port(), "/v1/models/bunny.pm?format=1.9");
  ASSERT_EQ(own.result_int(), 200);
  EXPECT_EQ(std::vector<uint8_t>(own.body().begin(), own.body().end()), m.bytes);
  for (const char* bad : {"2.0", "1.x", "%zz"}) {
    SCOPED_TRACE(bad);
    for (const std::string route : {"/v1/models/bunny.pm", "/v1/models/bunny"}) {
      const auto r = test::http_request(port(), route + "?format=" + bad);
      EXPECT_EQ(r.result_int(), 400);
      EXPECT_NE(r.body().find("format"), std::string::npos) << r.body();
    }
  }
}

}  // namespace
}  // namespace pm
