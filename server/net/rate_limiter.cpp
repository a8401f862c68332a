#include "server/net/rate_limiter.h"

#include <algorithm>

namespace pm {

uint64_t effective_rate(uint64_t client_rate, uint64_t server_rate) {
  if (client_rate == 0) return server_rate;
  if (server_rate == 0) return client_rate;
  return std::min(client_rate, server_rate);
}

void TokenBucket::refill(Clock::time_point now) {
  if (!started_) {
    started_ = true;
    last_ = now;
    return;
  }
  if (now > last_) {
    const double seconds = std::chrono::duration<double>(now - last_).count();
    tokens_ += seconds * double(rate_);
    last_ = now;
  }
}

void TokenBucket::set_rate(uint64_t bytes_per_second, Clock::time_point now) {
  refill(now);  // what was earned at the old rate
  rate_ = bytes_per_second;
  if (rate_ == 0) tokens_ = 0;
}

TokenBucket::Clock::duration TokenBucket::delay(uint64_t bytes, Clock::time_point now) {
  if (rate_ == 0) return Clock::duration::zero();
  refill(now);
  tokens_ = std::min(tokens_, double(bytes));  // no credit beyond the chunk waited for
  // A rounding error of a millionth of a byte is not worth another timer.
  if (tokens_ + 1e-6 >= double(bytes)) return Clock::duration::zero();
  const double seconds = (double(bytes) - tokens_) / double(rate_);
  // Round up so that waking up at now + delay finds the chunk paid for.
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)) +
         Clock::duration(1);
}

void TokenBucket::consume(uint64_t bytes, Clock::time_point now) {
  if (rate_ == 0) return;
  refill(now);
  tokens_ = std::min(tokens_, double(bytes)) - double(bytes);
}

}  // namespace pm
