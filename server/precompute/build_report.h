// What pmstream-build prints: the human summary and the --json object.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "common/peak_rss.h"  // peak_rss_bytes(), for the peak_memory_bytes argument
#include "server/precompute/build_args.h"
#include "server/precompute/precompute.h"

namespace pm {

// The multi-line human summary (ends with a newline).
std::string format_build_summary(const BuildArgs& args, const PrecomputeReport& report,
                                 uint64_t peak_memory_bytes);

// The --json object. Keys: input, output, input_vertices, input_faces, cleaned_vertices,
// cleaned_faces, clean {welded_vertices, ...}, options {bits, base_faces (asked of the
// builder), base_faces_auto, metric, mode,
// base_encoding}, base_vertices, base_faces, base_encoding, base_chunk_bytes, vsplits,
// full_vertices, full_faces, batches, collapses, rejected_link, rejected_geometry, base_error,
// base_error_model, quantization_step, finest_checksum, bytes, bytes_per_vsplit, seconds,
// stage_seconds {...}, peak_memory_bytes.
nlohmann::json build_report_json(const BuildArgs& args, const PrecomputeReport& report,
                                 uint64_t peak_memory_bytes);

}  // namespace pm
