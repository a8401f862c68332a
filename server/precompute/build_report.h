// What pmstream-build prints: the human summary and the --json object.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/peak_rss.h"  // peak_rss_bytes(), for the peak_memory_bytes argument
#include "server/precompute/build_args.h"
#include "server/precompute/precompute.h"

namespace pm {

// Whether the build simplified much less than asked, and why, from the counts of the report.
// The rule: the builder stopped above the faces asked for (report.base_faces_asked) at more
// than kPoorBaseMinFaces faces, and the base mesh keeps more than kPoorBaseShare of the
// cleaned faces or more than kPoorBaseTargetRatio times the faces asked for. (The automatic
// target is at most a quarter of the faces, so a base above that share is above any target it
// picks; a base 8 times the target takes 8 times the bytes before a client shows anything; a
// base of at most 128 faces, the automatic minimum, costs little whatever the input.) Each
// cause is named only when its counts explain at least a quarter of the base mesh's faces, or
// (zero-area faces, non-manifold input) when the refusals it leads to are there.
struct SimplificationCheck {
  bool poor = false;
  std::string summary;                // "the base mesh keeps 2000 of 6000 faces (33 %, ...): ..."
  std::string refused;                // "refused collapses: 6396 ..., 123 ..." (may be empty)
  std::string hint;                   // what may help (may be empty)
  std::vector<std::string> causes;    // the causes named, as keys (see build_report_json)
};
inline constexpr double kPoorBaseShare = 0.25;
inline constexpr uint32_t kPoorBaseMinFaces = 128;
inline constexpr uint32_t kPoorBaseTargetRatio = 8;
SimplificationCheck check_simplification(const PrecomputeReport& report, int bits);

// The multi-line human summary (ends with a newline). When check_simplification finds the
// build poor, it ends with "warning: <summary>" and the refused and hint lines.
std::string format_build_summary(const BuildArgs& args, const PrecomputeReport& report,
                                 uint64_t peak_memory_bytes);

// The --json object. Keys: input, output, input_vertices, input_faces, cleaned_vertices,
// cleaned_faces, clean {welded_vertices, ...}, options {bits, base_faces (asked of the
// builder), base_faces_auto, metric, mode,
// base_encoding}, base_vertices, base_faces, base_encoding, base_chunk_bytes, vsplits,
// full_vertices, full_faces, batches, collapses, rejected_link, rejected_geometry, base_error,
// base_error_model, quantization_step, finest_checksum, bytes, bytes_per_vsplit, seconds,
// stage_seconds {...}, peak_memory_bytes, and the counts that explain a poor build:
// rejected {border, common_neighbour, wing, valence, degenerate, foldover, needle},
// components {count, closed, closed_at_minimum, open_at_minimum, unsimplified,
// unsimplified_faces, small, small_faces}, zero_area_faces, base_face_share (base / cleaned
// faces), poor_simplification (check_simplification), warning (its summary, "" when not poor),
// warning_causes (keys: components_at_minimum, components, small_components,
// unsimplified_components, zero_area_faces, non_manifold_input), warning_hint.
nlohmann::json build_report_json(const BuildArgs& args, const PrecomputeReport& report,
                                 uint64_t peak_memory_bytes);

}  // namespace pm
