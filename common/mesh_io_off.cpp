// OFF reader (Geomview's Object File Format, as the Princeton Shape Benchmark, ModelNet, CGAL and
// Geomview write it), ASCII and binary.
//
//   [ST][C][N][n]OFF      header keyword, optional: a file may begin with the counts
//   [Ndim]                only after nOFF; must be 3
//   NVertices NFaces [NEdges]
//   x y z [normal, colour, texture coordinates ...]            NVertices lines
//   n i0 i1 ... i(n-1) [colour ...]                            NFaces lines
//
// The counts may sit on the keyword's line, or be glued to it: ModelNet writes "OFF490 518 0".
// The edge count is ignored, as is anything after x y z on a vertex line and after the n indices
// on a face line. Indices are 0-based; polygons are fan-triangulated, as in the OBJ reader. A `#`
// starts a comment to the end of its line; blank lines may come anywhere. Each vertex and each
// face is one line. 4OFF (homogeneous 4D vertices) and nOFF with a dimension other than 3 are
// refused as unsupported. The counts are checked against the bytes left before anything is
// allocated: a vertex line takes at least 6 bytes ("0 0 0\n"), a face line 8. Lines may end in
// "\n", "\r\n" or a lone "\r"; a UTF-8 byte order mark is skipped.
//
// Binary ("[ST][C][N]OFF BINARY", then a line end): big-endian 32-bit values, as Geomview writes
// them. int32 NVertices NFaces NEdges; per vertex float32 x y z, then 3 normal floats (N),
// 4 colour floats (C) and 2 texture floats (ST), skipped; per face int32 n, n int32 indices,
// int32 NColours (0 to 4) and that many colour floats, skipped. nOFF BINARY is refused.
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>

#include "common/mesh_io_internal.h"
#include "common/mesh_io_text.h"

namespace pm::mesh_io {
namespace {

constexpr uint64_t kMinVertexLineBytes = 6;  // "0 0 0\n"
constexpr uint64_t kMinFaceLineBytes = 8;    // "3 0 1 2\n"

// The line-oriented view of an OFF file over TextCursor: tokens with comments cut off, and a
// token taken from the header keyword (ModelNet's glued count) handed out before the next one.
class OffCursor {
 public:
  explicit OffCursor(std::string_view text) : cur_(text) {}

  // Next token on the current line, or "" at its end or at a `#`.
  std::string_view token() {
    if (!pending_.empty()) return std::exchange(pending_, std::string_view());
    if (in_comment_) return {};
    std::string_view t = cur_.token();
    const size_t hash = t.find('#');
    if (hash != std::string_view::npos) {
      in_comment_ = true;
      t = t.substr(0, hash);
    }
    return t;
  }

  // First token of the next line that holds one, from the current line on (blank and comment
  // lines are skipped), or "" at the end of the text. line() is then that token's line.
  std::string_view first_token() {
    for (;;) {
      const std::string_view t = token();
      if (!t.empty()) {
        last_line_ = cur_.line();
        return t;
      }
      if (cur_.at_end()) return {};
      next_line();
    }
  }

  // Next token, on this line or a later one (the header's counts may be split across lines).
  std::string_view token_any_line() {
    const std::string_view t = token();
    if (!t.empty()) return t;
    next_line();
    return first_token();
  }

  void next_line() {
    cur_.next_line();
    in_comment_ = false;
  }
  void push_back(std::string_view t) { pending_ = t; }

  // "line N", N the line of the last record or header token found (not the line after it, where
  // the cursor sits at the end of a file that ends in a line end).
  std::string where() const { return "line " + std::to_string(last_line_); }
  uint64_t bytes_left(std::string_view text) const { return text.size() - cur_.offset(); }
  size_t offset() const { return cur_.offset(); }

 private:
  TextCursor cur_;
  std::string_view pending_;
  bool in_comment_ = false;
  size_t last_line_ = 1;
};

// Parses a count of the header; false if it is not a non-negative integer.
bool parse_count(std::string_view t, uint64_t* out) {
  return !t.empty() && t[0] != '-' && parse_number(t, out);
}

// What the header keyword says beyond "OFF".
struct OffKeyword {
  bool binary = false;
  uint32_t extra_vertex_floats = 0;  // normal (N), colour (C), texture (ST): binary records only
  std::string_view prefix;           // the letters before "OFF"
};

// What the keyword says the vertices hold besides their positions (Mesh::ignored).
void note_vertex_data(const OffKeyword& keyword, Mesh* mesh) {
  if (keyword.prefix.find('N') != std::string_view::npos) note_ignored(mesh, "normals");
  if (keyword.prefix.find('C') != std::string_view::npos) note_ignored(mesh, "colors");
  if (keyword.prefix.find("ST") != std::string_view::npos) note_ignored(mesh, "texture coordinates");
}

// Reads the header keyword if there is one, and leaves the cursor before the first count (for
// a binary file: at the start of the line after the keyword, where the binary data begins).
Status parse_keyword(OffCursor& cur, OffKeyword* keyword) {
  const std::string_view first = cur.first_token();
  if (first.empty()) {
    return Status::parse_error("the file has no OFF header (only blanks or comments)");
  }
  const size_t off = first.find("OFF");
  if (off == std::string_view::npos) {
    uint64_t count = 0;
    // No keyword (Geomview makes it optional): the file begins with the vertex count.
    if (parse_count(first, &count)) {
      cur.push_back(first);
      return Status::ok();
    }
    return Status::parse_error(cur.where() + ": not an OFF file: it begins with " + quote(first) +
                               ", not 'OFF'");
  }
  const std::string_view prefix = first.substr(0, off);
  keyword->prefix = prefix;
  bool dimension = false;
  for (size_t i = 0; i < prefix.size(); ++i) {
    const char c = prefix[i];
    if (std::string_view("STCN4n").find(c) == std::string_view::npos ||
        prefix.find(c, i + 1) != std::string_view::npos) {
      return Status::parse_error(cur.where() + ": unknown OFF header keyword " + quote(first));
    }
    if (c == '4') {
      return Status::unsupported(cur.where() + ": " + quote(first) +
                                 ": 4D homogeneous vertices (4OFF) are not supported");
    }
    dimension |= c == 'n';
  }
  keyword->extra_vertex_floats = (prefix.find('N') != std::string_view::npos ? 3 : 0) +
                                 (prefix.find('C') != std::string_view::npos ? 4 : 0) +
                                 (prefix.find("ST") != std::string_view::npos ? 2 : 0);
  // What follows the keyword on its line: BINARY, or (glued or not) the first number.
  std::string_view rest = first.substr(off + 3);
  if (rest.empty()) rest = cur.token();
  if (rest == "BINARY") {
    if (dimension) {
      return Status::unsupported(cur.where() + ": binary nOFF files are not supported");
    }
    keyword->binary = true;
    cur.next_line();
    return Status::ok();
  }
  cur.push_back(rest);
  if (dimension) {
    const std::string_view t = cur.token_any_line();
    uint64_t dim = 0;
    if (!parse_count(t, &dim)) {
      return Status::parse_error(cur.where() + ": bad nOFF dimension " + quote(t));
    }
    if (dim != 3) {
      return Status::unsupported(cur.where() + ": nOFF with " + std::to_string(dim) +
                                 "-dimensional vertices is not supported (only 3)");
    }
  }
  return Status::ok();
}


Status index_out_of_range(const std::string& where, uint64_t face, int64_t index,
                          uint64_t vertex_count) {
  return Status::parse_error(where + ": face " + std::to_string(face) +
                             " has out-of-range vertex index " + std::to_string(index) + " (" +
                             std::to_string(vertex_count) + " vertices)");
}

// Big-endian 32-bit values from data[pos...], each read checked against the end.
class BinaryCursor {
 public:
  BinaryCursor(std::string_view data, size_t pos) : data_(data), pos_(pos) {}
  bool u32(uint32_t* out) {
    if (data_.size() - pos_ < 4) return false;
    const auto* b = reinterpret_cast<const unsigned char*>(data_.data() + pos_);
    *out = uint32_t(b[0]) << 24 | uint32_t(b[1]) << 16 | uint32_t(b[2]) << 8 | uint32_t(b[3]);
    pos_ += 4;
    return true;
  }
  bool i32(int32_t* out) {
    uint32_t u = 0;
    if (!u32(&u)) return false;
    *out = int32_t(u);
    return true;
  }
  bool f32(float* out) {
    uint32_t u = 0;
    if (!u32(&u)) return false;
    std::memcpy(out, &u, 4);
    return true;
  }
  bool skip_words(uint64_t n) {
    if (n > (data_.size() - pos_) / 4) return false;
    pos_ += 4 * n;
    return true;
  }
  uint64_t left() const { return data_.size() - pos_; }
  std::string where() const { return "byte " + std::to_string(pos_); }

 private:
  std::string_view data_;
  size_t pos_;
};

Result<Mesh> parse_off_binary(std::string_view data, size_t start, const OffKeyword& keyword) {
  BinaryCursor cur(data, start);
  int32_t counts[3];
  const char* const kWhat[3] = {"vertex", "face", "edge"};
  for (int i = 0; i < 3; ++i) {
    const std::string where = cur.where();
    if (!cur.i32(&counts[i])) {
      return Status::truncated(where + ": the binary OFF header ends before its " + kWhat[i] +
                               " count");
    }
    if (counts[i] < 0) {
      return Status::parse_error(where + ": negative " + std::string(kWhat[i]) + " count " +
                                 std::to_string(counts[i]));
    }
  }
  const uint64_t vertex_count = uint64_t(counts[0]), face_count = uint64_t(counts[1]);
  const uint64_t vertex_words = 3 + keyword.extra_vertex_floats;
  constexpr uint64_t kMinFaceWords = 5;  // n, 3 indices, the colour count
  // Checked against the bytes left before anything is allocated.
  const uint64_t words = cur.left() / 4;
  if (vertex_count > words / vertex_words ||
      face_count > (words - vertex_count * vertex_words) / kMinFaceWords) {
    return Status::truncated(
        "the binary OFF header claims " + std::to_string(vertex_count) + " vertices and " +
        std::to_string(face_count) + " faces, which take at least " +
        std::to_string(4 * vertex_words) + " and " + std::to_string(4 * kMinFaceWords) +
        " bytes each, but only " + std::to_string(cur.left()) + " bytes are left (truncated file?)");
  }
  Mesh mesh;
  mesh.positions.resize(3 * vertex_count);
  for (uint64_t v = 0; v < vertex_count; ++v) {
    for (int c = 0; c < 3; ++c) {
      float x = 0;
      cur.f32(&x);  // (in the bytes checked above)
      mesh.positions[3 * v + c] = x;
    }
    cur.skip_words(keyword.extra_vertex_floats);
  }
  mesh.indices.reserve(3 * face_count);
  for (uint64_t f = 0; f < face_count; ++f) {
    const std::string where = cur.where();
    int32_t corners = 0;
    if (!cur.i32(&corners)) {
      return Status::truncated(where + ": the file ends after " + std::to_string(f) + " of the " +
                               std::to_string(face_count) +
                               " faces that the header claims (truncated file?)");
    }
    if (corners < 3) {
      return Status::parse_error(where + ": face " + std::to_string(f) + " has " +
                                 std::to_string(corners) + " vertices, needs at least 3");
    }
    if (uint64_t(corners) + 1 > cur.left() / 4) {
      return Status::truncated(where + ": face " + std::to_string(f) + " claims " +
                               std::to_string(corners) + " vertices, more than the bytes left");
    }
    FanTriangulator fan(&mesh.indices);
    for (int32_t k = 0; k < corners; ++k) {
      int32_t index = 0;
      cur.i32(&index);  // (in the bytes checked above)
      if (!is_vertex_index(index, vertex_count)) {
        return index_out_of_range(where, f, index, vertex_count);
      }
      fan.add(uint64_t(k), uint32_t(index));
    }
    int32_t colours = 0;
    cur.i32(&colours);  // (in the bytes checked above)
    if (colours < 0 || colours > 4 || !cur.skip_words(uint64_t(colours))) {
      return Status::parse_error(where + ": face " + std::to_string(f) + " has a bad colour count " +
                                 std::to_string(colours) + " (0 to 4, and the floats must follow)");
    }
  }
  return mesh;
}

}  // namespace

Result<Mesh> parse_off(std::string_view data) {
  if (data.substr(0, 3) == "\xEF\xBB\xBF") data.remove_prefix(3);
  OffCursor cur(data);
  OffKeyword keyword;
  PM_RETURN_IF_ERROR(parse_keyword(cur, &keyword));
  if (keyword.binary) {
    Result<Mesh> mesh = parse_off_binary(data, cur.offset(), keyword);
    if (mesh) note_vertex_data(keyword, &*mesh);
    return mesh;
  }

  // The counts; the edge count, or anything else after the face count, is ignored.
  uint64_t counts[2];
  const char* const kWhat[2] = {"vertex", "face"};
  for (int i = 0; i < 2; ++i) {
    const std::string_view t = cur.token_any_line();
    if (t.empty()) {
      return Status::truncated(cur.where() + ": the OFF header ends before its " + kWhat[i] +
                               " count");
    }
    if (!parse_count(t, &counts[i])) {
      return Status::parse_error(cur.where() + ": bad " + kWhat[i] + " count " + quote(t));
    }
  }
  const uint64_t vertex_count = counts[0], face_count = counts[1];
  const std::string header_line = cur.where();
  cur.next_line();
  if (vertex_count > UINT32_MAX) {
    return Status::unsupported(header_line + ": the header claims " +
                               std::to_string(vertex_count) + " vertices, more than 2^32-1");
  }
  // +1: the last line may end the file without a line end.
  const uint64_t left = cur.bytes_left(data) + 1;
  if (vertex_count > left / kMinVertexLineBytes ||
      face_count > (left - vertex_count * kMinVertexLineBytes) / kMinFaceLineBytes) {
    return Status::truncated(
        header_line + ": the header claims " + std::to_string(vertex_count) + " vertices and " +
        std::to_string(face_count) + " faces, which take at least " +
        std::to_string(kMinVertexLineBytes) + " and " + std::to_string(kMinFaceLineBytes) +
        " bytes each, but only " + std::to_string(left - 1) + " bytes are left (truncated file?)");
  }

  Mesh mesh;
  mesh.positions.resize(3 * vertex_count);
  for (uint64_t v = 0; v < vertex_count; ++v) {
    std::string_view t = cur.first_token();
    if (t.empty()) {
      return Status::truncated(cur.where() + ": the file ends after " + std::to_string(v) +
                               " of the " + std::to_string(vertex_count) +
                               " vertices that the header claims (truncated file?)");
    }
    for (int c = 0; c < 3; ++c, t = cur.token()) {
      if (t.empty()) {
        return Status::parse_error(cur.where() + ": vertex " + std::to_string(v) + " has " +
                                   std::to_string(c) + " coordinates, needs 3");
      }
      if (!parse_number(t, &mesh.positions[3 * v + c])) {
        return Status::parse_error(cur.where() + ": bad coordinate " + quote(t) + " of vertex " +
                                   std::to_string(v));
      }
    }
    cur.next_line();  // normals, colours, texture coordinates
  }

  // Most faces are triangles; the count fits in the bytes left (checked above).
  mesh.indices.reserve(3 * face_count);
  for (uint64_t f = 0; f < face_count; ++f) {
    const std::string_view first = cur.first_token();
    if (first.empty()) {
      return Status::truncated(cur.where() + ": the file ends after " + std::to_string(f) +
                               " of the " + std::to_string(face_count) +
                               " faces that the header claims (truncated file?)");
    }
    uint64_t corners = 0;
    if (!parse_count(first, &corners)) {
      return Status::parse_error(cur.where() + ": bad vertex count " + quote(first) +
                                 " of face " + std::to_string(f));
    }
    if (corners < 3) {
      return Status::parse_error(cur.where() + ": face " + std::to_string(f) + " has " +
                                 std::to_string(corners) + " vertices, needs at least 3");
    }
    // Fan-triangulated as the OBJ reader does. The loop reads one token per corner, so a huge
    // corner count ends with the line.
    FanTriangulator fan(&mesh.indices);
    for (uint64_t k = 0; k < corners; ++k) {
      const std::string_view t = cur.token();
      if (t.empty()) {
        return Status::parse_error(cur.where() + ": face " + std::to_string(f) + " has " +
                                   std::to_string(k) + " of its " + std::to_string(corners) +
                                   " vertex indices");
      }
      int64_t index = 0;
      if (!parse_number(t, &index)) {
        return Status::parse_error(cur.where() + ": bad vertex index " + quote(t) + " in face " +
                                   std::to_string(f));
      }
      // In range here names the line; read_mesh()'s validate() checks again.
      if (!is_vertex_index(index, vertex_count)) {
        return index_out_of_range(cur.where(), f, index, vertex_count);
      }
      fan.add(k, uint32_t(index));
    }
    cur.next_line();  // face colour
  }
  note_vertex_data(keyword, &mesh);
  return mesh;
}

}  // namespace pm::mesh_io
