// Reading and writing mesh files: OBJ, PLY (ASCII and binary), STL (ASCII and binary), OFF
// (ASCII), glTF/GLB.
// Polygons are fan-triangulated. Only positions and faces are kept.
#pragma once

#include <string>

#include "common/mesh.h"
#include "common/status.h"

namespace pm {

// Reads a mesh, choosing the format by the file extension (case-insensitive): .obj, .ply, .stl,
// .off, .gltf, .glb. Errors name the file and the problem (missing file, unknown format, truncated
// data, out-of-range index, NaN/Inf coordinate of a vertex that a face uses, no faces, empty
// file). Vertices no face uses may hold anything; clean_mesh drops them.
Result<Mesh> read_mesh(const std::string& path);

// Writes binary little-endian PLY (.ply) or OBJ (.obj), by extension.
Status write_mesh(const std::string& path, const Mesh& mesh);

}  // namespace pm
