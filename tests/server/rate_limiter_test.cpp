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
  EXPECT_EQ(b.delay(1 << 30, t0), Clock::duration::zero());
}

TEST(RateLimiterTest, EveryChunkIsPaidBeforeItStarts) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);  // 1000 bytes/s
  EXPECT_NEAR(ms(b.delay(500, t)), 500, 0.01);  // the first chunk waits too
  t += milliseconds(200);
  EXPECT_NEAR(ms(b.delay(500, t)), 300, 0.01);
  t += milliseconds(300);
  EXPECT_EQ(b.delay(500, t), Clock::duration::zero());
  b.consume(500, t);
  // 10 chunks of 100 bytes sent as soon as allowed: the last one starts 1 s later, and at
  // no moment has more left than the rate allows.
  const Clock::time_point start = t;
  uint64_t sent = 0;
  for (int i = 0; i < 10; ++i) {
    t += b.delay(100, t);
    b.consume(100, t);
    sent += 100;
    EXPECT_LE(double(sent), 1000.0 * std::chrono::duration<double>(t - start).count() + 1e-3);
  }
  EXPECT_NEAR(ms(t - start), 1000, 0.1);
}

TEST(RateLimiterTest, IdleTimeEarnsAtMostOneChunk) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);
  t += b.delay(100, t);
  b.consume(100, t);
  t += std::chrono::seconds(10);  // a long pause
  EXPECT_EQ(b.delay(100, t), Clock::duration::zero());  // the chunk waited for is paid
  b.consume(100, t);
  EXPECT_NEAR(ms(b.delay(100, t)), 100, 0.01);  // the next one waits as usual
  // A larger chunk after the pause cannot use more than what the last wait earned.
  t += std::chrono::seconds(10);
  EXPECT_EQ(b.delay(100, t), Clock::duration::zero());
  EXPECT_NEAR(ms(b.delay(400, t)), 300, 0.01);
}

TEST(RateLimiterTest, ChunksTakenWithoutWaitingAreADebt) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);
  b.consume(300, t);
  EXPECT_NEAR(ms(b.delay(200, t)), 500, 0.01);  // 300 owed + 200 of its own
}

TEST(RateLimiterTest, RateChangeAppliesToWhatIsLeft) {
  TokenBucket b;
  Clock::time_point t{};
  b.set_rate(1000, t);
  EXPECT_NEAR(ms(b.delay(1000, t)), 1000, 0.01);
  t += milliseconds(500);  // 500 bytes earned, 500 to go
  b.set_rate(100, t);
  EXPECT_NEAR(ms(b.delay(1000, t)), 5000, 0.01);
  b.set_rate(0, t);
  EXPECT_EQ(b.delay(1000, t), Clock::duration::zero());
}

}  // namespace
}  // namespace pm
