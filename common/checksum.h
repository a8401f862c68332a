// Whole-mesh checksums. The .pm header stores mesh_checksum() of the finest LOD, so a client
// that has applied every vertex split can prove it rebuilt exactly the mesh that was encoded.
#pragma once

#include <cstdint>

#include "common/mesh.h"
#include "common/pm.h"
#include "common/status.h"

namespace pm {

// CRC-32C (see crc32c.h) over the positions as int32 little-endian (x0 y0 z0 x1 ...), then the
// indices as uint32 little-endian, with no separator or counts: the same bytes as the raw BASE
// payload arrays. Independent of the host byte order.
uint32_t mesh_checksum(const QuantizedMesh& mesh);

// mesh_checksum() of the mesh after all of pm's vertex splits, rebuilt with extract_lod()
// (lod_mesh.h). Fails if a split cannot be applied.
Result<uint32_t> finest_lod_checksum(const ProgressiveMesh& pm);

}  // namespace pm
