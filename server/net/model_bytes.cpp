#include "server/net/model_bytes.h"

#include <fcntl.h>
#include <linux/magic.h>
#include <sys/mman.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace pm {
namespace {

bool write_all(int fd, const uint8_t* data, size_t size) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += size_t(n);
  }
  return true;
}

// An unlinked file in `dir` that adopt() may fill, or -1 with errno set (EXDEV: on tmpfs).
int open_spool_file(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0400);
  if (fd < 0) return -1;
  struct statfs fs;
  if (::fstatfs(fd, &fs) != 0 || fs.f_type == TMPFS_MAGIC) {
    ::close(fd);
    errno = EXDEV;
    return -1;
  }
  return fd;
}

// An unlinked regular file in `dir` holding [data, data + size), or -1. Not on tmpfs: there a
// sealed memfd has the same pages, and seals.
int spool_file(const std::string& dir, const uint8_t* data, size_t size) {
  if (dir.empty()) return -1;
  const int fd = open_spool_file(dir);
  if (fd >= 0 && !write_all(fd, data, size)) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// A sealed memfd holding [data, data + size), or -1.
int sealed_memfd(const uint8_t* data, size_t size) {
  const int fd = ::memfd_create("pmstream-model", MFD_CLOEXEC | MFD_ALLOW_SEALING);
  if (fd < 0) return -1;
  if (!write_all(fd, data, size)) {
    ::close(fd);
    return -1;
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

std::string spool_problem(const std::string& dir) {
  const int fd = open_spool_file(dir);
  if (fd >= 0) {
    ::close(fd);
    return {};
  }
  if (errno == EXDEV) return "tmpfs: memfds instead";
  return std::string("cannot create a file there: ") + std::strerror(errno);
}

ModelBytes ModelBytes::adopt(std::vector<uint8_t> bytes, const std::string& spool_dir) {
  if (bytes.empty()) return in_memory(std::move(bytes));  // nothing to map
  int fd = spool_file(spool_dir, bytes.data(), bytes.size());
  const bool spooled = fd >= 0;
  if (!spooled) fd = sealed_memfd(bytes.data(), bytes.size());
  void* map = fd < 0 ? MAP_FAILED : ::mmap(nullptr, bytes.size(), PROT_READ, MAP_SHARED, fd, 0);
  if (map == MAP_FAILED) {
    if (fd >= 0) ::close(fd);
    return in_memory(std::move(bytes));
  }
  ModelBytes out;
  out.size_ = bytes.size();
  out.fd_ = fd;
  out.spooled_ = spooled;
  out.map_ = map;
  out.data_ = static_cast<const uint8_t*>(map);
  return out;  // `bytes` is freed here: the file is the only copy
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
      spooled_(std::exchange(other.spooled_, false)),
      map_(std::exchange(other.map_, nullptr)) {}

ModelBytes& ModelBytes::operator=(ModelBytes&& other) noexcept {
  if (this != &other) {
    release();
    buffer_ = std::move(other.buffer_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    fd_ = std::exchange(other.fd_, -1);
    spooled_ = std::exchange(other.spooled_, false);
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
  spooled_ = false;
}

}  // namespace pm
