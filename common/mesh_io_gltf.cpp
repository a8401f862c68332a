// glTF 2.0 reader (.gltf with external or data: URI buffers, and .glb), on nlohmann_json.
//
// Reads every triangle primitive (modes 4, 5, 6; points and lines are skipped) of every mesh
// instance in the default scene (or, without scenes, of every root node; without nodes, of every
// mesh), with node transforms (matrix or TRS) applied to the positions; a mirroring transform
// flips the winding back. A skinned mesh (its node has a skin) keeps its bind-pose coordinates,
// with no node transform, as the spec ignores that node's transform and we pose no skins. Each
// instance adds its own vertices, in traversal order. Positions may be float or
// (KHR_mesh_quantization) normalized or plain integers; KHR_draco_mesh_compression is decoded
// with Draco's bitstream decoder. Sparse accessors are not supported, nor is any other
// extension in extensionsRequired that can change the geometry (EXT_meshopt_compression,
// EXT_mesh_gpu_instancing, ...): such a file is refused with the extension's name.
//
// Draco's own glTF reader is not used: it segfaults on some edited JSON files.
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "common/mesh_io_internal.h"
#include "draco/compression/decode.h"
#include "draco/core/decoder_buffer.h"

namespace pm::mesh_io {
namespace {

using nlohmann::json;
using Mat4 = std::array<double, 16>;  // column-major, as glTF stores it

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;
constexpr int kMaxNodeDepth = 1024;
// Instancing can repeat a mesh many times; cap the output relative to the input so a small file
// cannot ask for gigabytes.
constexpr uint64_t kMaxExpansion = 64;
constexpr uint64_t kMinOutputCap = uint64_t(1) << 28;  // bytes

constexpr Mat4 kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

Mat4 multiply(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int col = 0; col < 4; ++col) {
    for (int row = 0; row < 4; ++row) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[col * 4 + k];
      c[col * 4 + row] = s;
    }
  }
  return c;
}

double det3(const Mat4& m) {
  return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) +
         m[8] * (m[1] * m[6] - m[5] * m[2]);
}

uint32_t load_u32_le(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

// One primitive's triangles, before instancing.
struct Geometry {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
};

class GltfReader {
 public:
  GltfReader(std::string_view data, bool is_glb, std::string base_dir)
      : data_(data), is_glb_(is_glb), base_dir_(std::move(base_dir)) {}

  Result<Mesh> read() {
    try {
      PM_RETURN_IF_ERROR(parse_container());
      PM_RETURN_IF_ERROR(load_buffers());
      PM_RETURN_IF_ERROR(decode_meshes());
      PM_RETURN_IF_ERROR(collect_instances());
      return build();
    } catch (const json::exception& e) {
      // Parse errors carry the byte position; type errors name the expected JSON type.
      return Status::parse_error(std::string("glTF JSON: ") + e.what());
    }
  }

 private:
  struct Instance {
    uint64_t mesh;
    Mat4 transform;
  };
  struct Accessor {
    const char* data = nullptr;
    uint64_t count = 0;
    uint64_t stride = 0;
    int component_type = 0;
    int components = 0;
    bool normalized = false;
  };

  Status parse_container() {
    std::string_view json_text = data_;
    if (is_glb_) {
      if (data_.size() < 20)
        return Status::truncated("GLB file is shorter than its 20-byte header");
      if (load_u32_le(data_.data()) != kGlbMagic) {
        return Status::parse_error("not a GLB file: bad magic at byte 0");
      }
      if (load_u32_le(data_.data() + 4) != 2) {
        return Status::unsupported("GLB version " + std::to_string(load_u32_le(data_.data() + 4)) +
                                   " (only 2 is supported)");
      }
      const uint64_t length = load_u32_le(data_.data() + 8);
      if (length > data_.size()) {
        return Status::truncated("GLB header at byte 8 says " + std::to_string(length) +
                                 " bytes but the file has " + std::to_string(data_.size()));
      }
      // Walk the chunks: JSON first, then an optional BIN.
      uint64_t pos = 12;
      for (int chunk = 0; pos + 8 <= length; ++chunk) {
        const uint64_t chunk_length = load_u32_le(data_.data() + pos);
        const uint32_t type = load_u32_le(data_.data() + pos + 4);
        if (chunk_length > length - pos - 8) {
          return Status::truncated("GLB chunk " + std::to_string(chunk) + " at byte " +
                                   std::to_string(pos) + " claims " + std::to_string(chunk_length) +
                                   " bytes, past the end");
        }
        const std::string_view body = data_.substr(pos + 8, chunk_length);
        if (chunk == 0) {
          if (type != kChunkJson) {
            return Status::parse_error("GLB first chunk (at byte 12) is not JSON");
          }
          json_text = body;
        } else if (type == kChunkBin && !has_bin_) {
          bin_ = body;
          has_bin_ = true;
        }
        pos += 8 + chunk_length;
      }
      if (json_text.data() == data_.data()) return Status::truncated("GLB file has no JSON chunk");
    }
    doc_ = json::parse(json_text.begin(), json_text.end());
    if (!doc_.is_object()) return Status::parse_error("glTF JSON is not an object");
    for (const char* key : {"buffers", "bufferViews", "accessors", "meshes", "nodes", "scenes"}) {
      if (doc_.contains(key) && !doc_[key].is_array()) {
        return Status::parse_error(std::string("glTF '") + key + "' is not an array");
      }
    }
    return check_required_extensions();
  }

  // A loader must refuse a file whose extensionsRequired it does not implement (glTF 2.0, 3.12):
  // read without them, EXT_meshopt_compression gives a confusing error about a buffer without a
  // uri, and EXT_mesh_gpu_instancing silently loses every instance but one. Extensions that
  // change only materials, textures or lights leave the positions and triangles as they are.
  Status check_required_extensions() const {
    if (!doc_.contains("extensionsRequired")) return Status::ok();
    const json& required = doc_["extensionsRequired"];
    if (!required.is_array()) return Status::parse_error("glTF 'extensionsRequired' is not an array");
    static constexpr std::string_view kSupported[] = {"KHR_draco_mesh_compression",
                                                      "KHR_mesh_quantization"};
    static constexpr std::string_view kNoGeometryPrefixes[] = {
        "KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_", "KHR_lights_",
        "EXT_lights_",    "KHR_xmp"};
    for (const json& e : required) {
      if (!e.is_string()) return Status::parse_error("glTF 'extensionsRequired' has a non-string");
      const std::string name = e.get<std::string>();
      bool known = false;
      for (std::string_view s : kSupported) known = known || name == s;
      for (std::string_view s : kNoGeometryPrefixes) known = known || name.rfind(s, 0) == 0;
      if (!known) {
        std::string shown = name.substr(0, 64);
        for (char& c : shown)
          if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
        return Status::unsupported("glTF requires extension '" + shown +
                                   "', which is not supported (supported: "
                                   "KHR_draco_mesh_compression, KHR_mesh_quantization)");
      }
    }
    return Status::ok();
  }

  // Looks up doc[array][index] as an object.
  Result<const json*> element(const char* array, uint64_t index) const {
    if (!doc_.contains(array) || index >= doc_[array].size() || !doc_[array][index].is_object()) {
      return Status::parse_error(std::string("glTF refers to ") + array + "[" +
                                 std::to_string(index) + "], which does not exist");
    }
    return &doc_[array][index];
  }

  // A non-negative integer member, or `fallback` when absent (-1: required).
  static Result<uint64_t> get_uint(const json& obj, const char* key, int64_t fallback,
                                   const std::string& where) {
    if (!obj.contains(key)) {
      if (fallback < 0) return Status::parse_error(where + " has no '" + key + "'");
      return uint64_t(fallback);
    }
    const json& v = obj[key];
    if (!v.is_number_integer() || v.get<int64_t>() < 0) {
      return Status::parse_error(where + "." + key + " is not a non-negative integer");
    }
    return v.get<uint64_t>();
  }

  Status load_buffers() {
    if (!doc_.contains("buffers")) return Status::ok();
    const json& buffers = doc_["buffers"];
    for (size_t i = 0; i < buffers.size(); ++i) {
      const std::string where = "buffers[" + std::to_string(i) + "]";
      if (!buffers[i].is_object()) return Status::parse_error(where + " is not an object");
      PM_ASSIGN_OR_RETURN(const uint64_t length, get_uint(buffers[i], "byteLength", -1, where));
      std::string_view bytes;
      if (!buffers[i].contains("uri")) {
        if (!is_glb_ || i != 0 || !has_bin_) {
          return Status::parse_error(where + " has no uri and there is no GLB BIN chunk");
        }
        bytes = bin_;
      } else {
        if (!buffers[i]["uri"].is_string())
          return Status::parse_error(where + ".uri is not a string");
        PM_ASSIGN_OR_RETURN(bytes, load_uri(buffers[i]["uri"].get<std::string>(), where));
      }
      if (bytes.size() < length) {
        return Status::truncated(where + " has " + std::to_string(bytes.size()) +
                                 " bytes, less than its byteLength " + std::to_string(length));
      }
      buffers_.push_back(bytes.substr(0, length));
    }
    return Status::ok();
  }

  Result<std::string_view> load_uri(const std::string& uri, const std::string& where) {
    if (uri.rfind("data:", 0) == 0) {
      const size_t comma = uri.find(',');
      if (comma == std::string::npos || uri.rfind(";base64", comma) == std::string::npos) {
        return Status::unsupported(where + ": only base64 data: URIs are supported");
      }
      PM_ASSIGN_OR_RETURN(std::string decoded,
                          decode_base64(std::string_view(uri).substr(comma + 1), where));
      owned_.push_back(std::move(decoded));
      return std::string_view(owned_.back());
    }
    if (uri.find("://") != std::string::npos) {
      return Status::unsupported(where + ": remote buffer URI '" + uri + "' is not supported");
    }
    const std::string decoded = percent_decode(uri);
    // A buffer must sit beside the glTF file or below it: a relative path without "..", so a
    // model file (on a server, say) cannot make us read arbitrary files.
    const std::filesystem::path relative(decoded);
    bool escapes = relative.is_absolute() || relative.has_root_name() || decoded.empty() ||
                   decoded.find('\0') != std::string::npos;
    for (const auto& part : relative) escapes = escapes || part == "..";
    if (escapes) {
      return Status::parse_error(where + ": buffer URI '" + uri +
                                 "' must be a relative path inside the glTF file's folder");
    }
    const std::filesystem::path file = std::filesystem::path(base_dir_) / relative;
    Result<std::string> bytes = read_file(file.string());
    if (!bytes) return bytes.status().with_context(where + " file '" + file.string() + "'");
    owned_.push_back(std::move(bytes).value());
    return std::string_view(owned_.back());
  }

  static std::string percent_decode(const std::string& s) {
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
      if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(uint8_t(s[i + 1])) &&
          std::isxdigit(uint8_t(s[i + 2]))) {
        out += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
        i += 2;
      } else {
        out += s[i];
      }
    }
    return out;
  }

  static Result<std::string> decode_base64(std::string_view in, const std::string& where) {
    std::string out;
    out.reserve(in.size() / 4 * 3 + 3);
    uint32_t acc = 0;
    int bits = 0;
    for (char ch : in) {
      int v;
      if (ch >= 'A' && ch <= 'Z')
        v = ch - 'A';
      else if (ch >= 'a' && ch <= 'z')
        v = ch - 'a' + 26;
      else if (ch >= '0' && ch <= '9')
        v = ch - '0' + 52;
      else if (ch == '+' || ch == '-')
        v = 62;
      else if (ch == '/' || ch == '_')
        v = 63;
      else if (ch == '=')
        break;
      else
        return Status::parse_error(where + ": bad character in base64 data: URI");
      acc = (acc << 6) | uint32_t(v);
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out += char((acc >> bits) & 0xFF);
      }
    }
    return out;
  }

  // Resolves accessor `index` and checks that all of its elements lie inside its buffer view.
  Result<Accessor> accessor(uint64_t index, const char* expected_type) {
    const std::string where = "accessors[" + std::to_string(index) + "]";
    PM_ASSIGN_OR_RETURN(const json* a, element("accessors", index));
    if (a->contains("sparse")) return Status::unsupported(where + " is sparse (not supported)");
    Accessor out;
    PM_ASSIGN_OR_RETURN(const uint64_t ctype, get_uint(*a, "componentType", -1, where));
    PM_ASSIGN_OR_RETURN(out.count, get_uint(*a, "count", -1, where));
    PM_ASSIGN_OR_RETURN(const uint64_t offset, get_uint(*a, "byteOffset", 0, where));
    out.component_type = int(ctype);
    out.normalized = a->contains("normalized") && (*a)["normalized"].is_boolean() &&
                     (*a)["normalized"].get<bool>();
    const std::string type =
        a->contains("type") && (*a)["type"].is_string() ? (*a)["type"].get<std::string>() : "";
    if (type != expected_type) {
      return Status::parse_error(where + " has type '" + type + "', expected " + expected_type);
    }
    out.components = type == "VEC3" ? 3 : 1;
    uint64_t component_size;
    switch (ctype) {
      case 5120:
      case 5121:
        component_size = 1;
        break;  // byte, unsigned byte
      case 5122:
      case 5123:
        component_size = 2;
        break;  // short, unsigned short
      case 5125:
      case 5126:
        component_size = 4;
        break;  // unsigned int, float
      default:
        return Status::parse_error(where + " has bad componentType " + std::to_string(ctype));
    }
    if (out.count == 0) return out;
    if (!a->contains("bufferView")) {
      return Status::unsupported(where + " has no bufferView (all-zero accessors not supported)");
    }
    PM_ASSIGN_OR_RETURN(const uint64_t view_index, get_uint(*a, "bufferView", -1, where));
    const std::string view_where = "bufferViews[" + std::to_string(view_index) + "]";
    PM_ASSIGN_OR_RETURN(const std::string_view view, buffer_view(view_index));
    PM_ASSIGN_OR_RETURN(const json* v, element("bufferViews", view_index));
    const uint64_t element_size = component_size * out.components;
    PM_ASSIGN_OR_RETURN(out.stride, get_uint(*v, "byteStride", int64_t(element_size), view_where));
    if (out.stride < element_size) {
      return Status::parse_error(view_where + ".byteStride " + std::to_string(out.stride) +
                                 " is smaller than an element of " + where);
    }
    // offset + stride * (count - 1) + element_size <= view size, without overflow.
    if (offset > view.size() || element_size > view.size() - offset ||
        out.count - 1 > (view.size() - offset - element_size) / out.stride) {
      return Status::truncated(where + " (" + std::to_string(out.count) + " elements from byte " +
                               std::to_string(offset) + ") runs past the end of " + view_where +
                               " (" + std::to_string(view.size()) + " bytes)");
    }
    out.data = view.data() + offset;
    return out;
  }

  Result<std::string_view> buffer_view(uint64_t index) {
    const std::string where = "bufferViews[" + std::to_string(index) + "]";
    PM_ASSIGN_OR_RETURN(const json* v, element("bufferViews", index));
    PM_ASSIGN_OR_RETURN(const uint64_t buffer, get_uint(*v, "buffer", -1, where));
    PM_ASSIGN_OR_RETURN(const uint64_t offset, get_uint(*v, "byteOffset", 0, where));
    PM_ASSIGN_OR_RETURN(const uint64_t length, get_uint(*v, "byteLength", -1, where));
    if (buffer >= buffers_.size()) {
      return Status::parse_error(where + " refers to buffers[" + std::to_string(buffer) +
                                 "], which does not exist");
    }
    const std::string_view b = buffers_[buffer];
    if (offset > b.size() || length > b.size() - offset) {
      return Status::truncated(where + " (bytes " + std::to_string(offset) + " + " +
                               std::to_string(length) + ") runs past the end of buffers[" +
                               std::to_string(buffer) + "] (" + std::to_string(b.size()) +
                               " bytes)");
    }
    return b.substr(offset, length);
  }

  static double component(const char* p, int type, bool normalized) {
    switch (type) {
      case 5120: {
        int8_t v;
        std::memcpy(&v, p, 1);
        return normalized ? std::max(v / 127.0, -1.0) : v;
      }
      case 5121: {
        uint8_t v;
        std::memcpy(&v, p, 1);
        return normalized ? v / 255.0 : v;
      }
      case 5122: {
        int16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? std::max(v / 32767.0, -1.0) : v;
      }
      case 5123: {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? v / 65535.0 : v;
      }
      case 5125: {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      default: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }  // 5126, checked by accessor()
    }
  }

  // What a primitive has besides its positions and triangles (Mesh::ignored).
  void note_ignored_parts(const json& prim, const json& attributes) {
    if (attributes.is_object()) {
      for (auto it = attributes.begin(); it != attributes.end(); ++it) {
        const std::string& name = it.key();
        if (name == "POSITION") continue;
        std::string kind = name == "TANGENT" ? "tangents"
                           : name.rfind("JOINTS_", 0) == 0 || name.rfind("WEIGHTS_", 0) == 0
                               ? "skinning weights"
                               : attribute_kind(name);
        ignored_.push_back(kind.empty() ? "attribute '" + name + "'" : kind);
      }
    }
    if (prim.contains("material")) ignored_.push_back("materials");
    if (prim.contains("targets")) ignored_.push_back("morph targets");
  }

  Status decode_primitive(const json& prim, const std::string& where, Geometry* g) {
    if (prim.contains("extensions") && prim["extensions"].is_object() &&
        prim["extensions"].contains("KHR_draco_mesh_compression")) {
      const json& draco = prim["extensions"]["KHR_draco_mesh_compression"];
      if (draco.is_object() && draco.contains("attributes")) note_ignored_parts(prim, draco["attributes"]);
      return decode_draco(draco, where, g);
    }
    PM_ASSIGN_OR_RETURN(const uint64_t mode, get_uint(prim, "mode", 4, where));
    if (mode < 4) {  // points and lines: no triangles, keep no vertices
      ignored_.push_back("point and line primitives");
      return Status::ok();
    }
    if (!prim.contains("attributes") || !prim["attributes"].is_object()) {
      return Status::parse_error(where + " has no attributes");
    }
    const json& attributes = prim["attributes"];
    note_ignored_parts(prim, attributes);
    if (!attributes.contains("POSITION")) return Status::parse_error(where + " has no POSITION");
    PM_ASSIGN_OR_RETURN(const uint64_t pos_index, get_uint(attributes, "POSITION", -1, where));
    PM_ASSIGN_OR_RETURN(const Accessor pos, accessor(pos_index, "VEC3"));
    if (pos.component_type == 5125) {
      return Status::parse_error(where + ": POSITION has componentType unsigned int");
    }
    if (pos.count > UINT32_MAX) return Status::unsupported(where + ": more than 2^32-1 vertices");
    g->positions.resize(3 * pos.count);
    const uint64_t csize = pos.component_type == 5126 ? 4 : pos.component_type >= 5122 ? 2 : 1;
    for (uint64_t i = 0; i < pos.count; ++i) {
      const char* p = pos.data + i * pos.stride;
      for (int c = 0; c < 3; ++c) {
        g->positions[3 * i + c] =
            float(component(p + c * csize, pos.component_type, pos.normalized));
      }
    }

    // The corner list: from the indices accessor, or 0..count-1.
    std::vector<uint32_t> corners;
    if (prim.contains("indices")) {
      PM_ASSIGN_OR_RETURN(const uint64_t index_accessor, get_uint(prim, "indices", -1, where));
      PM_ASSIGN_OR_RETURN(const Accessor ind, accessor(index_accessor, "SCALAR"));
      const uint64_t size = ind.component_type == 5121   ? 1
                            : ind.component_type == 5123 ? 2
                            : ind.component_type == 5125 ? 4
                                                         : 0;
      if (size == 0 || ind.normalized) {
        return Status::parse_error(where + ": indices have componentType " +
                                   std::to_string(ind.component_type) +
                                   " (expected unsigned byte, short or int)");
      }
      corners.resize(ind.count);
      for (uint64_t i = 0; i < ind.count; ++i) {
        const uint32_t v =
            uint32_t(component(ind.data + i * ind.stride, ind.component_type, false));
        if (v >= pos.count) {
          return Status::parse_error(where + ": index " + std::to_string(i) + " is " +
                                     std::to_string(v) + ", out of range (" +
                                     std::to_string(pos.count) + " vertices)");
        }
        corners[i] = v;
      }
    } else {
      corners.resize(pos.count);
      for (uint32_t i = 0; i < pos.count; ++i) corners[i] = i;
    }
    return triangulate(prim, where, std::move(corners), g);
  }

  Status triangulate(const json& prim, const std::string& where, std::vector<uint32_t> c,
                     Geometry* g) {
    PM_ASSIGN_OR_RETURN(const uint64_t mode, get_uint(prim, "mode", 4, where));
    if (mode == 4) {
      if (c.size() % 3 != 0) {
        return Status::parse_error(where + ": triangle list has " + std::to_string(c.size()) +
                                   " indices, not a multiple of 3");
      }
      g->indices = std::move(c);
    } else if (mode == 5) {  // strip: every other triangle is flipped back to ccw
      for (size_t i = 2; i < c.size(); ++i) {
        if (i % 2 == 0)
          g->indices.insert(g->indices.end(), {c[i - 2], c[i - 1], c[i]});
        else
          g->indices.insert(g->indices.end(), {c[i - 1], c[i - 2], c[i]});
      }
    } else if (mode == 6) {  // fan
      for (size_t i = 2; i < c.size(); ++i) {
        g->indices.insert(g->indices.end(), {c[0], c[i - 1], c[i]});
      }
    } else if (mode > 6) {
      return Status::parse_error(where + " has bad mode " + std::to_string(mode));
    }
    return Status::ok();
  }

  Status decode_draco(const json& ext, const std::string& where, Geometry* g) {
    const std::string dwhere = where + ".extensions.KHR_draco_mesh_compression";
    if (!ext.is_object() || !ext.contains("attributes") || !ext["attributes"].is_object()) {
      return Status::parse_error(dwhere + " has no attributes");
    }
    PM_ASSIGN_OR_RETURN(const uint64_t view_index, get_uint(ext, "bufferView", -1, dwhere));
    PM_ASSIGN_OR_RETURN(const uint64_t pos_id, get_uint(ext["attributes"], "POSITION", -1, dwhere));
    PM_ASSIGN_OR_RETURN(const std::string_view view, buffer_view(view_index));
    draco::DecoderBuffer buffer;
    buffer.Init(view.data(), view.size());
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) {
      return Status::parse_error(dwhere +
                                 ": Draco decoding failed: " + decoded.status().error_msg_string());
    }
    const draco::Mesh& dm = *decoded.value();
    const draco::PointAttribute* pos = dm.GetAttributeByUniqueId(uint32_t(pos_id));
    if (pos == nullptr || pos->num_components() != 3) {
      return Status::parse_error(dwhere + ": no 3-component attribute with id " +
                                 std::to_string(pos_id));
    }
    g->positions.resize(3 * size_t(dm.num_points()));
    for (uint32_t i = 0; i < dm.num_points(); ++i) {
      if (!pos->ConvertValue<float, 3>(pos->mapped_index(draco::PointIndex(i)),
                                       &g->positions[3 * i])) {
        return Status::parse_error(dwhere + ": cannot convert position " + std::to_string(i));
      }
    }
    std::vector<uint32_t> corners(3 * size_t(dm.num_faces()));
    for (uint32_t f = 0; f < dm.num_faces(); ++f) {
      const draco::Mesh::Face& face = dm.face(draco::FaceIndex(f));
      for (int k = 0; k < 3; ++k) corners[3 * f + k] = face[k].value();
    }
    // Draco data is always a triangle list, whatever mode says.
    g->indices = std::move(corners);
    return Status::ok();
  }

  Status decode_meshes() {
    if (!doc_.contains("meshes")) return Status::ok();
    const json& meshes = doc_["meshes"];
    mesh_primitives_.resize(meshes.size());
    for (size_t m = 0; m < meshes.size(); ++m) {
      const std::string where = "meshes[" + std::to_string(m) + "]";
      if (!meshes[m].is_object() || !meshes[m].contains("primitives") ||
          !meshes[m]["primitives"].is_array()) {
        return Status::parse_error(where + " has no primitives array");
      }
      const json& prims = meshes[m]["primitives"];
      for (size_t p = 0; p < prims.size(); ++p) {
        const std::string pwhere = where + ".primitives[" + std::to_string(p) + "]";
        if (!prims[p].is_object()) return Status::parse_error(pwhere + " is not an object");
        Geometry g;
        PM_RETURN_IF_ERROR(decode_primitive(prims[p], pwhere, &g));
        mesh_primitives_[m].push_back(std::move(g));
      }
    }
    return Status::ok();
  }

  Result<Mat4> local_transform(const json& node, const std::string& where) const {
    auto numbers = [&](const char* key, size_t n, double* out) -> Status {
      const json& v = node[key];
      if (!v.is_array() || v.size() != n) {
        return Status::parse_error(where + "." + key + " is not an array of " + std::to_string(n));
      }
      for (size_t i = 0; i < n; ++i) {
        if (!v[i].is_number()) return Status::parse_error(where + "." + key + " has a non-number");
        out[i] = v[i].get<double>();
      }
      return Status::ok();
    };
    Mat4 m = kIdentity;
    if (node.contains("matrix")) {
      PM_RETURN_IF_ERROR(numbers("matrix", 16, m.data()));
      return m;
    }
    double t[3] = {0, 0, 0}, r[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
    if (node.contains("translation")) PM_RETURN_IF_ERROR(numbers("translation", 3, t));
    if (node.contains("rotation")) PM_RETURN_IF_ERROR(numbers("rotation", 4, r));
    if (node.contains("scale")) PM_RETURN_IF_ERROR(numbers("scale", 3, s));
    // M = T * R * S, R from the unit quaternion (x, y, z, w).
    const double x = r[0], y = r[1], z = r[2], w = r[3];
    const double rot[9] = {
        1 - 2 * (y * y + z * z), 2 * (x * y + z * w),     2 * (x * z - y * w),
        2 * (x * y - z * w),     1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
        2 * (x * z + y * w),     2 * (y * z - x * w),     1 - 2 * (x * x + y * y)};
    for (int col = 0; col < 3; ++col) {
      for (int row = 0; row < 3; ++row) m[col * 4 + row] = rot[col * 3 + row] * s[col];
    }
    m[12] = t[0];
    m[13] = t[1];
    m[14] = t[2];
    return m;
  }

  Status collect_instances() {
    const size_t mesh_count = mesh_primitives_.size();
    const size_t node_count = doc_.contains("nodes") ? doc_["nodes"].size() : 0;
    if (node_count == 0) {
      for (size_t m = 0; m < mesh_count; ++m) instances_.push_back({m, kIdentity});
      return Status::ok();
    }
    // Roots: the default scene's nodes, or every node that is no other node's child.
    std::vector<uint64_t> roots;
    if (doc_.contains("scenes") && !doc_["scenes"].empty()) {
      PM_ASSIGN_OR_RETURN(const uint64_t scene, get_uint(doc_, "scene", 0, "glTF"));
      PM_ASSIGN_OR_RETURN(const json* s, element("scenes", scene));
      if (s->contains("nodes")) PM_RETURN_IF_ERROR(node_list(*s, "scenes", &roots));
    } else {
      std::vector<bool> is_child(node_count, false);
      for (size_t n = 0; n < node_count; ++n) {
        std::vector<uint64_t> children;
        PM_ASSIGN_OR_RETURN(const json* node, element("nodes", n));
        if (node->contains("children")) PM_RETURN_IF_ERROR(node_list(*node, "nodes", &children));
        for (uint64_t c : children) is_child[c] = true;
      }
      for (size_t n = 0; n < node_count; ++n) {
        if (!is_child[n]) roots.push_back(n);
      }
    }
    // Depth-first, with an explicit stack; a node seen twice means the graph is not a tree.
    std::vector<bool> visited(node_count, false);
    struct Item {
      uint64_t node;
      Mat4 parent;
      int depth;
    };
    std::vector<Item> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, kIdentity, 0});
    while (!stack.empty()) {
      const Item item = stack.back();
      stack.pop_back();
      const std::string where = "nodes[" + std::to_string(item.node) + "]";
      if (visited[item.node]) {
        return Status::parse_error(where + " is reached twice (the node graph is not a tree)");
      }
      if (item.depth > kMaxNodeDepth) return Status::parse_error(where + " is nested too deeply");
      visited[item.node] = true;
      PM_ASSIGN_OR_RETURN(const json* node, element("nodes", item.node));
      PM_ASSIGN_OR_RETURN(const Mat4 local, local_transform(*node, where));
      const Mat4 world = multiply(item.parent, local);
      if (node->contains("mesh")) {
        PM_ASSIGN_OR_RETURN(const uint64_t m, get_uint(*node, "mesh", -1, where));
        if (m >= mesh_count) {
          return Status::parse_error(where + " refers to meshes[" + std::to_string(m) +
                                     "], which does not exist");
        }
        // glTF 2.0, skins: a skinned mesh is placed by its joints alone, and the
        // transforms of the node that holds it (and of that node's parents) are ignored. Skins
        // are not posed here, so the mesh stays in its bind-pose coordinates.
        instances_.push_back({m, node->contains("skin") ? kIdentity : world});
      }
      std::vector<uint64_t> children;
      if (node->contains("children")) PM_RETURN_IF_ERROR(node_list(*node, "nodes", &children));
      for (auto it = children.rbegin(); it != children.rend(); ++it) {
        stack.push_back({*it, world, item.depth + 1});
      }
    }
    return Status::ok();
  }

  // Reads obj's node index array ("nodes" of a scene, "children" of a node), checked in range.
  Status node_list(const json& obj, const char* owner, std::vector<uint64_t>* out) const {
    const char* key = std::string_view(owner) == "scenes" ? "nodes" : "children";
    const json& list = obj[key];
    const size_t node_count = doc_["nodes"].size();
    if (!list.is_array())
      return Status::parse_error(std::string(owner) + " '" + key + "' is not an array");
    for (const json& v : list) {
      if (!v.is_number_unsigned() || v.get<uint64_t>() >= node_count) {
        return Status::parse_error(std::string(owner) + " '" + key + "' has a bad node index " +
                                   v.dump().substr(0, 40));
      }
      out->push_back(v.get<uint64_t>());
    }
    return Status::ok();
  }

  Result<Mesh> build() {
    // Size everything first, so instancing cannot make us allocate past the cap.
    uint64_t vertices = 0, indices = 0;
    for (const Instance& inst : instances_) {
      for (const Geometry& g : mesh_primitives_[inst.mesh]) {
        vertices += g.positions.size() / 3;
        indices += g.indices.size();
      }
    }
    uint64_t input_bytes = data_.size();
    for (const std::string& s : owned_) input_bytes += s.size();
    const uint64_t cap = std::max(kMinOutputCap, kMaxExpansion * input_bytes);
    if (vertices > UINT32_MAX || 12 * vertices + 4 * indices > cap) {
      return Status::unsupported("glTF scene instances meshes into " + std::to_string(vertices) +
                                 " vertices and " + std::to_string(indices / 3) +
                                 " triangles, over the limit for a file of this size");
    }
    Mesh mesh;
    mesh.ignored = std::move(ignored_);
    // The common case, one untransformed primitive: hand its arrays over without a copy.
    if (instances_.size() == 1 && instances_[0].transform == kIdentity &&
        mesh_primitives_[instances_[0].mesh].size() == 1) {
      Geometry& g = mesh_primitives_[instances_[0].mesh][0];
      mesh.positions = std::move(g.positions);
      mesh.indices = std::move(g.indices);
      return mesh;
    }
    mesh.positions.reserve(3 * vertices);
    mesh.indices.reserve(indices);
    for (const Instance& inst : instances_) {
      const Mat4& m = inst.transform;
      const bool identity = m == kIdentity;
      const bool mirrored = det3(m) < 0;  // glTF: a negative determinant reverses the winding
      for (const Geometry& g : mesh_primitives_[inst.mesh]) {
        const uint32_t base = uint32_t(mesh.positions.size() / 3);
        for (size_t i = 0; i < g.positions.size(); i += 3) {
          const double x = g.positions[i], y = g.positions[i + 1], z = g.positions[i + 2];
          if (identity) {
            mesh.positions.insert(mesh.positions.end(), {float(x), float(y), float(z)});
          } else {
            mesh.positions.insert(mesh.positions.end(),
                                  {float(m[0] * x + m[4] * y + m[8] * z + m[12]),
                                   float(m[1] * x + m[5] * y + m[9] * z + m[13]),
                                   float(m[2] * x + m[6] * y + m[10] * z + m[14])});
          }
        }
        for (size_t i = 0; i < g.indices.size(); i += 3) {
          const uint32_t a = base + g.indices[i], b = base + g.indices[i + 1],
                         c = base + g.indices[i + 2];
          if (mirrored)
            mesh.indices.insert(mesh.indices.end(), {a, c, b});
          else
            mesh.indices.insert(mesh.indices.end(), {a, b, c});
        }
      }
    }
    return mesh;
  }

  std::string_view data_;
  bool is_glb_;
  std::string base_dir_;
  json doc_;
  std::string_view bin_;
  bool has_bin_ = false;
  std::deque<std::string> owned_;  // decoded data: URIs and external .bin files
  std::vector<std::string> ignored_;  // Mesh::ignored
  std::vector<std::string_view> buffers_;
  std::vector<std::vector<Geometry>> mesh_primitives_;
  std::vector<Instance> instances_;
};

}  // namespace

Result<Mesh> parse_gltf(std::string_view data, bool is_glb, const std::string& base_dir) {
  GltfReader reader(data, is_glb, base_dir);
  return reader.read();
}

}  // namespace pm::mesh_io
