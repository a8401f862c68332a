#include "server/net/session_registry.h"

#include <vector>

namespace pm {

StreamSlot& StreamSlot::operator=(StreamSlot&& o) noexcept {
  if (this != &o) {
    release();
    registry_ = o.registry_;
    address_ = std::move(o.address_);
    o.registry_ = nullptr;
  }
  return *this;
}

void StreamSlot::release() {
  if (registry_) registry_->release_stream(address_);
  registry_ = nullptr;
}

StreamSlot SessionRegistry::reserve_stream(const std::string& address, uint32_t max_total,
                                           uint32_t max_per_address, Refusal* refusal) {
  std::lock_guard lock(mutex_);
  if (streams_ >= max_total) {
    *refusal = Refusal::kTotal;
    return {};
  }
  uint32_t& n = per_address_[address];
  if (max_per_address != 0 && n >= max_per_address) {
    *refusal = Refusal::kPerAddress;
    return {};
  }
  ++n;
  ++streams_;
  *refusal = Refusal::kNone;
  return StreamSlot(this, address);
}

void SessionRegistry::release_stream(const std::string& address) {
  std::lock_guard lock(mutex_);
  --streams_;
  const auto it = per_address_.find(address);
  if (it != per_address_.end() && --it->second == 0) per_address_.erase(it);
}

uint32_t SessionRegistry::streams() const {
  std::lock_guard lock(mutex_);
  return streams_;
}

uint64_t SessionRegistry::add(std::weak_ptr<Stoppable> session) {
  std::lock_guard lock(mutex_);
  const uint64_t id = next_id_++;
  sessions_.emplace(id, std::move(session));
  return id;
}

void SessionRegistry::remove(uint64_t id) {
  std::lock_guard lock(mutex_);
  sessions_.erase(id);
  if (sessions_.empty()) empty_.notify_all();
}

size_t SessionRegistry::connections() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

void SessionRegistry::shutdown_all() {
  std::vector<std::shared_ptr<Stoppable>> live;
  {
    std::lock_guard lock(mutex_);
    live.reserve(sessions_.size());
    for (auto& [id, weak] : sessions_) {
      if (auto s = weak.lock()) live.push_back(std::move(s));
    }
  }
  // Outside the lock: a session's last reference may drop here and remove itself.
  for (auto& s : live) s->shutdown();
}

bool SessionRegistry::wait_empty(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return empty_.wait_for(lock, timeout, [this] { return sessions_.empty(); });
}

}  // namespace pm
