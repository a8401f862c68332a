// The bytes of one model, held once and shared by every session. Where the kernel allows it they
// live in a file mapped read-only: ordinary writes copy from the mapping and sendfile(2) hands
// the same pages to the sockets (zero_copy_stream.h), so a model is in memory once, whatever
// --sendfile says. The file is, by preference, an unlinked one (O_TMPFILE) in a spool folder on
// a disk file system: its page cache holds large folios where the file system has them, which
// sendfile moves for about a third less CPU than a memfd's 4 KiB shmem pages (bench/RESULTS.md).
// It has no name, so nothing else opens it, and this process never writes it again. Else the
// file is a sealed memfd, whose seals make the pages immutable. Without either (refused, out of
// memory) the bytes stay in an ordinary buffer and every write copies from it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pm {

// Why adopt() cannot put files in `dir` ("cannot create a file there: <errno text>", "tmpfs:
// memfds instead"), or empty when it can.
std::string spool_problem(const std::string& dir);

class ModelBytes {
 public:
  ModelBytes() = default;
  // Moves `bytes` into an unlinked file in `spool_dir` (when given, and not on tmpfs), else into
  // a sealed memfd, and frees the vector; keeps the vector if the kernel refuses both. Either
  // way data() then holds the same bytes.
  static ModelBytes adopt(std::vector<uint8_t> bytes, const std::string& spool_dir = {});
  // Keeps `bytes` in an ordinary buffer (adopt's fallback; tests).
  static ModelBytes in_memory(std::vector<uint8_t> bytes);

  ModelBytes(ModelBytes&& other) noexcept;
  ModelBytes& operator=(ModelBytes&& other) noexcept;
  ModelBytes(const ModelBytes&) = delete;
  ModelBytes& operator=(const ModelBytes&) = delete;
  ~ModelBytes();

  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

  // The file behind data(), or -1 when the bytes are in an ordinary buffer.
  int fd() const { return fd_; }
  bool has_file() const { return fd_ >= 0; }
  // Whether the file is a spool file (page cache) rather than a memfd.
  bool spooled() const { return spooled_; }
  // Whether [p, p + n) lies within the file's bytes (false without a file).
  bool file_contains(const void* p, size_t n) const {
    const auto* b = static_cast<const uint8_t*>(p);
    return has_file() && b >= data_ && n <= size_ && size_t(b - data_) <= size_ - n;
  }
  size_t offset_of(const void* p) const { return size_t(static_cast<const uint8_t*>(p) - data_); }

 private:
  void release();

  std::vector<uint8_t> buffer_;  // the bytes when there is no file
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  int fd_ = -1;
  bool spooled_ = false;
  void* map_ = nullptr;  // the read-only mapping of fd_
};

}  // namespace pm
