// Live connections, for the session caps and for a graceful shutdown. Touched when a session
// starts or ends, never per chunk.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

namespace pm {

// A connection the server can ask to wind down (from any thread: it posts to its strand).
class Stoppable {
 public:
  virtual ~Stoppable() = default;
  virtual void shutdown() = 0;
};

class SessionRegistry;

// A stream's place under the caps; gives it back when destroyed. Move-only.
class StreamSlot {
 public:
  StreamSlot() = default;
  StreamSlot(SessionRegistry* registry, std::string address)
      : registry_(registry), address_(std::move(address)) {}
  StreamSlot(StreamSlot&& o) noexcept : registry_(o.registry_), address_(std::move(o.address_)) {
    o.registry_ = nullptr;
  }
  StreamSlot& operator=(StreamSlot&& o) noexcept;
  StreamSlot(const StreamSlot&) = delete;
  StreamSlot& operator=(const StreamSlot&) = delete;
  ~StreamSlot() { release(); }
  void release();
  bool held() const { return registry_ != nullptr; }

 private:
  SessionRegistry* registry_ = nullptr;
  std::string address_;
};

class SessionRegistry {
 public:
  enum class Refusal { kNone, kTotal, kPerAddress };

  // A slot for a new stream from `address`, or the cap that refuses it. max_per_address 0: no
  // cap of its own.
  StreamSlot reserve_stream(const std::string& address, uint32_t max_total,
                            uint32_t max_per_address, Refusal* refusal);
  uint32_t streams() const;

  // Connections that shutdown_all() reaches.
  uint64_t add(std::weak_ptr<Stoppable> session);
  void remove(uint64_t id);
  size_t connections() const;
  void shutdown_all();
  // Waits until every added connection was removed, or the timeout. True if none is left.
  bool wait_empty(std::chrono::milliseconds timeout);

 private:
  friend class StreamSlot;
  void release_stream(const std::string& address);

  mutable std::mutex mutex_;
  std::condition_variable empty_;
  uint32_t streams_ = 0;
  std::unordered_map<std::string, uint32_t> per_address_;
  uint64_t next_id_ = 1;
  std::unordered_map<uint64_t, std::weak_ptr<Stoppable>> sessions_;
};

}  // namespace pm
