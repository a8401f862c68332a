// PLY reader: ASCII, binary_little_endian and binary_big_endian.
//
// Keeps `x y z` (any scalar type) of the `vertex` element and the `vertex_indices` (or
// `vertex_index`) list of the `face` element and of the `tristrips` element (triangle strips
// separated by -1, as in the Stanford scans); every other property and element is skipped by
// its declared layout. Every count in the header is checked against the bytes left before
// anything is allocated, so a 1 KB file that claims 2^31 vertices is an error, not an
// allocation. Polygons are fan-triangulated; faces with fewer than 3 vertices are an error.
#include <bit>
#include <cstring>
#include <string>
#include <vector>

#include "common/mesh_io_internal.h"
#include "common/mesh_io_text.h"

namespace pm::mesh_io {
namespace {

enum class PlyType : uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};
enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

constexpr uint32_t type_size(PlyType t) {
  constexpr uint32_t kSizes[] = {1, 1, 2, 2, 4, 4, 4, 8};
  return kSizes[int(t)];
}

bool parse_type(std::string_view s, PlyType* out) {
  struct Name {
    std::string_view name;
    PlyType type;
  };
  static constexpr Name kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const Name& n : kNames) {
    if (n.name == s) {
      *out = n.type;
      return true;
    }
  }
  return false;
}

bool is_integer(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the value type (of the items, for a list)
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t body_offset = 0;  // first byte after end_header
  size_t body_line = 0;    // line number of that byte (ASCII)
};

// The line end after the magic "ply" (blanks allowed before it): "\n", "\r\n" or "\r" (the
// original PLY description ends header lines with a carriage return), or "" if there is none.
std::string_view magic_line_end(std::string_view data) {
  if (data.substr(0, 3) != "ply") return {};
  const size_t end = data.find_first_not_of(" \t", 3);
  if (end == std::string_view::npos) return {};
  if (data.substr(end, 2) == "\r\n") return data.substr(end, 2);
  if (data[end] == '\n' || data[end] == '\r') return data.substr(end, 1);
  return {};
}

Result<PlyHeader> parse_header(std::string_view data) {
  const std::string_view line_end = magic_line_end(data);
  if (line_end.empty()) {
    return Status::parse_error("not a PLY file: it does not begin with 'ply'");
  }
  PlyHeader header;
  bool has_format = false;
  TextCursor cur(data);
  for (cur.next_line();; cur.next_line()) {
    if (cur.at_end()) return Status::truncated("PLY header has no 'end_header' line");
    const std::string_view keyword = cur.token();
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      const std::string_view f = cur.token();
      if (f == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (f == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (f == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        return Status::parse_error(cur.line_prefix() + ": unknown PLY format " + quote(f));
      }
      if (cur.token() != "1.0") {
        return Status::unsupported(cur.line_prefix() + ": unsupported PLY version");
      }
      has_format = true;
    } else if (keyword == "element") {
      PlyElement e;
      e.name = std::string(cur.token());
      const std::string_view count = cur.token();
      if (e.name.empty() || !parse_number(count, &e.count)) {
        return Status::parse_error(cur.line_prefix() + ": malformed element line (bad count " +
                                   quote(count) + ")");
      }
      header.elements.push_back(std::move(e));
    } else if (keyword == "property") {
      if (header.elements.empty()) {
        return Status::parse_error(cur.line_prefix() + ": property before any element");
      }
      PlyProperty p;
      std::string_view type = cur.token();
      if (type == "list") {
        p.is_list = true;
        const std::string_view count_type = cur.token();
        if (!parse_type(count_type, &p.count_type) || !is_integer(p.count_type)) {
          return Status::parse_error(cur.line_prefix() + ": bad list count type " +
                                     quote(count_type));
        }
        type = cur.token();
      }
      if (!parse_type(type, &p.type)) {
        return Status::parse_error(cur.line_prefix() + ": unknown property type " + quote(type));
      }
      p.name = std::string(cur.token());
      if (p.name.empty()) return Status::parse_error(cur.line_prefix() + ": property has no name");
      header.elements.back().properties.push_back(std::move(p));
    } else {
      return Status::parse_error(cur.line_prefix() + ": unknown PLY header keyword " +
                                 quote(keyword));
    }
  }
  if (!has_format) return Status::parse_error("PLY header has no 'format' line");
  cur.next_line();
  header.body_offset = cur.offset();
  header.body_line = cur.line();
  // In a header of lone CRs, a binary body may begin with byte 0x0A, which the cursor took as
  // the second half of a CRLF.
  if (line_end == "\r" && header.format != PlyFormat::kAscii &&
      data.substr(0, header.body_offset).ends_with("\r\n")) {
    --header.body_offset;
  }
  return header;
}

// What the reader needs from the elements: where x, y, z and the index lists sit.
struct ElementRole {
  int xyz[3] = {-1, -1, -1};  // property numbers in the vertex element
  int index_list = -1;        // property number in the face element
  int strip_list = -1;        // property number in the tristrips element
};

// Reads binary scalars in file byte order into int64 or double.
template <bool kSwap>
struct BinaryLoader {
  template <typename T>
  static T load(const char* p) {
    T v;
    if constexpr (kSwap && sizeof(T) > 1) {
      char b[sizeof(T)];
      for (size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
      std::memcpy(&v, b, sizeof(T));
    } else {
      std::memcpy(&v, p, sizeof(T));
    }
    return v;
  }
  static double as_double(const char* p, PlyType t) {
    switch (t) {
      case PlyType::kInt8:
        return load<int8_t>(p);
      case PlyType::kUint8:
        return load<uint8_t>(p);
      case PlyType::kInt16:
        return load<int16_t>(p);
      case PlyType::kUint16:
        return load<uint16_t>(p);
      case PlyType::kInt32:
        return load<int32_t>(p);
      case PlyType::kUint32:
        return load<uint32_t>(p);
      case PlyType::kFloat32:
        return load<float>(p);
      case PlyType::kFloat64:
        return load<double>(p);
    }
    return 0;
  }
  // Integer types only (checked in the header).
  static int64_t as_int(const char* p, PlyType t) {
    switch (t) {
      case PlyType::kInt8:
        return load<int8_t>(p);
      case PlyType::kUint8:
        return load<uint8_t>(p);
      case PlyType::kInt16:
        return load<int16_t>(p);
      case PlyType::kUint16:
        return load<uint16_t>(p);
      case PlyType::kInt32:
        return load<int32_t>(p);
      case PlyType::kUint32:
        return load<uint32_t>(p);
      default:
        return -1;
    }
  }
};

// Body readers. Both share the checks on counts, faces and indices; they differ in how a value
// is fetched (binary offset or ASCII token) and in how a position is reported.
class PlyBodyReader {
 public:
  PlyBodyReader(std::string_view data, const PlyHeader& header)
      : data_(data),
        header_(header),
        pos_(header.body_offset),
        text_(data.substr(pos_), header.body_line) {}
  PlyBodyReader(const PlyBodyReader&) = delete;  // fan_ points into this object's mesh_

  Result<Mesh> read() {
    PM_RETURN_IF_ERROR(find_roles());
    for (size_t e = 0; e < header_.elements.size(); ++e) {
      const PlyElement& element = header_.elements[e];
      if (element.properties.empty() || element.count == 0) continue;  // takes no bytes
      PM_RETURN_IF_ERROR(check_count_fits(element));
      Status s;
      switch (header_.format) {
        case PlyFormat::kAscii:
          s = read_element_ascii(e);
          break;
        case PlyFormat::kBinaryLittleEndian:
          s = std::endian::native == std::endian::little ? read_element_binary<false>(e)
                                                         : read_element_binary<true>(e);
          break;
        case PlyFormat::kBinaryBigEndian:
          s = std::endian::native == std::endian::big ? read_element_binary<false>(e)
                                                      : read_element_binary<true>(e);
          break;
      }
      PM_RETURN_IF_ERROR(s);
    }
    return std::move(mesh_);
  }

 private:
  Status find_roles() {
    for (size_t e = 0; e < header_.elements.size(); ++e) {
      const PlyElement& element = header_.elements[e];
      if (element.name == "vertex" && vertex_element_ < 0) {
        vertex_element_ = int(e);
        for (size_t p = 0; p < element.properties.size(); ++p) {
          const PlyProperty& prop = element.properties[p];
          bool position = false;
          for (int c = 0; c < 3; ++c) {
            if (prop.name == std::string_view(&"xyz"[c], 1) && !prop.is_list) {
              role_.xyz[c] = int(p);
              position = true;
            }
          }
          if (!position) note_property("vertex", prop.name);
        }
        for (int c = 0; c < 3; ++c) {
          if (role_.xyz[c] < 0) {
            return Status::parse_error(std::string("PLY vertex element has no scalar property '") +
                                       "xyz"[c] + "'");
          }
        }
        if (element.count > UINT32_MAX) {
          return Status::unsupported("PLY header claims " + std::to_string(element.count) +
                                     " vertices, more than 2^32-1");
        }
        vertex_count_ = element.count;
      } else if (element.name == "face" && face_element_ < 0) {
        face_element_ = int(e);
        PM_ASSIGN_OR_RETURN(role_.index_list, find_index_list(element));
        for (size_t p = 0; p < element.properties.size(); ++p) {
          if (int(p) != role_.index_list) note_property("face", element.properties[p].name);
        }
      } else if (element.name == "tristrips" && strip_element_ < 0) {
        strip_element_ = int(e);
        PM_ASSIGN_OR_RETURN(role_.strip_list, find_index_list(element));
      } else if (element.count > 0) {
        note_ignored(&mesh_, "element '" + element.name + "'");
      }
    }
    if (vertex_element_ < 0) return Status::parse_error("PLY file has no vertex element");
    if (face_element_ < 0 && strip_element_ < 0) {
      return Status::parse_error(
          "PLY file has no face element and no tristrips element (no faces)");
    }
    return Status::ok();
  }

  // A property the reader skips, by its kind if it has a usual name.
  void note_property(const char* element, const std::string& name) {
    const std::string kind = attribute_kind(name);
    note_ignored(&mesh_, kind.empty() ? std::string(element) + " property '" + name + "'" : kind);
  }

  // The property number of the integer `vertex_indices` (or `vertex_index`) list.
  static Result<int> find_index_list(const PlyElement& element) {
    for (size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& prop = element.properties[p];
      if (prop.is_list && (prop.name == "vertex_indices" || prop.name == "vertex_index")) {
        if (!is_integer(prop.type)) {
          return Status::parse_error("PLY " + element.name + " property '" + prop.name +
                                     "' has a non-integer type");
        }
        return int(p);
      }
    }
    return Status::parse_error("PLY " + element.name +
                               " element has no 'vertex_indices' or 'vertex_index' list property");
  }

  // Fewest bytes one item of the element can take: every scalar and every list count, binary
  // at its size, ASCII at one character plus a separator.
  uint64_t min_item_bytes(const PlyElement& element) const {
    uint64_t bytes = 0;
    for (const PlyProperty& p : element.properties) {
      if (header_.format == PlyFormat::kAscii) {
        bytes += 2;
      } else {
        bytes += p.is_list ? type_size(p.count_type) : type_size(p.type);
      }
    }
    return bytes;
  }

  Status check_count_fits(const PlyElement& element) {
    const uint64_t left =
        data_.size() -
        (header_.format == PlyFormat::kAscii ? header_.body_offset + text_.offset() : pos_);
    // ASCII: +1 as the last value may end the file without a separator (every ASCII read is
    // bounds-checked anyway). Binary: exact, as fixed-size elements are read unchecked after it.
    const uint64_t min_bytes = min_item_bytes(element);
    const uint64_t slack = header_.format == PlyFormat::kAscii ? 1 : 0;
    if (element.count > (left + slack) / min_bytes) {
      return Status::truncated("PLY header claims " + std::to_string(element.count) + " '" +
                               element.name + "' items of at least " + std::to_string(min_bytes) +
                               " bytes each, but only " + std::to_string(left) +
                               " bytes are left (truncated file?)");
    }
    return Status::ok();
  }

  // Reserves room for the vertex or face element, now that its count is known to fit.
  void reserve_for(size_t e, uint64_t count, uint64_t min_face_bytes) {
    if (int(e) == vertex_element_) {
      mesh_.positions.resize(3 * count);
    } else if (int(e) == face_element_) {
      // Most faces are triangles; a cap by bytes left keeps a lying count from inflating this.
      const uint64_t left = data_.size() - pos_;
      mesh_.indices.reserve(
          3 * std::min<uint64_t>(count, left / std::max<uint64_t>(min_face_bytes, 1)));
    }
  }

  // Adds corner k of a polygon, fan-triangulating; false if the index is out of range.
  bool add_corner(int64_t k, int64_t index) {
    if (!is_vertex_index(index, vertex_count_)) return false;
    fan_.add(uint64_t(k), uint32_t(index));
    return true;
  }

  // Adds item k of a triangle-strip list. Triangle j of a strip s is (s[j], s[j+1], s[j+2]), with
  // the first two swapped when j is odd so that all keep the winding of the first. -1 ends a
  // strip (in a uint list, its bits: 2^32-1, never a valid index). Triangles with a repeated
  // index, which strips use to turn and to join, are kept like any degenerate face: clean_mesh
  // drops them and counts them in CleanReport::degenerate_faces. False if the index is invalid.
  bool add_strip_index(int64_t k, int64_t index, PlyType type) {
    if (k == 0) strip_length_ = 0;
    if (index == -1 || (type == PlyType::kUint32 && index == int64_t(UINT32_MAX))) {
      strip_length_ = 0;
      return true;
    }
    if (!is_vertex_index(index, vertex_count_)) return false;
    const uint32_t v = uint32_t(index);
    if (strip_length_ >= 2) {
      if (strip_length_ % 2 == 0) {
        mesh_.indices.insert(mesh_.indices.end(), {strip_a_, strip_b_, v});
      } else {
        mesh_.indices.insert(mesh_.indices.end(), {strip_b_, strip_a_, v});
      }
    }
    strip_a_ = strip_b_;
    strip_b_ = v;
    ++strip_length_;
    return true;
  }

  // Error messages are built only on failure: the hot loops must not allocate.
  Status bad_index(const std::string& where, const PlyElement& element, uint64_t item,
                   int64_t index) const {
    std::string s = "PLY " + where + ": " + element.name + " " + std::to_string(item) +
                    " has out-of-range vertex index " + std::to_string(index) + " (the file has " +
                    std::to_string(vertex_count_) + " vertices";
    if (int(&element - header_.elements.data()) == strip_element_ && index < 0) {
      s += "; only -1, which ends a strip, may be negative";
    }
    return Status::parse_error(s + ")");
  }

  Status small_face(const std::string& where, uint64_t face, int64_t n) const {
    return Status::parse_error("PLY " + where + ": face " + std::to_string(face) + " has " +
                               std::to_string(n) + " vertices, needs at least 3");
  }

  std::string at_byte(size_t offset) const { return "at byte " + std::to_string(offset); }

  template <bool kSwap>
  Status read_element_binary(size_t e) {
    using L = BinaryLoader<kSwap>;
    const PlyElement& element = header_.elements[e];
    const bool is_vertex = int(e) == vertex_element_;
    const bool is_face = int(e) == face_element_;
    const bool is_strips = int(e) == strip_element_;
    const char* base = data_.data();
    const size_t size = data_.size();

    bool fixed_size = true;
    uint32_t stride = 0;
    uint32_t offsets[3] = {0, 0, 0};
    for (size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& prop = element.properties[p];
      if (prop.is_list) fixed_size = false;
      for (int c = 0; c < 3; ++c) {
        if (is_vertex && role_.xyz[c] == int(p)) offsets[c] = stride;
      }
      stride += type_size(prop.type);
    }
    reserve_for(e, element.count, min_item_bytes(element));

    // Fast path: elements without lists have a fixed stride, so one bounds check covers all
    // (check_count_fits already did it).
    if (fixed_size) {
      if (is_vertex) {
        const PlyProperty* props = element.properties.data();
        const PlyType tx = props[role_.xyz[0]].type, ty = props[role_.xyz[1]].type,
                      tz = props[role_.xyz[2]].type;
        float* out = mesh_.positions.data();
        if (!kSwap && stride == 12 && offsets[0] == 0 && offsets[1] == 4 && offsets[2] == 8 &&
            tx == PlyType::kFloat32 && ty == PlyType::kFloat32 && tz == PlyType::kFloat32) {
          std::memcpy(out, base + pos_, 12 * element.count);
        } else {
          for (uint64_t i = 0; i < element.count; ++i) {
            const char* p = base + pos_ + i * stride;
            out[3 * i] = float(L::as_double(p + offsets[0], tx));
            out[3 * i + 1] = float(L::as_double(p + offsets[1], ty));
            out[3 * i + 2] = float(L::as_double(p + offsets[2], tz));
          }
        }
      }
      pos_ += element.count * stride;
      return Status::ok();
    }

    // General path: walk property by property, checking each list against the bytes left.
    for (uint64_t i = 0; i < element.count; ++i) {
      const size_t item_start = pos_;
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& prop = element.properties[p];
        if (!prop.is_list) {
          const uint32_t n = type_size(prop.type);
          if (size - pos_ < n) return truncated_in(element, i, item_start);
          if (is_vertex) {
            for (int c = 0; c < 3; ++c) {
              if (role_.xyz[c] == int(p)) {
                mesh_.positions[3 * i + c] = float(L::as_double(base + pos_, prop.type));
              }
            }
          }
          pos_ += n;
          continue;
        }
        const uint32_t count_size = type_size(prop.count_type);
        if (size - pos_ < count_size) return truncated_in(element, i, item_start);
        const int64_t n = L::as_int(base + pos_, prop.count_type);
        const size_t count_offset = pos_;
        pos_ += count_size;
        const uint32_t value_size = type_size(prop.type);
        if (n < 0) {
          return Status::parse_error("PLY " + element.name + " " + std::to_string(i) +
                                     " has negative list length " + std::to_string(n) + " " +
                                     at_byte(count_offset));
        }
        if (uint64_t(n) > (size - pos_) / value_size) return truncated_in(element, i, item_start);
        if (is_face && role_.index_list == int(p)) {
          if (n < 3) return small_face(at_byte(count_offset), i, n);
          for (int64_t k = 0; k < n; ++k) {
            const int64_t index = L::as_int(base + pos_ + k * value_size, prop.type);
            if (!add_corner(k, index)) {
              return bad_index(at_byte(pos_ + k * value_size), element, i, index);
            }
          }
        } else if (is_strips && role_.strip_list == int(p)) {
          for (int64_t k = 0; k < n; ++k) {
            const int64_t index = L::as_int(base + pos_ + k * value_size, prop.type);
            if (!add_strip_index(k, index, prop.type)) {
              return bad_index(at_byte(pos_ + k * value_size), element, i, index);
            }
          }
        }
        pos_ += n * value_size;
      }
    }
    return Status::ok();
  }

  Status truncated_in(const PlyElement& element, uint64_t i, size_t item_start) const {
    return Status::truncated("PLY data ends inside " + element.name + " " + std::to_string(i) +
                             " (which starts " + at_byte(item_start) + ")");
  }

  Status read_element_ascii(size_t e) {
    const PlyElement& element = header_.elements[e];
    const bool is_vertex = int(e) == vertex_element_;
    const bool is_face = int(e) == face_element_;
    const bool is_strips = int(e) == strip_element_;
    reserve_for(e, element.count, 8);
    for (uint64_t i = 0; i < element.count; ++i) {
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& prop = element.properties[p];
        if (!prop.is_list) {
          double value;
          PM_RETURN_IF_ERROR(next_ascii_number(element, i, &value));
          if (is_vertex) {
            for (int c = 0; c < 3; ++c) {
              if (role_.xyz[c] == int(p)) mesh_.positions[3 * i + c] = float(value);
            }
          }
          continue;
        }
        int64_t n;
        PM_RETURN_IF_ERROR(next_ascii_int(element, i, &n));
        if (n < 0) {
          return Status::parse_error("PLY " + text_.line_prefix() + ": " + element.name + " " +
                                     std::to_string(i) + " has negative list length");
        }
        const bool is_index_list = is_face && role_.index_list == int(p);
        const bool is_strip_list = is_strips && role_.strip_list == int(p);
        if (is_index_list && n < 3) return small_face(text_.line_prefix(), i, n);
        // Each value needs at least two bytes, so a huge n fails on the first missing token.
        for (int64_t k = 0; k < n; ++k) {
          if (is_index_list || is_strip_list) {
            int64_t index;
            PM_RETURN_IF_ERROR(next_ascii_int(element, i, &index));
            const bool ok =
                is_index_list ? add_corner(k, index) : add_strip_index(k, index, prop.type);
            if (!ok) return bad_index(text_.line_prefix(), element, i, index);
          } else {
            double value;
            PM_RETURN_IF_ERROR(next_ascii_number(element, i, &value));
          }
        }
      }
    }
    return Status::ok();
  }

  Status next_ascii_number(const PlyElement& element, uint64_t i, double* out) {
    const std::string_view t = text_.token_any_line();
    if (t.empty()) {
      return Status::truncated("PLY data ends inside " + element.name + " " + std::to_string(i) +
                               " (" + text_.line_prefix() + ")");
    }
    if (!parse_number(t, out)) {
      return Status::parse_error("PLY " + text_.line_prefix() + ": bad number " + quote(t) +
                                 " in " + element.name + " " + std::to_string(i));
    }
    return Status::ok();
  }

  Status next_ascii_int(const PlyElement& element, uint64_t i, int64_t* out) {
    const std::string_view t = text_.token_any_line();
    if (t.empty()) {
      return Status::truncated("PLY data ends inside " + element.name + " " + std::to_string(i) +
                               " (" + text_.line_prefix() + ")");
    }
    if (!parse_number(t, out)) {
      return Status::parse_error("PLY " + text_.line_prefix() + ": bad integer " + quote(t) +
                                 " in " + element.name + " " + std::to_string(i));
    }
    return Status::ok();
  }

  std::string_view data_;
  const PlyHeader& header_;
  size_t pos_;       // binary read position (absolute)
  TextCursor text_;  // ASCII read position
  int vertex_element_ = -1;
  int face_element_ = -1;
  int strip_element_ = -1;
  ElementRole role_;
  uint64_t vertex_count_ = 0;
  uint32_t strip_a_ = 0, strip_b_ = 0;  // the last two indices of the current strip
  uint64_t strip_length_ = 0;           // indices read in the current strip
  Mesh mesh_;
  FanTriangulator fan_{&mesh_.indices};  // (after mesh_, which it writes to)
};

}  // namespace

Result<Mesh> parse_ply(std::string_view data) {
  PM_ASSIGN_OR_RETURN(const PlyHeader header, parse_header(data));
  PlyBodyReader reader(data, header);
  return reader.read();
}

}  // namespace pm::mesh_io
