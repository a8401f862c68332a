#include "server/net/metrics.h"

#include <gtest/gtest.h>

#include <sstream>

namespace pm {
namespace {

TEST(MetricsTest, RendersPrometheusText) {
  Metrics m;
  m.sessions_active = 3;
  m.sessions_total = 7;
  m.bytes_sent_total = 123456;
  m.count_error(ErrorKind::kBadJson);
  m.count_error(ErrorKind::kBadJson);
  m.handshake_seconds.observe(0.0007);
  m.handshake_seconds.observe(0.003);
  m.handshake_seconds.observe(30);
  const std::string text = m.render();
  EXPECT_NE(text.find("# TYPE pmstream_sessions_active gauge\npmstream_sessions_active 3\n"),
            std::string::npos);
  EXPECT_NE(text.find("pmstream_sessions_total 7\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_bytes_sent_total 123456\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_errors_total{kind=\"bad_json\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_errors_total{kind=\"binary_frame\"} 0\n"), std::string::npos);
  // Cumulative buckets: 0 at 0.5 ms, 1 at 1 ms, 2 from 5 ms on, 3 in +Inf.
  EXPECT_NE(text.find("pmstream_handshake_seconds_bucket{le=\"0.0005\"} 0\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_handshake_seconds_bucket{le=\"0.001\"} 1\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_handshake_seconds_bucket{le=\"0.005\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_handshake_seconds_bucket{le=\"10\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_handshake_seconds_bucket{le=\"+Inf\"} 3\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_handshake_seconds_count 3\n"), std::string::npos);
  EXPECT_NE(text.find("pmstream_handshake_seconds_sum 30.0037"), std::string::npos);
  // Every sample line is "name[{labels}] value", every family has HELP and TYPE.
  std::istringstream lines(text);
  std::string line;
  int types = 0;
  while (std::getline(lines, line)) {
    ASSERT_FALSE(line.empty());
    if (line.rfind("# TYPE", 0) == 0) ++types;
    if (line[0] == '#') continue;
    EXPECT_EQ(line.rfind("pmstream_", 0), 0u) << line;
    EXPECT_NE(line.find(' '), std::string::npos) << line;
  }
  EXPECT_GE(types, 10);
}

}  // namespace
}  // namespace pm
