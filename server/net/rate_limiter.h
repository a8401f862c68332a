// Per-session rate cap: a token bucket that pays for a chunk before it is sent
// (proto/PROTOCOL.md 6.4). The clock is passed in, so tests drive it by hand.
#pragma once

#include <chrono>
#include <cstdint>

namespace pm {

// The cap in force: the smaller of the client's and the server's, where 0 means "no cap".
uint64_t effective_rate(uint64_t client_rate, uint64_t server_rate);

// A chunk may start once the bucket holds its size, and sending it takes its size out, so by
// any time t after the start at most rate * t bytes have left: the cap holds for the first
// chunk (the base mesh) and the last one too. Over a stream of S bytes this takes S / rate
// seconds. Credit never exceeds the chunk being waited for, so after a pause the stream
// resumes at the same even pace instead of bursting.
class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;

  // Sets the rate (bytes per second; 0: unlimited) from `now` on. Credit already earned is
  // kept; setting 0 clears it.
  void set_rate(uint64_t bytes_per_second, Clock::time_point now);
  uint64_t rate() const { return rate_; }

  // How long to wait from `now` before a chunk of `bytes` may start (zero: now).
  Clock::duration delay(uint64_t bytes, Clock::time_point now);

  // Takes `bytes` out of the bucket (a chunk was started at `now`). Taken without waiting
  // for delay(), they become a debt that later chunks wait for.
  void consume(uint64_t bytes, Clock::time_point now);

 private:
  // Adds the credit earned since the last call (capped by delay() and consume()).
  void refill(Clock::time_point now);

  uint64_t rate_ = 0;
  double tokens_ = 0;  // credit in bytes; negative: a debt
  Clock::time_point last_{};
  bool started_ = false;
};

}  // namespace pm
