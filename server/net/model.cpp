#include "server/net/model.h"

#include <algorithm>
#include <cstdio>
#include <variant>

#include "common/checksum.h"
#include "common/crc32c.h"
#include "proto/pm_file.h"
#include "proto/pm_transcode.h"
#include "server/net/hello_text.h"

namespace pm {

Result<std::shared_ptr<const Model>> index_model(std::string id, std::string path,
                                                 std::vector<uint8_t> bytes,
                                                 bool verify_checksum,
                                                 std::optional<uint64_t> image_frame_bytes,
                                                 const std::string& spool_dir) {
  PmStreamDecoder decoder;
  Status st = decoder.feed(bytes.data(), bytes.size());
  if (st) st = decoder.finish();
  if (!st) return st.with_context(path);
  if (!decoder.complete()) return Status::truncated(path + ": the stream has no DONE chunk");

  auto model = std::make_shared<Model>();
  model->header = *decoder.header();
  const PmHeader& h = model->header;
  model->batches.reserve(h.batch_count);

  // The batch table from the events.
  while (std::optional<PmEvent> e = decoder.next_event()) {
    if (auto* batch = std::get_if<VsplitBatch>(&*e)) {
      BatchInfo info;
      info.vertices_after = batch->vertices_after;
      info.faces_after = batch->faces_after;
      info.error_after = batch->error_after;
      info.error_model_after = batch->error_model_after;
      model->batches.push_back(info);
    }
  }
  if (verify_checksum) {
    // The decoder's own mesh has every split applied (it decodes the coded ones against it):
    // no second rebuild. Without one (a base or a raw split it could not take), say why.
    const LodMesh* finest = decoder.current_mesh();
    Result<uint32_t> sum = finest != nullptr ? Result<uint32_t>(mesh_checksum(finest->to_mesh()))
                                             : Result<uint32_t>(decoder.mesh_status());
    if (!sum) return sum.status().with_context(path + ": vertex splits do not apply");
    if (*sum != h.finest_checksum) {
      char msg[96];
      std::snprintf(msg, sizeof msg, ": finest mesh checksum %08x, header says %08x", *sum,
                    h.finest_checksum);
      return Status::corrupt(path + msg);
    }
  }

  // Units from the chunk spans: optional chunks stay with the unit before them.
  model->unit_begin.push_back(0);  // the signature starts unit 0
  uint32_t batch = 0;
  for (const ChunkSpan& c : decoder.chunks()) {
    if (c.type == kChunkBase || c.type == kChunkVspl || c.type == kChunkDone) {
      model->unit_begin.push_back(c.offset);
    }
    if (c.type == kChunkVspl) {
      model->batches[batch++].bytes_after = c.offset + c.size;
    }
  }
  model->unit_begin.push_back(bytes.size());
  if (model->units() != 3 + h.batch_count || batch != h.batch_count) {
    return Status::internal(path + ": chunk index does not match the header");
  }
  for (uint32_t u = 0; u < model->units(); ++u) {
    model->largest_unit = std::max(model->largest_unit, model->unit_size(u));
  }
  model->minor_needed = minor_needed(bytes.data(), decoder.chunks());
  model->file_crc = crc32c(bytes.data(), bytes.size());
  char etag[48];
  std::snprintf(etag, sizeof etag, "\"%08x-%llx\"", model->file_crc,
                static_cast<unsigned long long>(bytes.size()));
  model->etag = etag;
  model->id = std::move(id);
  model->path = std::move(path);
  model->bytes = ModelBytes::adopt(std::move(bytes), spool_dir);
  model->hello_prefix = hello_prefix(*model);
  if (image_frame_bytes) model->image = build_stream_image(model, *image_frame_bytes, spool_dir);
  return std::shared_ptr<const Model>(std::move(model));
}

Result<std::shared_ptr<const Model>> load_model(std::string id, const std::string& path,
                                                bool verify_checksum,
                                                std::optional<uint64_t> image_frame_bytes,
                                                const std::string& spool_dir) {
  PM_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, read_file(path));
  return index_model(std::move(id), path, std::move(bytes), verify_checksum, image_frame_bytes,
                     spool_dir);
}

}  // namespace pm
