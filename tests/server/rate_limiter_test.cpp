#include "server/net/rate_limiter.h"

#include <gtest/gtest.h>

namespace pm {
namespace {

using Clock = TokenBucket::Clock;
using std::chrono::milliseconds;

double ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

TEST(RateLimiterTest, EffectiveRateIsTheSmallerCap) {
  EXPECT_EQ(effective_rate(0, 0), 0u);
  EXPECT_EQ(effective_rate(500, 0), 500u);
  EXPECT_EQ(effective_rate(0, 800), 800u);
  EXPECT_EQ(effective_rate(500, 800), 500u);
  EXPECT_EQ(effective_rate(900, 800), 800u);
}

TEST(RateLimiterTest, UnlimitedNeverWaits) {
  TokenBucket b;
  const Clock::time_point t0{};
  b.set_rate(0, t0);
  b.consume(1 << 30, t0);
  EXPECT_EQ(b.delay(t0), Clock::duration::zero());
}

TEST(RateLimiterTest, PacesChunksAtTheRate) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);  // 1000 bytes/s
  EXPECT_EQ(b.delay(t), Clock::duration::zero());  // the first chunk goes at once
  b.consume(500, t);
  EXPECT_NEAR(ms(b.delay(t)), 500, 0.01);
  t += milliseconds(200);
  EXPECT_NEAR(ms(b.delay(t)), 300, 0.01);
  t += milliseconds(300);
  EXPECT_EQ(b.delay(t), Clock::duration::zero());
  // 10 chunks of 100 bytes sent as soon as allowed take 0.9 s.
  Clock::time_point start = t;
  for (int i = 0; i < 10; ++i) {
    t += b.delay(t);
    b.consume(100, t);
  }
  EXPECT_NEAR(ms(t - start), 900, 0.1);
}

TEST(RateLimiterTest, IdleTimeEarnsNoBurst) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);
  b.consume(100, t);
  t += std::chrono::seconds(10);  // a long pause
  EXPECT_EQ(b.delay(t), Clock::duration::zero());
  b.consume(100, t);
  EXPECT_NEAR(ms(b.delay(t)), 100, 0.01);  // the next one waits as usual
}

TEST(RateLimiterTest, RateChangeAppliesToTheDebt) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);
  b.consume(1000, t);
  t += milliseconds(500);  // 500 bytes of debt left
  b.set_rate(100, t);
  EXPECT_NEAR(ms(b.delay(t)), 5000, 0.01);
  b.set_rate(0, t);
  EXPECT_EQ(b.delay(t), Clock::duration::zero());
}

}  // namespace
}  // namespace pm
