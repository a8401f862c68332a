#include "client/net/latency_stats.h"

#include <gtest/gtest.h>

#include "client/net/byte_rate.h"
#include "client/net/load_report.h"

namespace pm::net {
namespace {

TEST(LatencyStatsTest, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);  // unsorted on purpose
  const LatencySummary s = summarize(v);
  EXPECT_EQ(s.count, 100u);
  EXPECT_EQ(s.p50, 50);
  EXPECT_EQ(s.p90, 90);
  EXPECT_EQ(s.p99, 99);
  EXPECT_EQ(s.max, 100);
  const std::vector<double> four = {1, 2, 3, 4};
  EXPECT_EQ(percentile_sorted(four, 50), 2);
  EXPECT_EQ(percentile_sorted(four, 51), 3);
  EXPECT_EQ(percentile_sorted(four, 0), 1);
  EXPECT_EQ(percentile_sorted(four, 100), 4);
  const std::vector<double> one = {7};
  EXPECT_EQ(percentile_sorted(one, 99), 7);
}

TEST(LatencyStatsTest, EmptyIsAllZero) {
  std::vector<double> none;
  const LatencySummary s = summarize(none);
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.p50, 0);
  EXPECT_EQ(s.max, 0);
}

TEST(ByteRateTest, ParsesSuffixes) {
  EXPECT_EQ(*parse_byte_rate("--rate", "2000"), 2000u);
  EXPECT_EQ(*parse_byte_rate("--rate", "64k"), 64000u);
  EXPECT_EQ(*parse_byte_rate("--rate", "64K"), 64000u);
  EXPECT_EQ(*parse_byte_rate("--rate", "1.5M"), 1500000u);
  EXPECT_EQ(*parse_byte_rate("--rate", "2G"), 2000000000u);
  EXPECT_EQ(*parse_byte_rate("--rate", "0"), 0u);
  EXPECT_EQ(*parse_byte_rate("--rate", ".5k"), 500u);
}

TEST(ByteRateTest, RejectsJunkNamingTheOption) {
  for (const char* bad : {"", "-5", "k", "5x", "5kk", "5 k", "nan", "inf", "1e400", "5m"}) {
    Result<uint64_t> r = parse_byte_rate("--rate", bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.status().message().find("--rate"), std::string::npos) << bad;
  }
}

TEST(ByteRateTest, FormatsInPowersOfTen) {
  EXPECT_EQ(format_bytes(812), "812 B");
  EXPECT_EQ(format_bytes(80600), "80.6 kB");
  EXPECT_EQ(format_bytes(3.2e6), "3.20 MB");
}

TEST(LoadReportTest, JsonHasTheRequiredKeys) {
  LoadReport r;
  StreamResult ok;
  ok.bytes = 1000;
  ok.complete = true;
  ok.connections = 2;
  ok.resumes = 1;
  ok.t_first_byte = 0.010;
  ok.t_base = 0.020;
  ok.t_end = 0.100;
  StreamResult bad;
  bad.status = Status::io_error("server refused the stream: 404");
  bad.error_kind = "http_404";
  r.totals.add(ok);
  r.totals.add(ok);
  r.totals.add(bad);
  r.seconds = 2;
  r.cpu_user = 0.5;
  r.cpu_system = 0.25;
  const std::string json = load_report_json(r);
  for (const char* key : {"\"sessions_ok\": 2", "\"sessions_failed\": 1", "\"bytes\": 2000",
                          "\"throughput_bytes_per_s\": 1000.0", "\"cpu_seconds\": 0.75",
                          "\"http_404\": 1", "\"first_byte\"", "\"base\"", "\"full\"", "\"p99\"",
                          "\"resumes\": 2"}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  const std::string text = load_report_text(r);
  EXPECT_NE(text.find("2 streams ok, 1 failed"), std::string::npos) << text;
  EXPECT_NE(text.find("http_404"), std::string::npos) << text;
}

}  // namespace
}  // namespace pm::net
