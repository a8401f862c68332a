// A copy of a model's bytes in a sealed memfd, so that WebSocket sessions can hand slices of
// the model to the kernel with sendfile(2) instead of copying them into every socket
// (zero_copy_stream.h). The seals make the pages immutable: no later write can change bytes
// that were validated, even while they are in flight.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pm {

class SealedCopy {
 public:
  SealedCopy() = default;
  // Copies [data, data + size) into a new sealed memfd; an invalid copy if the kernel refuses
  // (no memfd, out of memory): callers then send from memory as before. `data` stays the
  // address the copy answers for (contains, offset_of), so it must outlive the copy.
  static SealedCopy create(const uint8_t* data, size_t size);

  SealedCopy(SealedCopy&& other) noexcept;
  SealedCopy& operator=(SealedCopy&& other) noexcept;
  SealedCopy(const SealedCopy&) = delete;
  SealedCopy& operator=(const SealedCopy&) = delete;
  ~SealedCopy();

  bool valid() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  // Whether [p, p + n) lies within the bytes this is a copy of.
  bool contains(const void* p, size_t n) const {
    const auto* b = static_cast<const uint8_t*>(p);
    return valid() && b >= base_ && n <= size_ && size_t(b - base_) <= size_ - n;
  }
  size_t offset_of(const void* p) const { return size_t(static_cast<const uint8_t*>(p) - base_); }

 private:
  SealedCopy(int fd, const uint8_t* base, size_t size) : fd_(fd), base_(base), size_(size) {}

  int fd_ = -1;
  const uint8_t* base_ = nullptr;
  size_t size_ = 0;
};

}  // namespace pm
