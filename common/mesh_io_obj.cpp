// Wavefront OBJ reader: `v` and `f` only. Face corners may be `v`, `v/vt`, `v//vn` or `v/vt/vn`;
// indices are 1-based, or negative to count back from the last vertex read. Polygons are
// fan-triangulated. Other statements (vt, vn, g, o, s, usemtl, l, p, ...) are ignored, and
// what they held is noted in Mesh::ignored (texture coordinates, normals, vertex colours,
// materials). A `\`
// at the end of a line continues the statement on the next line; a `#` starts a comment, also
// after the corners of a face; a UTF-8 byte order mark is skipped. Lines may end in "\n",
// "\r\n" or a lone "\r".
#include <string>
#include <vector>

#include "common/mesh_io_internal.h"
#include "common/mesh_io_text.h"

namespace pm::mesh_io {
namespace {

// A positive index to a vertex not yet read; legal if the vertex comes later in the file.
struct ForwardRef {
  size_t line;
  uint64_t face;
  int64_t index;
};

}  // namespace

Result<Mesh> parse_obj(std::string_view data) {
  Mesh mesh;
  std::vector<ForwardRef> forward_refs;  // rare: almost every file defines vertices first
  uint64_t face = 0;
  bool uvs = false, normals = false, colors = false, materials = false;
  // Some Windows tools write a byte order mark; read as part of the first keyword, it would
  // drop the first vertex and shift every index after it.
  if (data.substr(0, 3) == "\xEF\xBB\xBF") data.remove_prefix(3);
  TextCursor cur(data, 1, /*line_continuation=*/true);
  for (; !cur.at_end(); cur.next_line()) {
    const std::string_view keyword = cur.token();
    if (keyword == "v") {
      float xyz[3];
      for (float& c : xyz) {
        const std::string_view t = cur.token();
        if (!parse_number(t, &c)) {
          return Status::parse_error(cur.line_prefix() + ": bad vertex coordinate " + quote(t));
        }
      }
      mesh.positions.insert(mesh.positions.end(), xyz, xyz + 3);
      // A w may follow, or a colour (x y z r g b, as MeshLab and ZBrush write).
      if (!colors) {
        cur.token();
        colors = !cur.token().empty();
      }
      if (mesh.positions.size() / 3 > UINT32_MAX) {
        return Status::unsupported(cur.line_prefix() + ": more than 2^32-1 vertices");
      }
    } else if (keyword == "f") {
      const int64_t vertex_count = int64_t(mesh.positions.size() / 3);
      FanTriangulator fan(&mesh.indices);
      int corners = 0;
      for (std::string_view t = cur.token(); !t.empty(); t = cur.token(), ++corners) {
        if (t[0] == '#') break;  // a comment after the corners, as some exporters write
        // Only the position index matters; the vt/vn parts after '/' are skipped.
        const size_t slash = t.find('/');
        int64_t index = 0;
        if (!parse_number(t.substr(0, slash), &index) || index == 0) {
          return Status::parse_error(cur.line_prefix() + ": bad face vertex " + quote(t) +
                                     " in face " + std::to_string(face));
        }
        const int64_t v = index > 0 ? index - 1 : vertex_count + index;
        if (v < 0 || v > int64_t(UINT32_MAX) - 1) {
          return Status::parse_error(cur.line_prefix() + ": face " + std::to_string(face) +
                                     " has out-of-range vertex index " + std::to_string(index) +
                                     " (" + std::to_string(vertex_count) +
                                     " vertices read so far)");
        }
        if (v >= vertex_count) forward_refs.push_back({cur.line(), face, index});
        fan.add(uint64_t(corners), uint32_t(v));
      }
      if (corners < 3) {
        return Status::parse_error(cur.line_prefix() + ": face " + std::to_string(face) + " has " +
                                   std::to_string(corners) + " vertices, needs at least 3");
      }
      ++face;
    } else if (keyword == "vt") {
      uvs = true;
    } else if (keyword == "vn") {
      normals = true;
    } else if (keyword == "usemtl" || keyword == "mtllib") {
      materials = true;
    }
  }
  if (uvs) note_ignored(&mesh, "texture coordinates");
  if (normals) note_ignored(&mesh, "normals");
  if (colors) note_ignored(&mesh, "colors");
  if (materials) note_ignored(&mesh, "materials");
  const uint64_t vertex_count = mesh.positions.size() / 3;
  for (const ForwardRef& ref : forward_refs) {
    if (uint64_t(ref.index) > vertex_count) {
      return Status::parse_error(std::string("line ") + std::to_string(ref.line) + ": face " +
                                 std::to_string(ref.face) + " has out-of-range vertex index " +
                                 std::to_string(ref.index) + " (the file has " +
                                 std::to_string(vertex_count) + " vertices)");
    }
  }
  return mesh;
}

}  // namespace pm::mesh_io
