// Rebuilding and writing one LOD of a progressive mesh, shared by `decode` (from a file) and
// `fetch` (from a stream), so both write byte-identical files for the same LOD.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "common/mesh.h"
#include "common/pm.h"
#include "common/status.h"

namespace pm::cli {

// The mesh after the first `vsplits` splits of pm (vsplits <= pm.vsplits.size()), applied one
// by one so that a bad split is reported by its index; errors are prefixed with `context`.
Result<QuantizedMesh> rebuild_lod(const ProgressiveMesh& pm, size_t vsplits,
                                  const std::string& context);

// kCorrupt, prefixed with `context`, if mesh_checksum(grid) differs from `expected`.
Status check_finest_checksum(const QuantizedMesh& grid, uint32_t expected,
                             const std::string& context);

// Writes `grid` in model units (pm's quantizer) as PLY or OBJ, by the extension of `path`.
// By value, as dequantize: a moved-in mesh gives its faces over instead of having them copied.
Status write_lod(QuantizedMesh grid, const ProgressiveMesh& pm, const std::string& path);

}  // namespace pm::cli
