#include "client/cli/pm_reader.h"

#include <optional>
#include <utility>
#include <variant>

namespace pm::cli {

Result<PmFile> read_pm_file(const std::string& path) {
  PM_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, read_file(path));  // names the path itself
  PmStreamDecoder decoder;
  Status status = decoder.feed(bytes.data(), bytes.size());
  if (status) status = decoder.finish();
  if (!status) return status.with_context(path);

  PmFile out;
  out.path = path;
  out.file_bytes = bytes.size();
  out.complete = decoder.complete();
  out.chunks = decoder.chunks();
  // VSPL events and VSPL chunk spans come in the same (stream) order.
  std::vector<uint64_t> vspl_ends;
  for (const ChunkSpan& c : out.chunks) {
    if (c.type == kChunkVspl) vspl_ends.push_back(c.offset + c.size);
    if (c.type == kChunkBase) {
      out.base_end_offset = c.offset + c.size;
      // The decoder accepted the chunk, so its payload has at least the encoding byte.
      out.base_encoding = bytes[c.offset + kChunkPrefixSize];
    }
  }
  while (std::optional<PmEvent> event = decoder.next_event()) {
    if (const PmHeader* h = std::get_if<PmHeader>(&*event)) {
      out.header = *h;
      out.pm.quantizer = h->quantizer;
      out.pm.base_error = h->base_error;
      out.pm.base_error_model = h->base_error_model;
    } else if (QuantizedMesh* base = std::get_if<QuantizedMesh>(&*event)) {
      out.pm.base = std::move(*base);
    } else if (VsplitBatch* batch = std::get_if<VsplitBatch>(&*event)) {
      BatchSummary b;
      b.first_index = batch->first_index;
      b.count = uint32_t(batch->vsplits.size());
      b.vertices_after = batch->vertices_after;
      b.faces_after = batch->faces_after;
      b.error_after = batch->error_after;
      b.error_model_after = batch->error_model_after;
      const size_t k = out.batches.size();
      if (k >= vspl_ends.size()) {
        return Status::internal(path + ": more VSPL events than VSPL chunks");
      }
      b.end_offset = vspl_ends[k];
      out.batches.push_back(b);
      out.pm.vsplits.insert(out.pm.vsplits.end(), batch->vsplits.begin(), batch->vsplits.end());
    }
  }
  return out;
}

}  // namespace pm::cli
