// The bytes of one model, held once and shared by every session. Where the kernel allows it they
// live in a sealed memfd mapped read-only: ordinary writes copy from the mapping and sendfile(2)
// hands the same pages to the sockets (zero_copy_stream.h), so a model is in memory once,
// whatever --sendfile says. The seals make the pages immutable: no later write can change
// bytes that were validated, even while they are in flight. Without a memfd (refused, out of
// memory) the bytes stay in an ordinary buffer and every write copies from it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pm {

class ModelBytes {
 public:
  ModelBytes() = default;
  // Moves `bytes` into a sealed memfd and frees the vector, or keeps the vector if the kernel
  // refuses; either way data() then holds the same bytes.
  static ModelBytes adopt(std::vector<uint8_t> bytes);
  // Keeps `bytes` in an ordinary buffer (adopt's fallback; tests).
  static ModelBytes in_memory(std::vector<uint8_t> bytes);

  ModelBytes(ModelBytes&& other) noexcept;
  ModelBytes& operator=(ModelBytes&& other) noexcept;
  ModelBytes(const ModelBytes&) = delete;
  ModelBytes& operator=(const ModelBytes&) = delete;
  ~ModelBytes();

  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

  // The sealed memfd behind data(), or -1 when the bytes are in an ordinary buffer.
  int fd() const { return fd_; }
  bool has_file() const { return fd_ >= 0; }
  // Whether [p, p + n) lies within the memfd's bytes (false without a memfd).
  bool file_contains(const void* p, size_t n) const {
    const auto* b = static_cast<const uint8_t*>(p);
    return has_file() && b >= data_ && n <= size_ && size_t(b - data_) <= size_ - n;
  }
  size_t offset_of(const void* p) const { return size_t(static_cast<const uint8_t*>(p) - data_); }

 private:
  void release();

  std::vector<uint8_t> buffer_;  // the bytes when there is no memfd
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  int fd_ = -1;
  void* map_ = nullptr;  // the read-only mapping of fd_
};

}  // namespace pm
