// Per-session rate cap: a token bucket whose burst is one chunk (proto/PROTOCOL.md 6.4).
// The clock is passed in, so tests drive it by hand.
#pragma once

#include <chrono>
#include <cstdint>

namespace pm {

// The cap in force: the smaller of the client's and the server's, where 0 means "no cap".
uint64_t effective_rate(uint64_t client_rate, uint64_t server_rate);

// The bucket may go into debt by one chunk: a chunk may start once the bucket is not in debt,
// and sending it takes its size out. Credit does not accumulate (the bucket holds at most 0),
// so after a pause the stream resumes at the same even pace instead of bursting. Over a
// stream of S bytes whose last chunk has L bytes this takes (S - L) / rate seconds.
class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;

  // Sets the rate (bytes per second; 0: unlimited) from `now` on. Debt already owed is kept
  // and paid at the new rate; setting 0 forgives it.
  void set_rate(uint64_t bytes_per_second, Clock::time_point now);
  uint64_t rate() const { return rate_; }

  // How long to wait from `now` before the next chunk may start (zero: now).
  Clock::duration delay(Clock::time_point now);

  // Takes `bytes` out of the bucket (a chunk was started at `now`).
  void consume(uint64_t bytes, Clock::time_point now);

 private:
  void refill(Clock::time_point now);

  uint64_t rate_ = 0;
  double tokens_ = 0;  // <= 0: the debt in bytes
  Clock::time_point last_{};
  bool started_ = false;
};

}  // namespace pm
