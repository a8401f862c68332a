#include "server/net/model_bytes.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace pm {
namespace {

// A sealed memfd holding [data, data + size), or -1.
int sealed_memfd(const uint8_t* data, size_t size) {
  const int fd = ::memfd_create("pmstream-model", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  if (fd < 0) return -1;
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return -1;
    }
    done += size_t(n);
  }
  // F_SEAL_WRITE first, then the read-only shared mapping: the kernel refuses the seal while a
  // writable shared mapping exists, and refuses writable mappings after it.
  if (::fcntl(fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_WRITE | F_SEAL_SEAL) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

}  // namespace

ModelBytes ModelBytes::adopt(std::vector<uint8_t> bytes) {
  if (bytes.empty()) return in_memory(std::move(bytes));  // nothing to map
  const int fd = sealed_memfd(bytes.data(), bytes.size());
  void* map = fd < 0 ? MAP_FAILED : ::mmap(nullptr, bytes.size(), PROT_READ, MAP_SHARED, fd, 0);
  if (map == MAP_FAILED) {
    if (fd >= 0) ::close(fd);
    return in_memory(std::move(bytes));
  }
  ModelBytes out;
  out.size_ = bytes.size();
  out.fd_ = fd;
  out.map_ = map;
  out.data_ = static_cast<const uint8_t*>(map);
  return out;  // `bytes` is freed here: the memfd is the only copy
}

ModelBytes ModelBytes::in_memory(std::vector<uint8_t> bytes) {
  ModelBytes out;
  out.buffer_ = std::move(bytes);
  out.data_ = out.buffer_.data();
  out.size_ = out.buffer_.size();
  return out;
}

ModelBytes::ModelBytes(ModelBytes&& other) noexcept
    : buffer_(std::move(other.buffer_)),  // a moved vector keeps its storage, so data_ holds
      data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      fd_(std::exchange(other.fd_, -1)),
      map_(std::exchange(other.map_, nullptr)) {}

ModelBytes& ModelBytes::operator=(ModelBytes&& other) noexcept {
  if (this != &other) {
    release();
    buffer_ = std::move(other.buffer_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    fd_ = std::exchange(other.fd_, -1);
    map_ = std::exchange(other.map_, nullptr);
  }
  return *this;
}

ModelBytes::~ModelBytes() { release(); }

void ModelBytes::release() {
  if (map_ != nullptr) ::munmap(map_, size_);
  if (fd_ >= 0) ::close(fd_);
  map_ = nullptr;
  fd_ = -1;
}

}  // namespace pm
