#include "server/net/stream_query.h"

#include <gtest/gtest.h>

#include "server/net/byte_range.h"

namespace pm {
namespace {

TEST(StreamQueryTest, ParsesEveryParameter) {
  Result<StreamQuery> q = parse_stream_query(
      "max_faces=100&max_error=0.25&max_bytes=5000&rate=2000&from_batch=3&checksum=1A2b3c4D&x=y&"
      "token=a%20b");
  ASSERT_TRUE(q) << q.status().message();
  EXPECT_EQ(q->limits.max_faces, 100u);
  EXPECT_DOUBLE_EQ(*q->limits.max_error, 0.25);
  EXPECT_EQ(q->limits.max_bytes, 5000u);
  EXPECT_EQ(q->rate, 2000u);
  EXPECT_EQ(q->from_batch, 3u);
  EXPECT_EQ(q->checksum, 0x1a2b3c4du);
  EXPECT_EQ(q->token, "a b");
}

TEST(StreamQueryTest, MaxErrorMayHaveAnExponent) {
  const std::pair<const char*, double> cases[] = {
      {"max_error=5e-2", 0.05}, {"max_error=1.5E3", 1500.0}, {"max_error=2e%2B1", 20.0},
      {"max_error=.5", 0.5}, {"max_error=3.", 3.0}, {"max_error=0", 0.0}};
  for (const auto& [query, value] : cases) {
    Result<StreamQuery> q = parse_stream_query(query);
    ASSERT_TRUE(q) << query << ": " << q.status().message();
    EXPECT_DOUBLE_EQ(*q->limits.max_error, value) << query;
  }
}

TEST(StreamQueryTest, KeepOpenIsZeroOrOne) {
  EXPECT_FALSE(parse_stream_query("")->keep_open);
  EXPECT_FALSE(parse_stream_query("keep_open=0")->keep_open);
  EXPECT_TRUE(parse_stream_query("max_faces=5&keep_open=1")->keep_open);
  for (const char* bad : {"keep_open=", "keep_open=2", "keep_open=true", "keep_open"}) {
    Result<StreamQuery> q = parse_stream_query(bad);
    ASSERT_FALSE(q) << bad;
    EXPECT_NE(q.status().message().find("keep_open"), std::string::npos) << q.status().message();
  }
}

TEST(StreamQueryTest, FormatIsOneDotMinorAndNewerMinorsAreTheServers) {
  EXPECT_EQ(parse_stream_query("")->format_minor, kPmVersionMinor);
  EXPECT_EQ(parse_stream_query("format=1.0")->format_minor, 0u);
  EXPECT_EQ(parse_stream_query("max_faces=5&format=1.3")->format_minor, 3u);
  EXPECT_EQ(parse_stream_query("format=1.65535")->format_minor, kPmVersionMinor);
  for (const char* bad : {"format=", "format=1", "format=1.", "format=2.0", "format=0.5",
                          "format=1.3.0", "format=1.-3", "format=v1.3", "format=1.65536",
                          "format=1.123456789012345678901"}) {
    Result<StreamQuery> q = parse_stream_query(bad);
    ASSERT_FALSE(q) << bad;
    EXPECT_NE(q.status().message().find("bad query parameter format"), std::string::npos)
        << q.status().message();
  }
}

TEST(StreamQueryTest, EmptyMeansNoLimits) {
  Result<StreamQuery> q = parse_stream_query("");
  ASSERT_TRUE(q);
  EXPECT_FALSE(q->limits.max_faces);
  EXPECT_FALSE(q->from_batch);
  EXPECT_EQ(q->rate, 0u);
  EXPECT_TRUE(parse_stream_query("&&unknown&also=1"));
}

TEST(StreamQueryTest, RefusesBadValuesNamingTheParameter) {
  const std::pair<const char*, const char*> cases[] = {
      {"max_faces=ten", "max_faces"}, {"max_faces=-1", "max_faces"}, {"max_faces=", "max_faces"},
      {"max_faces=1e3", "max_faces"}, {"max_faces=99999999999999999999999", "max_faces"},
      {"rate=1.5", "rate"}, {"max_error=abc", "max_error"}, {"max_error=-0.5", "max_error"},
      {"max_error=inf", "max_error"}, {"max_error=nan", "max_error"}, {"max_bytes=%zz", "max_bytes"},
      {"max_error=1e", "max_error"}, {"max_error=e5", "max_error"}, {"max_error=.e1", "max_error"},
      {"max_error=1e%2B", "max_error"}, {"max_error=0x1p3", "max_error"}, {"max_error=%2B1", "max_error"},
      {"max_error=1e999", "max_error"}, {"max_error=1.2.3", "max_error"},
      {"from_batch=4294967296&checksum=00000000", "from_batch"},
      {"from_batch=1&checksum=123", "checksum"}, {"from_batch=1&checksum=xyzxyzxy", "checksum"},
      {"from_batch=2", "from_batch"}};
  for (const auto& [bad, name] : cases) {
    Result<StreamQuery> q = parse_stream_query(bad);
    ASSERT_FALSE(q) << bad;
    EXPECT_EQ(q.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(q.status().message().find(name), std::string::npos) << q.status().message();
  }
}

TEST(StreamQueryTest, ResumeNeedsTheModelsChecksumAndABatchItHas) {
  const uint32_t sum = 0x1a2b3c4d, batches = 7;
  auto check = [&](const char* query) {
    Result<StreamQuery> q = parse_stream_query(query);
    EXPECT_TRUE(q) << query;
    return check_resume(*q, sum, batches);
  };
  EXPECT_EQ(check(""), ResumeRefusal::kNone);  // no resume
  EXPECT_EQ(check("from_batch=0&checksum=1a2b3c4d"), ResumeRefusal::kNone);
  EXPECT_EQ(check("from_batch=7&checksum=1A2B3C4D"), ResumeRefusal::kNone);  // at the end: just the end
  EXPECT_EQ(check("from_batch=8&checksum=1a2b3c4d"), ResumeRefusal::kBeyondLastBatch);
  EXPECT_EQ(check("from_batch=3&checksum=1a2b3c4e"), ResumeRefusal::kChecksumMismatch);
  // A model that changed is refused as changed whatever batch is asked for.
  EXPECT_EQ(check("from_batch=99&checksum=00000000"), ResumeRefusal::kChecksumMismatch);
}

TEST(StreamQueryTest, TheFormatAloneForTheFileRoutes) {
  EXPECT_EQ(*parse_format_query(""), std::nullopt);
  EXPECT_EQ(*parse_format_query("token=x&xformat=1.2&format_=1.1"), std::nullopt);
  EXPECT_EQ(*parse_format_query("format=1.2"), std::optional<uint16_t>(2));
  EXPECT_EQ(*parse_format_query("max_faces=ten&format=1%2e0"), std::optional<uint16_t>(0));
  EXPECT_EQ(*parse_format_query("format=1.99"), std::optional<uint16_t>(kPmVersionMinor));
  for (const char* bad : {"format=2.0", "format=1.", "format=%zz", "format"}) {
    SCOPED_TRACE(bad);
    const Result<std::optional<uint16_t>> r = parse_format_query(bad);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("bad query parameter format"), std::string::npos)
        << r.status().message();
  }
}

TEST(ByteRangeTest, SingleRanges) {
  ByteRange r = parse_byte_range("bytes=0-99", 1000);
  EXPECT_EQ(r.kind, ByteRange::Kind::kPartial);
  EXPECT_EQ(r.first, 0u);
  EXPECT_EQ(r.last, 99u);
  r = parse_byte_range("bytes=900-", 1000);
  EXPECT_EQ(r.first, 900u);
  EXPECT_EQ(r.last, 999u);
  r = parse_byte_range("bytes=-10", 1000);
  EXPECT_EQ(r.first, 990u);
  EXPECT_EQ(r.last, 999u);
  r = parse_byte_range("bytes=-5000", 1000);  // a suffix longer than the body: all of it
  EXPECT_EQ(r.first, 0u);
  r = parse_byte_range("bytes=500-5000", 1000);  // clamped
  EXPECT_EQ(r.last, 999u);
}

TEST(ByteRangeTest, UnsatisfiableAndIgnored) {
  EXPECT_EQ(parse_byte_range("bytes=1000-", 1000).kind, ByteRange::Kind::kUnsatisfiable);
  EXPECT_EQ(parse_byte_range("bytes=-0", 1000).kind, ByteRange::Kind::kUnsatisfiable);
  for (const char* h : {"", "bytes=", "bytes=a-b", "bytes=5-3", "items=0-1", "bytes=0-1,5-6",
                        "bytes=--1", "bytes=1"}) {
    EXPECT_EQ(parse_byte_range(h, 1000).kind, ByteRange::Kind::kWhole) << h;
  }
}

}  // namespace
}  // namespace pm
