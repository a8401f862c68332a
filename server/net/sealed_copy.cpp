#include "server/net/sealed_copy.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace pm {

SealedCopy SealedCopy::create(const uint8_t* data, size_t size) {
  const int fd = ::memfd_create("pmstream-model", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  if (fd < 0) return {};
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return {};
    }
    done += size_t(n);
  }
  if (::fcntl(fd, F_ADD_SEALS, F_SEAL_SHRINK | F_SEAL_GROW | F_SEAL_WRITE | F_SEAL_SEAL) != 0) {
    ::close(fd);
    return {};
  }
  return SealedCopy(fd, data, size);
}

SealedCopy::SealedCopy(SealedCopy&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), base_(other.base_), size_(other.size_) {}

SealedCopy& SealedCopy::operator=(SealedCopy&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    base_ = other.base_;
    size_ = other.size_;
  }
  return *this;
}

SealedCopy::~SealedCopy() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace pm
