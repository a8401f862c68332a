// The decoder side of the vertex-split encodings: it tracks the current mesh (a LodMesh), so
// that coded batches (VSPL encodings 1 to 6, PROTOCOL.md section 3.6), whose records are
// relative to that mesh, can be turned back into absolute VertexSplit records.
// PmStreamDecoder owns one.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/lod_mesh.h"
#include "common/pm.h"
#include "common/status.h"
#include "proto/placement_predict.h"
#include "proto/pm_format.h"
#include "proto/vsplit_coding.h"

namespace pm {

class VsplitDecoder {
 public:
  VsplitDecoder();

  // Starts from the base mesh. Fails (and stays unusable for coded batches) if the base is not
  // an oriented manifold; raw batches do not need the mesh.
  Status reset(const QuantizedMesh& base);

  // Room for a mesh of `vertices` and `faces` (after reset), so that the arrays grow in place.
  // A hint: nothing happens if the memory cannot be had.
  void reserve(uint32_t vertices, uint32_t faces);

  // Applies raw records, splits first_index, first_index + 1, ..., to the tracked mesh. A
  // record that does not apply leaves the mesh unusable for later coded batches (the error,
  // "vertex split N: ...", is returned and kept: status()).
  Status apply_raw(const std::vector<VertexSplit>& splits, uint32_t first_index);

  // Decodes `count` records of a batch in coded encoding `encoding` (1 to 6, PROTOCOL.md 3.6;
  // encoding 6 reads a round's records in groups of four and predicts their placements
  // together, predict_placements) starting at split `first_index` from `data`
  // (the payload after the 28-byte VSPL prefix; `offset` is the stream offset of data[0], for
  // messages), appends them to *out and applies them. `prev_error` and `prev_error_model` are
  // the errors before the batch (the previous batch's, or the header's base errors). Every
  // decoded index is checked against the current mesh and every record with check_vsplit;
  // the payload must be consumed exactly. Errors name the record and the byte.
  Status decode_batch(uint8_t encoding, const uint8_t* data, size_t size, uint64_t offset, uint32_t first_index,
                      uint32_t count, const PmHeader& header, float prev_error,
                      float prev_error_model, std::vector<VertexSplit>* out);

  // The mesh after every split decoded or applied so far (valid while usable() is true).
  const LodMesh& mesh() const { return mesh_; }
  bool usable() const { return broken_.is_ok(); }
  // Why the mesh is not usable (ok while it is).
  const Status& status() const { return broken_; }
  // Hands the mesh over without a copy (requires usable()); later coded batches then fail.
  QuantizedMesh take_mesh() {
    broken_ = Status::unsupported("the decoder's mesh was handed over");
    return mesh_.take_mesh();
  }

 private:
  LodMesh mesh_;
  Status broken_ = Status::corrupt("no base mesh");
  std::vector<VsplitContexts> ctx_;  // one, on the heap; a vector keeps the decoder copyable
  std::vector<uint32_t> stamp_;  // round id per vertex: vs of this round or next to one
  std::vector<uint32_t> faces_;  // face count per vertex of the tracked mesh (vs contexts)
  uint32_t round_id_ = 0;
  // A record between its front (vs, wings, edge vector) and its placement: encoding 6 decodes
  // the fronts of a group of records, then predicts their placements together.
  struct Pending {
    VertexSplit split;
    std::vector<uint32_t> corners, nb;  // vs's fan and canonical ring, as walked
    bool closed = false;
    uint32_t il = kInvalidIndex, ir = kInvalidIndex;
    LocalFrame frame;
    int ring_scale = 0;  // the prediction's scale (the offsets' context in encoding 1)
    std::array<int64_t, 3> d{};
    int32_t before[3] = {0, 0, 0};  // vs's position before the split
  };
  std::array<Pending, kPlacementLanes> pending_;
};

}  // namespace pm
