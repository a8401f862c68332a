// The client's progressive mesh: fed with a .pm stream as it arrives (bytes from a socket, a
// file or memory, or events already decoded by a PmStreamDecoder), it is a valid mesh as soon
// as the base mesh is in, and each batch of vertex splits refines it in place. It keeps every
// split received, so it can also coarsen back and jump to any LOD received so far, and it
// maintains render buffers incrementally (client/lib/render_mesh.h).
//
// What a renderer does:
//
//   StreamingMesh mesh;                          // follows the stream: LodTarget kAll
//   // whenever bytes arrive (any slicing):
//   if (Status st = mesh.feed(data, size); !st) report(st);  // mesh stays at the last good LOD
//   // once per frame:
//   const ChangeSet& ch = mesh.take_changes();
//   for (IndexRange r : ch.positions) upload(vbo_pos, r, &mesh.render().positions()[3 * r.begin]);
//   for (IndexRange r : ch.normals)   upload(vbo_nrm, r, &mesh.render().normals()[3 * r.begin]);
//   for (IndexRange r : ch.faces)     upload(ibo, r, &mesh.render().faces()[3 * r.begin]);
//   draw(ch.vertex_count, ch.face_count);        // the first face_count faces are this LOD
//
// LOD control: set_target() (faces, vertices or error; kept while more splits arrive, so "at
// most 50k faces" stops refining there), go_to_lod(n) (stays at n). A smooth change:
// refine_and_morph(j, T, now) returns a TimedGeomorph; each frame, after take_changes() and
// the uploads, evaluate(now, positions, normals) on the renderer's copy and upload
// morph.vertices() until finished(now). Do not move the LOD while a morph runs.
// coarsen_and_morph(i, T, now) is the way back: the same loop, then go_to_lod(final_lod).
//
// Errors: anything wrong in the stream (bad bytes, a chunk out of order, a split that does not
// fit the mesh) is returned by feed() / push() with what and where, and from then on by every
// feed() / push() (status()). The mesh keeps the last good batch: a batch whose splits do not
// all apply is undone whole, and it and later batches are dropped. (A split is checked when it
// is first applied: on arrival when the target includes it, else when the mesh first goes
// there, which then fails the same way.) Navigation among the LODs kept stays available.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "client/lib/geomorph.h"
#include "client/lib/lod_select.h"
#include "client/lib/morph_clock.h"
#include "client/lib/render_mesh.h"
#include "common/pm.h"
#include "common/status.h"
#include "proto/pm_file.h"

namespace pm {

class StreamingMesh {
 public:
  explicit StreamingMesh(const DecodeOptions& options = {});

  // Decodes `size` more bytes of the stream and applies what they complete. Returns the first
  // error of the stream (see above).
  Status feed(const uint8_t* data, size_t size);
  // The input has ended: an error if it ended inside a chunk or before the base mesh (the mesh,
  // if any, stays as it is). complete() says whether DONE was seen.
  Status finish();
  // Applies an event decoded elsewhere (in stream order, as PmStreamDecoder delivers them). Do
  // not mix with feed() on the same stream.
  Status push(PmEvent event);

  const Status& status() const { return error_; }  // ok, or the stream's first error
  const std::optional<PmHeader>& header() const { return header_; }
  bool has_mesh() const { return has_base_; }  // the base mesh arrived: the buffers are valid
  bool complete() const { return complete_; }  // DONE received
  size_t splits_received() const { return splits_.size(); }
  const std::vector<VertexSplit>& splits() const { return splits_; }
  // Counts and errors of the LODs received (for choose_lod()).
  LodTable lod_table() const;

  // The current LOD (splits applied) and the LOD a target selects among those received.
  size_t lod() const { return render_.splits_applied(); }
  LodChoice choose(const LodTarget& target) const { return choose_lod(lod_table(), target); }

  // Goes to the LOD the target selects, now and whenever more splits arrive. Default: kAll.
  Status set_target(const LodTarget& target);
  const LodTarget& target() const { return target_; }
  // Goes to LOD n (<= splits_received()) and stays there (sets a kMaxVertices target).
  Status go_to_lod(size_t n);

  // A geomorph from LOD i to LOD j (i <= j <= splits_received()); leaves the mesh at LOD j
  // (going through LOD i) and stays there. The buffers move accordingly (take_changes()).
  Result<Geomorph> geomorph(size_t i, size_t j);
  // From the current LOD to j over duration_ms from now_ms. If j is not finer than the
  // current LOD, just goes there and returns a morph that is already finished.
  Result<TimedGeomorph> refine_and_morph(size_t j, double duration_ms, double now_ms,
                                         MorphRamp ramp = MorphRamp::kSmoothstep);
  // The way back: from the current LOD j down to i over duration_ms from now_ms. The mesh
  // stays at LOD j while the morph runs (alpha goes from 1 to 0); once it is finished, call
  // go_to_lod(morph.final_lod) to drop the collapsed vertices. If i is not coarser than the
  // current LOD, just goes there and returns a morph that is already finished.
  Result<TimedGeomorph> coarsen_and_morph(size_t i, double duration_ms, double now_ms,
                                          MorphRamp ramp = MorphRamp::kSmoothstep);

  // The render buffers and the mesh itself; take_changes() as RenderMesh's.
  const RenderMesh& render() const { return render_; }
  const ChangeSet& take_changes();

 private:
  Status fail(Status status);
  Status on_header(PmHeader header);
  Status on_base(QuantizedMesh base);
  Status on_batch(VsplitBatch batch);
  Status move_to(size_t n);  // refines or coarsens to LOD min(n, splits_received())
  Status apply_target();
  void drop_from(size_t batch);  // forgets batch `batch` and the later ones

  PmStreamDecoder decoder_;
  Status error_;
  std::optional<PmHeader> header_;
  bool has_base_ = false;
  bool complete_ = false;
  std::vector<VertexSplit> splits_;
  std::vector<uint32_t> lod_faces_;  // faces of LOD n, n = 0 .. splits_received()
  std::vector<uint32_t> batch_starts_;  // first split of each batch received
  // Splits [0, verified_) have been applied once: they fit. A later one is checked by
  // LodMesh::refine when the mesh first goes there.
  size_t verified_ = 0;
  LodTarget target_;
  RenderMesh render_;
  ChangeSet changes_;
};

}  // namespace pm
