#include "client/net/chunk_counter.h"

#include <algorithm>
#include <cstring>

namespace pm::net {

void ChunkCounter::end_chunk() {
  if (type_ == kChunkVspl) ++batches_;
  if (type_ == kChunkBase) has_base_ = true;
  if (type_ == kChunkDone) done_ = true;
}

Status ChunkCounter::feed(const uint8_t* data, size_t size) {
  if (!error_) return error_;
  size_t i = 0;
  while (i < size) {
    if (left_ > 0) {
      // Inside a payload: skip it whole.
      const size_t take = size_t(std::min<uint64_t>(left_, size - i));
      i += take;
      left_ -= take;
      if (left_ == 0) end_chunk();
      continue;
    }
    const size_t take = std::min(kChunkPrefixSize - have_, size - i);
    std::memcpy(prefix_ + have_, data + i, take);
    have_ += take;
    i += take;
    if (have_ < kChunkPrefixSize) break;
    have_ = 0;
    const uint64_t at = bytes_ + i - kChunkPrefixSize;
    if (!signature_seen_) {
      if (std::memcmp(prefix_, kPmSignature.data(), kPmSignature.size()) != 0) {
        error_ = Status::corrupt("not a .pm stream: bad signature at byte 0");
        return error_;
      }
      signature_seen_ = true;
      continue;
    }
    // Type and length are little-endian u32s.
    const uint32_t length = uint32_t(prefix_[4]) | uint32_t(prefix_[5]) << 8 | uint32_t(prefix_[6]) << 16 |
             uint32_t(prefix_[7]) << 24;
    type_ = uint32_t(prefix_[0]) | uint32_t(prefix_[1]) << 8 | uint32_t(prefix_[2]) << 16 |
            uint32_t(prefix_[3]) << 24;
    if (!is_valid_chunk_type(type_)) {
      error_ = Status::corrupt("bad chunk type " + chunk_type_name(type_) + " at byte " +
                               std::to_string(at));
      return error_;
    }
    if (length > max_payload) {
      error_ = Status::corrupt("chunk " + chunk_type_name(type_) + " at byte " +
                               std::to_string(at) + " declares " + std::to_string(length) +
                               " payload bytes, over the cap of " + std::to_string(max_payload));
      return error_;
    }
    left_ = uint64_t(length) + kChunkCrcSize;
  }
  bytes_ += size;
  return Status::ok();
}

}  // namespace pm::net
