// Where a session's stream bytes go, for both transports (a WebSocket stream and a .pm
// download): into a StreamReceiver that decodes them, or, in discard mode (load --discard),
// into a ChunkCounter that only follows the chunk framing. One interface for what the sessions
// ask of either: the effect of each slice, where the stream stands, the counts of a result.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "client/net/chunk_counter.h"
#include "client/net/stream_receiver.h"

namespace pm::net {

struct StreamResult;

class PayloadSink {
 public:
  PayloadSink(bool decode, bool keep_vsplits);

  // A fresh stream (a new one on the same connection, or one that starts over).
  void reset();

  // Feeds one slice of the stream. On an error (the sink is then dead), *kind is "version"
  // for a stream of another format version, else "corrupt".
  Result<PayloadEffect> feed(const uint8_t* data, size_t size, std::string* kind);

  const StreamReceiver* receiver() const { return receiver_ ? &*receiver_ : nullptr; }  // null: discard
  bool has_base() const { return receiver_ ? receiver_->has_base() : counter_.has_base(); }
  uint32_t batches() const { return receiver_ ? receiver_->batches() : counter_.batches(); }
  bool complete() const { return receiver_ ? receiver_->complete() : counter_.done(); }
  uint64_t bytes() const { return receiver_ ? receiver_->bytes() : counter_.bytes(); }
  bool at_chunk_boundary() const {
    return receiver_ ? receiver_->at_chunk_boundary() : counter_.at_chunk_boundary();
  }

  // The result's batches, and when decoding its splits applied and the header's count.
  void fill_counts(StreamResult* result) const;

 private:
  bool keep_vsplits_;
  std::optional<StreamReceiver> receiver_;  // decode mode
  ChunkCounter counter_;                    // discard mode
};

}  // namespace pm::net
