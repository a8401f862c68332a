#include "client/net/stream_receiver.h"

#include <cstdio>
#include <utility>
#include <variant>

#include "common/checksum.h"

namespace pm::net {

StreamReceiver::StreamReceiver(bool keep_vsplits) : keep_(keep_vsplits) {}

bool StreamReceiver::at_chunk_boundary() const {
  return decoder_.bytes_consumed() == boundary_;
}

Status StreamReceiver::apply(PmEvent& event, PayloadEffect* effect) {
  if (const PmHeader* h = std::get_if<PmHeader>(&event)) {
    pm_.quantizer = h->quantizer;
    pm_.base_error = h->base_error;
    pm_.base_error_model = h->base_error_model;
    effect->header = true;
    return Status::ok();
  }
  // The decoder has already applied the chunk to its mesh (for every chunk of this payload):
  // what is left here is to refuse a base or a split its mesh could not take.
  if (QuantizedMesh* base = std::get_if<QuantizedMesh>(&event)) {
    if (decoder_.current_mesh() == nullptr) return decoder_.mesh_status();
    if (keep_) pm_.base = std::move(*base);
    has_base_ = true;
    error_model_ = decoder_.header()->base_error_model;
    effect->base = true;
    return Status::ok();
  }
  if (VsplitBatch* batch = std::get_if<VsplitBatch>(&event)) {
    if (decoder_.current_mesh() == nullptr) return decoder_.mesh_status();
    if (keep_) pm_.vsplits.insert(pm_.vsplits.end(), batch->vsplits.begin(), batch->vsplits.end());
    error_model_ = batch->error_model_after;
    ++effect->batches;
    return Status::ok();
  }
  // DONE: every split is applied; prove the mesh is the one that was encoded.
  const PmHeader& h = *decoder_.header();
  if (lod().splits_applied() != h.vsplit_count) {
    return Status::internal("DONE after " + std::to_string(lod().splits_applied()) + " of " +
                            std::to_string(h.vsplit_count) + " splits");
  }
  const uint32_t got = mesh_checksum(lod().to_mesh());
  if (got != h.finest_checksum) {
    char msg[128];
    std::snprintf(msg, sizeof(msg),
                  "checksum mismatch: the rebuilt finest LOD has %08x, the header says %08x",
                  unsigned(got), unsigned(h.finest_checksum));
    return Status::corrupt(msg);
  }
  effect->done = true;
  return Status::ok();
}

Result<PayloadEffect> StreamReceiver::feed(const uint8_t* data, size_t size) {
  if (!error_) return error_;
  PayloadEffect effect;
  const Status fed = decoder_.feed(data, size);
  // Chunks completed before a decoder error are valid: apply them, then report the error.
  while (std::optional<PmEvent> event = decoder_.next_event()) {
    if (Status s = apply(*event, &effect); !s) {
      error_ = s;
      return error_;
    }
  }
  if (!fed) {
    error_ = fed;
    return error_;
  }
  const std::vector<ChunkSpan>& chunks = decoder_.chunks();
  if (!chunks.empty()) boundary_ = chunks.back().offset + chunks.back().size;
  else if (decoder_.bytes_consumed() >= kPmSignature.size()) boundary_ = kPmSignature.size();
  return effect;
}

}  // namespace pm::net
