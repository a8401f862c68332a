// The decode path of one stream: binary payloads go into a PmStreamDecoder, whose own mesh
// (the one it decodes the coded splits against) refines as the bytes arrive and is the mesh
// this receiver shows: the splits are applied once, not a second time here. It outlives
// connections: after a drop, the bytes of a resumed connection (from_batch = batches()) continue
// the same decoder, as PROTOCOL.md 6.3 says.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>

#include "common/lod_mesh.h"
#include "common/pm.h"
#include "common/status.h"
#include "proto/pm_file.h"

namespace pm::net {

// What one payload brought.
struct PayloadEffect {
  bool header = false;   // HEAD decoded
  bool base = false;     // BASE decoded and the LodMesh built
  uint32_t batches = 0;  // VSPL chunks applied
  bool done = false;     // DONE: every split applied and the checksum verified
};

class StreamReceiver {
 public:
  // keep_vsplits: also keep the base and every split in pm() (for cutting LODs afterwards).
  explicit StreamReceiver(bool keep_vsplits = false);

  // Feeds one binary payload (any slice of the stream). Errors: what the decoder refuses
  // (kCorrupt, kTruncated, kParseError, kUnsupported for another format version), a base mesh
  // or split LodMesh refuses (kCorrupt, naming the split), or, on DONE, a finest-LOD checksum
  // that differs from the header's (kCorrupt). After an error the receiver is dead.
  Result<PayloadEffect> feed(const uint8_t* data, size_t size);

  // True when the stream so far ends on a chunk boundary (no chunk half received), i.e. a
  // resumed connection may continue it.
  bool at_chunk_boundary() const;

  // PmStreamDecoder::chunk_bytes_in: a slice that completes at most one chunk.
  size_t chunk_bytes_in(const uint8_t* data, size_t size) const { return decoder_.chunk_bytes_in(data, size); }

  const std::optional<PmHeader>& header() const { return decoder_.header(); }
  bool has_base() const { return has_base_; }
  uint32_t batches() const { return decoder_.batches_received(); }
  uint32_t vsplits() const { return has_base_ ? lod().splits_applied() : 0; }
  bool complete() const { return decoder_.complete(); }  // DONE received and verified
  uint64_t bytes() const { return decoder_.bytes_consumed(); }
  // Error model of the current LOD (model units), or -1 before the base.
  double error_model() const { return error_model_; }

  // The mesh after every chunk received (empty before BASE, and after an error that left the
  // decoder without a mesh).
  const LodMesh& lod() const {
    const LodMesh* mesh = decoder_.current_mesh();
    return mesh != nullptr ? *mesh : no_mesh_;
  }
  const ProgressiveMesh& pm() const { return pm_; }  // base and splits, if keep_vsplits

 private:
  Status apply(PmEvent& event, PayloadEffect* effect);

  bool keep_;
  PmStreamDecoder decoder_;
  LodMesh no_mesh_;
  ProgressiveMesh pm_;
  bool has_base_ = false;
  double error_model_ = -1;
  uint64_t boundary_ = 0;  // stream offset of the end of the last complete chunk
  Status error_;
};

}  // namespace pm::net
