// One servable model: the bytes of a .pm file, validated once and indexed by stream unit, so a
// session sends slices of the shared buffer (no per-session copy) and the HTTP routes answer
// from the index without decoding anything.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "proto/pm_format.h"
#include "server/net/model_bytes.h"
#include "server/net/stream_image.h"

namespace pm {

// What a client has after a batch (the rate-distortion table of GET /v1/models/{id}).
struct BatchInfo {
  uint32_t vertices_after = 0;
  uint32_t faces_after = 0;
  float error_after = 0;
  float error_model_after = 0;
  uint64_t bytes_after = 0;  // stream bytes from the signature through this batch's chunk
};

// Stream units: the pieces a session sends, each a contiguous range of the file.
//   unit 0            signature + HEAD (and any optional chunk before BASE)
//   unit 1            BASE
//   unit 2 + k        VSPL batch k (and any optional chunk after it)
//   unit 2 + batches  DONE
struct Model {
  std::string id;
  std::string path;  // the .pm file the bytes came from
  ModelBytes bytes;  // the file's bytes, in a spool file or memfd where the kernel allows
  PmHeader header;
  std::vector<uint64_t> unit_begin;  // units() + 1 entries, the last one is bytes.size()
  std::vector<BatchInfo> batches;    // header.batch_count entries
  uint64_t largest_unit = 0;         // bytes of the largest unit
  uint32_t file_crc = 0;             // CRC-32C of the whole file, for the ETag
  // The oldest format 1.M whose decoders read these bytes (proto/pm_transcode.h); a client
  // asking for an older one gets a rewritten copy (ModelStore::acquire with a format).
  uint16_t minor_needed = 0;
  // The whole unshaped stream, framed (stream_image.h); null when the server did not ask for
  // one (index_model's image_frame_bytes) or the kernel has no file for it.
  std::shared_ptr<const StreamImage> image;
  std::string etag;                  // "\"<file crc hex>-<size hex>\""
  std::string hello_prefix;          // the hello's fields that are the model's (hello_text.h)

  uint32_t units() const { return uint32_t(unit_begin.size() - 1); }
  uint32_t batch_unit(uint32_t batch) const { return 2 + batch; }
  uint32_t done_unit() const { return 2 + header.batch_count; }
  const uint8_t* unit_data(uint32_t u) const { return bytes.data() + unit_begin[u]; }
  uint64_t unit_size(uint32_t u) const { return unit_begin[u + 1] - unit_begin[u]; }
};

// Validates `bytes` as a complete .pm stream (every check of PmStreamDecoder, plus the
// finest-LOD checksum when verify_checksum: all splits are applied once) and indexes it.
// Errors name `path` and say what is wrong, e.g. "m.pm: bad CRC in chunk VSPL at byte 812".
// With image_frame_bytes, the model also gets its stream image for that frame plan. The bytes
// (and the image) go to unlinked files in spool_dir where it can hold them (model_bytes.h).
Result<std::shared_ptr<const Model>> index_model(std::string id, std::string path,
                                                 std::vector<uint8_t> bytes,
                                                 bool verify_checksum = true,
                                                 std::optional<uint64_t> image_frame_bytes = {},
                                                 const std::string& spool_dir = {});

// Reads `path` and calls index_model.
Result<std::shared_ptr<const Model>> load_model(std::string id, const std::string& path,
                                                bool verify_checksum = true,
                                                std::optional<uint64_t> image_frame_bytes = {},
                                                const std::string& spool_dir = {});

}  // namespace pm
