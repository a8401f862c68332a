// read_mesh / write_mesh: format dispatch, whole-file reads, the checks every format shares, and
// the PLY and OBJ writers. The parsers live in mesh_io_{obj,ply,stl,off,gltf}.cpp.
//
// Own parsers rather than Draco's IO layer: on malformed input Draco 1.5 aborts (a PLY header
// claiming 2^31 vertices throws std::length_error), segfaults (truncated binary PLY, edited glTF
// JSON), allocates gigabytes (binary STL with a huge triangle count), accepts out-of-range
// indices and NaN, dedupes positions (so vertex order is lost), and was 4-6x slower on a 19 MB
// binary PLY with 1M faces (0.87 s against 0.15-0.2 s, most of which is page-faulting memory).
#include "common/mesh_io.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/mesh_io_internal.h"

namespace pm {
namespace {

enum class Format { kObj, kPly, kStl, kOff, kGltf, kGlb, kUnknown };

Format format_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".obj") return Format::kObj;
  if (ext == ".ply") return Format::kPly;
  if (ext == ".stl") return Format::kStl;
  if (ext == ".off") return Format::kOff;
  if (ext == ".gltf") return Format::kGltf;
  if (ext == ".glb") return Format::kGlb;
  return Format::kUnknown;
}

Status unknown_extension(const std::string& path, const char* supported) {
  const std::string ext = std::filesystem::path(path).extension().string();
  return Status::unsupported(path + ": unknown mesh file extension '" + ext + "' (expected " +
                             supported + ")");
}

// Checks every format shares: indices in range, finite coordinates of the vertices that faces
// use, at least one face. A NaN or Inf in a vertex no face uses is no error: clean_mesh drops
// such vertices, and organized point-cloud meshes (PCL's PLY files of depth images, say) write
// NaN for each pixel without a measurement.
Status validate(const Mesh& mesh) {
  if (mesh.indices.empty()) return Status::parse_error("the file has no faces (empty mesh)");
  if (mesh.indices.size() % 3 != 0) return Status::internal("index count is not a multiple of 3");
  const size_t vertex_count = mesh.positions.size() / 3;
  std::vector<uint8_t> used(vertex_count, 0);
  for (size_t i = 0; i < mesh.indices.size(); ++i) {
    if (mesh.indices[i] >= vertex_count) {
      return Status::parse_error(
          "triangle " + std::to_string(i / 3) + " has out-of-range vertex index " +
          std::to_string(mesh.indices[i]) + " (" + std::to_string(vertex_count) + " vertices)");
    }
    used[mesh.indices[i]] = 1;
  }
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    if (!std::isfinite(mesh.positions[i]) && used[i / 3]) {
      const float* p = &mesh.positions[i - i % 3];
      char buf[96];
      std::snprintf(buf, sizeof buf, " (%g %g %g)", p[0], p[1], p[2]);
      return Status::parse_error("vertex " + std::to_string(i / 3) +
                                 " has a NaN or Inf coordinate" + buf);
    }
  }
  return Status::ok();
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

// Writes a file through a block buffer, so that a large mesh is not held a second time in
// memory as its encoding (on knot-1m that copy was a fifth of `decode`'s page faults).
class BlockWriter {
 public:
  static constexpr size_t kBlock = size_t(1) << 20;
  explicit BlockWriter(std::FILE* file) : file_(file) { buf_.reserve(kBlock + 64); }
  std::string& buffer() { return buf_; }
  void flush_if_full() {
    if (buf_.size() >= kBlock) flush();
  }
  // Large arrays go to the file as they are, without passing through the buffer.
  void write_direct(const void* data, size_t n) {
    flush();
    if (ok_ && n > 0 && std::fwrite(data, 1, n, file_) != n) ok_ = false;
  }
  bool finish() {
    flush();
    return ok_;
  }

 private:
  void flush() {
    if (ok_ && !buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), file_) != buf_.size()) {
      ok_ = false;
    }
    buf_.clear();
  }
  std::FILE* file_;
  std::string buf_;
  bool ok_ = true;
};

void put_u32_le(char* out, uint32_t v) {
  out[0] = char(v);
  out[1] = char(v >> 8);
  out[2] = char(v >> 16);
  out[3] = char(v >> 24);
}

void encode_ply(const Mesh& mesh, BlockWriter& w) {
  std::string& out = w.buffer();
  out += "ply\nformat binary_little_endian 1.0\ncomment written by pmstream\n";
  out += "element vertex " + std::to_string(mesh.vertex_count()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  out += "element face " + std::to_string(mesh.face_count()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  if constexpr (std::endian::native == std::endian::little) {
    w.write_direct(mesh.positions.data(), 4 * mesh.positions.size());
  } else {
    for (float f : mesh.positions) {
      char b[4];
      put_u32_le(b, std::bit_cast<uint32_t>(f));
      out.append(b, 4);
      w.flush_if_full();
    }
  }
  for (size_t t = 0; t < mesh.face_count(); ++t) {
    char record[13];
    record[0] = char(3);
    for (int c = 0; c < 3; ++c) put_u32_le(record + 1 + 4 * c, mesh.indices[3 * t + c]);
    out.append(record, sizeof record);
    w.flush_if_full();
  }
}

void append_float(std::string* out, float f) {
  char buf[32];
  // Shortest representation that reads back to the same float.
  const auto r = std::to_chars(buf, buf + sizeof buf, f);
  out->append(buf, r.ptr);
}

void encode_obj(const Mesh& mesh, BlockWriter& w) {
  std::string& out = w.buffer();
  out += "# written by pmstream\n";
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    out += 'v';
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      append_float(&out, mesh.positions[3 * v + c]);
    }
    out += '\n';
    w.flush_if_full();
  }
  char buf[16];
  for (size_t t = 0; t < mesh.face_count(); ++t) {
    out += 'f';
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      const auto r = std::to_chars(buf, buf + sizeof buf, uint64_t(mesh.indices[3 * t + c]) + 1);
      out.append(buf, r.ptr);
    }
    out += '\n';
    w.flush_if_full();
  }
}

}  // namespace

namespace mesh_io {

Result<std::string> read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Status::io_error("cannot read: is a directory");
  }
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) return Status::io_error(std::string("cannot open: ") + std::strerror(errno));
  if (std::fseek(file.get(), 0, SEEK_END) != 0) {
    return Status::io_error(std::string("cannot seek: ") + std::strerror(errno));
  }
  const long size = std::ftell(file.get());
  if (size < 0) return Status::io_error(std::string("cannot tell size: ") + std::strerror(errno));
  std::rewind(file.get());
  std::string data(size_t(size), '\0');
  if (size > 0 && std::fread(data.data(), 1, data.size(), file.get()) != data.size()) {
    return Status::io_error(std::string("read failed: ") + std::strerror(errno));
  }
  return data;
}

std::string attribute_kind(std::string_view name) {
  std::string n(name);
  for (char& c : n) c = char(std::tolower(static_cast<unsigned char>(c)));
  const auto starts = [&n](std::string_view prefix) { return n.rfind(prefix, 0) == 0; };
  if (n == "nx" || n == "ny" || n == "nz" || starts("normal")) return "normals";
  if (n == "u" || n == "v" || n == "s" || n == "t" || starts("texture") || starts("texcoord") ||
      starts("uv") || starts("tex_")) {
    return "texture coordinates";
  }
  if (n == "red" || n == "green" || n == "blue" || n == "alpha" || n == "r" || n == "g" || n == "b" ||
      starts("color") || starts("colour") || starts("diffuse_")) {
    return "colors";
  }
  return "";
}

}  // namespace mesh_io

namespace {

// Sorted, each once, and short enough for a summary line whatever the file's names: each at
// most 48 characters, printable ASCII, and at most 12 entries.
void bound_ignored(std::vector<std::string>* ignored) {
  constexpr size_t kMaxName = 48, kMaxEntries = 12;
  for (std::string& what : *ignored) {
    if (what.size() > kMaxName) what = what.substr(0, kMaxName - 3) + "...";
    for (char& c : what) {
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7F) c = '?';
    }
  }
  std::sort(ignored->begin(), ignored->end());
  ignored->erase(std::unique(ignored->begin(), ignored->end()), ignored->end());
  if (ignored->size() > kMaxEntries) {
    const size_t more = ignored->size() - (kMaxEntries - 1);
    ignored->resize(kMaxEntries - 1);
    ignored->push_back(std::to_string(more) + " more");
  }
}

}  // namespace

Result<Mesh> read_mesh(const std::string& path) {
  const Format format = format_of(path);
  if (format == Format::kUnknown) {
    return unknown_extension(path, ".obj, .ply, .stl, .off, .gltf or .glb");
  }
  Result<std::string> data = mesh_io::read_file(path);
  if (!data) return data.status().with_context(path);
  // Said plainly, rather than as each format's complaint about a missing header or magic (a
  // failed download or a full disk leaves such files behind).
  if (data->empty()) return Status::parse_error("the file is empty (0 bytes)").with_context(path);
  const std::string_view bytes = *data;
  Result<Mesh> mesh = Status::internal("unreachable");
  switch (format) {
    case Format::kObj:
      mesh = mesh_io::parse_obj(bytes);
      break;
    case Format::kPly:
      mesh = mesh_io::parse_ply(bytes);
      break;
    case Format::kStl:
      mesh = mesh_io::parse_stl(bytes);
      break;
    case Format::kOff:
      mesh = mesh_io::parse_off(bytes);
      break;
    case Format::kGltf:
    case Format::kGlb: {
      const std::string dir = std::filesystem::path(path).parent_path().string();
      mesh = mesh_io::parse_gltf(bytes, format == Format::kGlb, dir);
      break;
    }
    case Format::kUnknown:
      break;
  }
  if (!mesh) return mesh.status().with_context(path);
  const Status valid = validate(*mesh);
  if (!valid) return valid.with_context(path);
  bound_ignored(&mesh->ignored);
  return mesh;
}

Status write_mesh(const std::string& path, const Mesh& mesh) {
  const Format format = format_of(path);
  if (format != Format::kPly && format != Format::kObj)
    return unknown_extension(path, ".ply or .obj");
  if (mesh.positions.size() % 3 != 0 || mesh.indices.size() % 3 != 0) {
    return Status::invalid_argument(path + ": mesh arrays are not a multiple of 3 long");
  }
  for (size_t i = 0; i < mesh.indices.size(); ++i) {
    if (mesh.indices[i] >= mesh.vertex_count()) {
      return Status::invalid_argument(path + ": triangle " + std::to_string(i / 3) +
                                      " has out-of-range vertex index " +
                                      std::to_string(mesh.indices[i]));
    }
  }
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "wb"));
  if (!file) return Status::io_error(path + ": cannot open for writing: " + std::strerror(errno));
  BlockWriter writer(file.get());
  if (format == Format::kPly) {
    encode_ply(mesh, writer);
  } else {
    encode_obj(mesh, writer);
  }
  if (!writer.finish()) return Status::io_error(path + ": write failed: " + std::strerror(errno));
  // fclose flushes; a full disk may only show up here.
  if (std::fclose(file.release()) != 0) {
    return Status::io_error(path + ": write failed on close: " + std::strerror(errno));
  }
  return Status::ok();
}

}  // namespace pm
