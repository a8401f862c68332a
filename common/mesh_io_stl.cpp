// STL reader, binary and ASCII. STL stores each triangle with its own three corners, so the mesh
// is a triangle soup: vertex 3t..3t+2 belong to triangle t (the clean-up step welds them).
//
// Binary vs ASCII: many binary files also begin with "solid", so a file is binary when its size
// is exactly 84 + 50 * (triangle count in the header), when it begins with neither "solid" nor
// (as some writers do, leaving out the solid line) "facet", or when its first 84 bytes hold a NUL
// (text has none; a binary count below 2^24 does). A binary count of 0 followed by whole
// triangles (a writer that streams them and cannot seek back) is taken from the size. ASCII
// keywords are read in any case, after an optional UTF-8 byte order mark, and may be split
// across lines anywhere (or all sit on one line).
#include <algorithm>
#include <cctype>
#include <cstring>
#include <string>

#include "common/mesh_io_internal.h"
#include "common/mesh_io_text.h"

namespace pm::mesh_io {
namespace {

constexpr size_t kHeaderSize = 84;    // 80-byte comment + uint32 triangle count
constexpr size_t kTriangleSize = 50;  // normal, 3 corners (float32 x 12), uint16 attribute

uint32_t load_u32_le(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

float load_f32_le(const char* p) {
  const uint32_t bits = load_u32_le(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Some CAD exporters write the keywords in capitals.
bool is_keyword(std::string_view token, std::string_view keyword) {
  return token.size() == keyword.size() &&
         std::equal(token.begin(), token.end(), keyword.begin(), [](char a, char b) {
           return std::tolower(static_cast<unsigned char>(a)) == b;
         });
}

Result<Mesh> parse_binary_stl(std::string_view data) {
  if (data.size() < kHeaderSize) {
    return Status::truncated(std::string("binary STL is ") + std::to_string(data.size()) +
                             " bytes, shorter than its 84-byte header");
  }
  uint64_t count = load_u32_le(data.data() + 80);
  // Writers that stream the triangles leave the count at 0 when they cannot seek back to fill it
  // in; like admesh (PrusaSlicer), take the count from the size then, if whole triangles follow.
  if (count == 0 && data.size() > kHeaderSize && (data.size() - kHeaderSize) % kTriangleSize == 0)
    count = (data.size() - kHeaderSize) / kTriangleSize;
  // Check the count against the file size before allocating anything.
  if (count > (data.size() - kHeaderSize) / kTriangleSize) {
    return Status::truncated(std::string("binary STL header at byte 80 claims ") +
                             std::to_string(count) + " triangles (" +
                             std::to_string(kHeaderSize + count * kTriangleSize) +
                             " bytes) but the file has " + std::to_string(data.size()) + " bytes");
  }
  if (3 * count > UINT32_MAX) return Status::unsupported("more than 2^32-1 vertices");
  Mesh mesh;
  mesh.positions.resize(9 * count);
  mesh.indices.resize(3 * count);
  const char* p = data.data() + kHeaderSize;
  float* out = mesh.positions.data();
  for (uint64_t t = 0; t < count; ++t, p += kTriangleSize) {
    for (int i = 0; i < 9; ++i) *out++ = load_f32_le(p + 12 + 4 * i);  // skip the normal
  }
  for (uint32_t i = 0; i < 3 * count; ++i) mesh.indices[i] = i;
  return mesh;
}

// Skips the free-text name after `solid` or `endsolid`: the rest of its line, but no further
// than a keyword that may follow on the same line (files written as one line). Returns that
// keyword, or "" at the end of the line.
std::string_view skip_solid_name(TextCursor& cur) {
  for (std::string_view t = cur.token(); !t.empty(); t = cur.token()) {
    if (is_keyword(t, "facet") || is_keyword(t, "solid") || is_keyword(t, "endsolid")) return t;
  }
  return {};
}

// The ASCII grammar as a stream of tokens, not of lines: some exporters write the whole file on
// one line, others wrap anywhere. Only the solid names are bound to their line.
Result<Mesh> parse_ascii_stl(std::string_view data) {
  // Some writers pad the file with NULs (a fixed-size buffer written whole).
  while (!data.empty() && data.back() == '\0') data.remove_suffix(1);
  Mesh mesh;
  TextCursor cur(data);
  int corners = -1;  // corners of the current loop, -1 outside `outer loop`
  uint64_t facet = 0;
  uint32_t first = 0;
  bool in_facet = false;
  std::string_view next;  // a token read ahead, handled before reading another
  for (;;) {
    std::string_view keyword = next.empty() ? cur.token_any_line() : next;
    next = {};
    if (keyword.empty()) break;
    if (is_keyword(keyword, "solid") || is_keyword(keyword, "endsolid")) {
      next = skip_solid_name(cur);
    } else if (is_keyword(keyword, "facet")) {
      if (in_facet) return Status::parse_error(cur.line_prefix() + ": 'facet' inside a facet");
      in_facet = true;
      // The normal is not kept, so it is skipped unparsed: some writers put "nan" or
      // "1.#QNAN" there. It is optional, and ends early at `outer`.
      next = cur.token_any_line();
      if (is_keyword(next, "normal")) {
        next = {};
        for (int i = 0; i < 3 && next.empty(); ++i) {
          const std::string_view t = cur.token_any_line();
          if (is_keyword(t, "outer") || t.empty()) next = t;
        }
      }
    } else if (is_keyword(keyword, "outer")) {
      if (!in_facet || corners >= 0) {
        return Status::parse_error(cur.line_prefix() + ": 'outer loop' outside a facet");
      }
      corners = 0;
      next = cur.token_any_line();
      if (is_keyword(next, "loop")) next = {};
    } else if (is_keyword(keyword, "vertex")) {
      if (corners < 0) return Status::parse_error(cur.line_prefix() + ": 'vertex' outside a loop");
      float xyz[3];
      for (float& c : xyz) {
        const std::string_view t = cur.token_any_line();
        if (!parse_number(t, &c)) {
          return Status::parse_error(cur.line_prefix() + ": bad vertex coordinate " + quote(t));
        }
      }
      const uint64_t v = mesh.positions.size() / 3;
      if (v >= UINT32_MAX) return Status::unsupported("more than 2^32-1 vertices");
      mesh.positions.insert(mesh.positions.end(), xyz, xyz + 3);
      // Loops of more than three corners are not standard STL; fan-triangulate them anyway.
      if (corners == 0) first = uint32_t(v);
      if (corners >= 2)
        mesh.indices.insert(mesh.indices.end(), {first, uint32_t(v) - 1, uint32_t(v)});
      ++corners;
    } else if (is_keyword(keyword, "endloop")) {
      if (corners < 3) {
        return Status::parse_error(cur.line_prefix() + ": facet " + std::to_string(facet) +
                                   " has " + std::to_string(std::max(corners, 0)) +
                                   " vertices, needs at least 3");
      }
      corners = -1;
    } else if (is_keyword(keyword, "endfacet")) {
      if (!in_facet || corners >= 0) {
        return Status::parse_error(cur.line_prefix() + ": 'endfacet' without a closed loop");
      }
      in_facet = false;
      ++facet;
    } else {
      return Status::parse_error(cur.line_prefix() + ": unexpected " + quote(keyword) +
                                 " in ASCII STL");
    }
  }
  if (in_facet) {
    return Status::truncated(std::string("ASCII STL ends inside facet ") + std::to_string(facet) +
                             " (line " + std::to_string(cur.line()) + ")");
  }
  return mesh;
}

}  // namespace

Result<Mesh> parse_stl(std::string_view data) {
  std::string_view text = data;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const size_t start = text.find_first_not_of(" \t\r\n");
  const bool says_solid =
      start != std::string_view::npos && is_keyword(text.substr(start, 5), "solid");
  // Some writers leave out the `solid` line and begin with the first facet.
  const bool says_facet = start != std::string_view::npos &&
                          is_keyword(text.substr(start, 5), "facet") &&
                          text.size() > start + 5 &&
                          std::isspace(static_cast<unsigned char>(text[start + 5]));
  const bool binary_size_matches =
      data.size() >= kHeaderSize &&
      data.size() == kHeaderSize + uint64_t(load_u32_le(data.data() + 80)) * kTriangleSize;
  // A binary file that begins with "solid" but is cut short or padded would otherwise be read
  // as text, and its bytes reported as bad keywords (or as no faces at all).
  const bool has_nul = data.substr(0, kHeaderSize).find('\0') != std::string_view::npos;
  if ((!says_solid && !says_facet) || binary_size_matches || has_nul) return parse_binary_stl(data);
  return parse_ascii_stl(text);
}

}  // namespace pm::mesh_io
