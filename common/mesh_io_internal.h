// Internal to mesh_io: the per-format parsers behind read_mesh(). Each takes the whole file in
// memory and returns a Mesh or a Status whose message says what and where (line number for
// text, byte offset for binary), without the file name; read_mesh() prefixes the path.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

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

// The kind of data an attribute of a vertex or face holds, from its usual names (PLY
// properties, glTF attributes): "normals", "texture coordinates", "colors", or "" if the name
// is none of those.
std::string attribute_kind(std::string_view name);

// Adds `what` to mesh->ignored (read_mesh sorts the list, drops repeats and bounds it).
inline void note_ignored(Mesh* mesh, std::string what) { mesh->ignored.push_back(std::move(what)); }

// True if `index` names one of `vertex_count` vertices.
inline bool is_vertex_index(int64_t index, uint64_t vertex_count) {
  return index >= 0 && uint64_t(index) < vertex_count;
}

// Fan triangulation of a polygon read corner by corner, the way every reader here splits
// polygons: corner k >= 2 adds the triangle (corner 0, corner k-1, corner k). The caller checks
// the indices.
class FanTriangulator {
 public:
  explicit FanTriangulator(std::vector<uint32_t>* indices) : indices_(indices) {}
  void add(uint64_t k, uint32_t v) {
    if (k == 0) {
      first_ = v;
    } else if (k >= 2) {
      indices_->insert(indices_->end(), {first_, prev_, v});
    }
    prev_ = v;
  }

 private:
  std::vector<uint32_t>* indices_;
  uint32_t first_ = 0, prev_ = 0;
};

}  // namespace pm::mesh_io
