#include "client/cli/pm_reader.h"

#include <algorithm>
#include <new>
#include <optional>
#include <utility>
#include <variant>

#include "common/huge_pages.h"

namespace pm::cli {
namespace {

// Whether the LOD of `target` lies within the splits up to the end of batch `b`: the batches
// after it can only add faces and vertices and lower the error.
bool target_reached(const LodTarget& target, const BatchSummary& b) {
  switch (target.kind) {
    case LodTarget::Kind::kMaxFaces:
      return b.faces_after > target.count;
    case LodTarget::Kind::kMaxVertices:
      return b.vertices_after > target.count;
    case LodTarget::Kind::kMaxError:
      return double(b.error_model_after) <= target.error;
    default:
      return false;
  }
}

// Sizes the split list once for the splits HEAD announces, so that appending batch after batch
// neither copies nor faults the list in twice (a tenth of decoding knot-1m). A hint only: at
// most one split per byte of the file, so a lying HEAD cannot make it reserve more.
void reserve_splits(PmFile& out, uint32_t announced) {
  try {
    reserve_huge(out.pm.vsplits, size_t(std::min<uint64_t>(announced, out.file_bytes)));
  } catch (const std::bad_alloc&) {
    // Grow as batches arrive instead.
  }
}

// Moves the decoder's queued events into `out`. `chunks_seen`: how many of decoder.chunks()
// were passed over while matching each batch event with its VSPL chunk (both in stream order).
Status take_events(PmStreamDecoder& decoder, PmFile& out, size_t& chunks_seen, bool keep_splits) {
  while (std::optional<PmEvent> event = decoder.next_event()) {
    if (const PmHeader* h = std::get_if<PmHeader>(&*event)) {
      out.header = *h;
      out.pm.quantizer = h->quantizer;
      out.pm.base_error = h->base_error;
      out.pm.base_error_model = h->base_error_model;
      if (keep_splits) reserve_splits(out, h->vsplit_count);
    } else if (QuantizedMesh* base = std::get_if<QuantizedMesh>(&*event)) {
      out.pm.base = std::move(*base);
    } else if (VsplitBatch* batch = std::get_if<VsplitBatch>(&*event)) {
      const std::vector<ChunkSpan>& chunks = decoder.chunks();
      while (chunks_seen < chunks.size() && chunks[chunks_seen].type != kChunkVspl) ++chunks_seen;
      if (chunks_seen == chunks.size()) {
        return Status::internal(out.path + ": more VSPL events than VSPL chunks");
      }
      const ChunkSpan& c = chunks[chunks_seen++];
      BatchSummary b;
      b.first_index = batch->first_index;
      b.count = uint32_t(batch->vsplits.size());
      b.vertices_after = batch->vertices_after;
      b.faces_after = batch->faces_after;
      b.error_after = batch->error_after;
      b.error_model_after = batch->error_model_after;
      b.end_offset = c.offset + c.size;
      out.batches.push_back(b);
      out.vsplits_received += b.count;
      if (keep_splits) {
        out.pm.vsplits.insert(out.pm.vsplits.end(), batch->vsplits.begin(), batch->vsplits.end());
      }
    }
  }
  return Status::ok();
}

}  // namespace

Result<PmFile> read_pm_file(const std::string& path, const LodTarget& stop_at, bool keep_splits) {
  PM_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, read_file(path));  // names the path itself
  DecodeOptions options;
  options.stream_bytes = bytes.size();
  PmStreamDecoder decoder(options);
  PmFile out;
  out.path = path;
  out.file_bytes = bytes.size();

  // In slices, so that reading can stop once the target's LOD has been decoded.
  constexpr size_t kSlice = 4096;
  size_t chunks_seen = 0;
  Status status;
  for (size_t at = 0; at < bytes.size() && status && !out.stopped; at += kSlice) {
    status = decoder.feed(bytes.data() + at, std::min(kSlice, bytes.size() - at));
    if (Status s = take_events(decoder, out, chunks_seen, keep_splits); !s) return s;
    out.stopped = !out.batches.empty() && target_reached(stop_at, out.batches.back()) &&
                  at + kSlice < bytes.size();
  }
  if (status && !out.stopped) status = decoder.finish();  // stopped: inside a chunk, no end
  if (!status) return status.with_context(path);
  if (Status s = take_events(decoder, out, chunks_seen, keep_splits); !s) return s;

  out.complete = decoder.complete();
  out.chunks = decoder.chunks();
  for (const ChunkSpan& c : out.chunks) {
    if (c.type == kChunkBase) {
      out.base_end_offset = c.offset + c.size;
      // The decoder accepted the chunk, so its payload has at least the encoding byte.
      out.base_encoding = bytes[c.offset + kChunkPrefixSize];
    }
  }
  out.last_mesh = decoder.take_mesh();
  return out;
}

}  // namespace pm::cli
