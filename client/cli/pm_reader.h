// Reads a .pm file for the client tools: the progressive mesh plus what `info` reports about
// the stream (chunk spans, per-batch counts and errors).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "client/lib/lod_select.h"
#include "common/pm.h"
#include "common/status.h"
#include "proto/pm_file.h"
#include "proto/pm_format.h"

namespace pm::cli {

// One VSPL chunk as received.
struct BatchSummary {
  uint32_t first_index = 0;     // global index of its first vsplit
  uint32_t count = 0;           // vsplits in it
  uint32_t vertices_after = 0;  // counts and errors of the LOD once it is applied
  uint32_t faces_after = 0;
  float error_after = 0;
  float error_model_after = 0;
  uint64_t end_offset = 0;  // stream bytes up to the end of this chunk
};

struct PmFile {
  std::string path;
  uint64_t file_bytes = 0;
  PmHeader header;
  ProgressiveMesh pm;                 // base mesh plus every vsplit received (if kept)
  uint32_t vsplits_received = 0;      // kept in pm.vsplits or not
  std::vector<BatchSummary> batches;  // in stream order
  std::vector<ChunkSpan> chunks;      // every complete chunk, in stream order
  uint64_t base_end_offset = 0;       // stream bytes up to the end of the BASE chunk
  uint8_t base_encoding = 0;          // BASE payload encoding id (kBaseEncodingRaw, ...)
  bool complete = false;              // DONE seen: pm holds all header.vsplit_count splits
  bool stopped = false;               // read_pm_file stopped at its target, before the end
  // The mesh after every split received, as the decoder tracked it (empty if it could not;
  // PmStreamDecoder::current_mesh), so that the finest LOD needs no second pass of the splits.
  std::optional<QuantizedMesh> last_mesh;
};

// Reads and decodes a file with PmStreamDecoder. A file that ends on a chunk boundary after
// BASE is a valid partial PM (complete == false); any other damage (bad CRC, truncated chunk,
// bad counts, unknown version) is an error that names the file, says what and at which byte.
// With a target other than kAll, reading stops (stopped == true) once a batch has been decoded
// past which the target's LOD cannot lie: later bytes are neither decoded nor checked.
// Without keep_splits, pm.vsplits stays empty (the records go once applied): for a caller that
// only wants last_mesh, a third less memory on large meshes.
Result<PmFile> read_pm_file(const std::string& path, const LodTarget& stop_at = {},
                            bool keep_splits = true);

}  // namespace pm::cli
