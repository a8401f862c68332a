// Internal to mesh_io: the per-format parsers behind read_mesh(). Each takes the whole file in
// memory and returns a Mesh or a Status whose message says what and where (line number for
// text, byte offset for binary), without the file name; read_mesh() prefixes the path.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common/mesh.h"
#include "common/status.h"

namespace pm::mesh_io {

Result<Mesh> parse_obj(std::string_view data);
Result<Mesh> parse_ply(std::string_view data);
Result<Mesh> parse_stl(std::string_view data);
Result<Mesh> parse_off(std::string_view data);
// base_dir resolves relative buffer URIs of a .gltf; is_glb selects the binary container.
Result<Mesh> parse_gltf(std::string_view data, bool is_glb, const std::string& base_dir);

// Reads a whole file; the error names only the problem (e.g. "cannot open: No such file").
Result<std::string> read_file(const std::string& path);

}  // namespace pm::mesh_io
