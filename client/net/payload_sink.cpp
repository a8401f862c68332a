#include "client/net/payload_sink.h"

#include "client/net/stream_session.h"

namespace pm::net {

PayloadSink::PayloadSink(bool decode, bool keep_vsplits) : keep_vsplits_(keep_vsplits) {
  if (decode) receiver_.emplace(keep_vsplits_);
}

void PayloadSink::reset() {
  if (receiver_) receiver_.emplace(keep_vsplits_);
  counter_ = ChunkCounter();
}

Result<PayloadEffect> PayloadSink::feed(const uint8_t* data, size_t size, std::string* kind) {
  if (receiver_) {
    Result<PayloadEffect> fed = receiver_->feed(data, size);
    if (!fed) *kind = fed.status().code() == StatusCode::kUnsupported ? "version" : "corrupt";
    return fed;
  }
  const bool had_base = counter_.has_base();
  const uint32_t had_batches = counter_.batches();
  if (Status s = counter_.feed(data, size); !s) {
    *kind = "corrupt";
    return s;
  }
  PayloadEffect effect;
  effect.base = !had_base && counter_.has_base();
  effect.batches = counter_.batches() - had_batches;
  effect.done = counter_.done();
  return effect;
}

void PayloadSink::fill_counts(StreamResult* result) const {
  result->batches = batches();
  if (receiver_) {
    result->vsplits = receiver_->vsplits();
    if (receiver_->header()) result->vsplit_count = receiver_->header()->vsplit_count;
  }
}

}  // namespace pm::net
