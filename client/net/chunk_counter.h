// Follows the chunk framing of a .pm stream without decoding it (PROTOCOL.md 2.2), for
// `load --discard`: it knows where chunks end, so a dropped session can still resume from the
// last complete batch, at a cost of a few comparisons per payload (no CRC, no copy).
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.h"
#include "proto/pm_format.h"

namespace pm::net {

class ChunkCounter {
 public:
  // Consumes a slice of the stream. Fails (and stays failed) on a bad signature, a chunk
  // type that is not four letters, or a length over max_payload; no CRC is checked.
  Status feed(const uint8_t* data, size_t size);

  uint64_t bytes() const { return bytes_; }
  uint32_t batches() const { return batches_; }           // complete VSPL chunks
  bool has_base() const { return has_base_; }             // a complete BASE chunk
  bool done() const { return done_; }                     // a complete DONE chunk
  bool at_chunk_boundary() const { return have_ == 0 && left_ == 0; }

  uint32_t max_payload = kDefaultMaxChunkPayload;

 private:
  void end_chunk();

  uint64_t bytes_ = 0;
  uint8_t prefix_[kChunkPrefixSize] = {};  // the signature, then each chunk's type + length
  size_t have_ = 0;                        // bytes of prefix_ filled
  uint64_t left_ = 0;                      // payload + CRC bytes of the current chunk left
  uint32_t type_ = 0;
  bool signature_seen_ = false;
  bool has_base_ = false;
  bool done_ = false;
  uint32_t batches_ = 0;
  Status error_;
};

}  // namespace pm::net
