#include "client/cli/lod_writer.h"

#include <cstdio>
#include <utility>

#include "common/checksum.h"
#include "common/lod_mesh.h"
#include "common/mesh_io.h"
#include "common/quantize.h"

namespace pm::cli {

Result<QuantizedMesh> rebuild_lod(const ProgressiveMesh& pm, size_t vsplits,
                                  const std::string& context) {
  LodMesh lod;
  if (Status s = lod.reset(pm.base); !s) return s.with_context(context + ": base mesh");
  for (size_t i = 0; i < vsplits; ++i) {
    if (Status s = lod.refine(pm.vsplits[i]); !s) {
      return s.with_context(context + ": vertex split " + std::to_string(i));
    }
  }
  return lod.to_mesh();
}

Status check_finest_checksum(const QuantizedMesh& grid, uint32_t expected,
                             const std::string& context) {
  const uint32_t got = mesh_checksum(grid);
  if (got == expected) return Status::ok();
  char msg[160];
  std::snprintf(msg, sizeof(msg),
                "checksum mismatch: the rebuilt finest LOD has 0x%08x, the header says 0x%08x",
                unsigned(got), unsigned(expected));
  return Status::corrupt(msg).with_context(context);
}

Status write_lod(QuantizedMesh grid, const ProgressiveMesh& pm, const std::string& path) {
  return write_mesh(path, dequantize(std::move(grid), pm.quantizer));
}

}  // namespace pm::cli
