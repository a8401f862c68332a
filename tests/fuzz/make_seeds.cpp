// Writes the seed corpora of the fuzzers: real .pm streams built from small meshes and the
// bundled sample (with partial, truncated and padded variants) for pm_decode_fuzzer, and small
// mesh files in every supported format for mesh_read_fuzzer, and WebSocket server byte streams
// for ws_frames_fuzzer. Each seed starts with the
// fuzzer's control byte (see the fuzzers' header comments).
//
// Usage: pm_fuzz_seeds OUT_DIR SAMPLE_PLY
//   writes OUT_DIR/pm_decode/*, OUT_DIR/mesh_read/* and OUT_DIR/ws_frames/* (every seed is
//   under 100 KB).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/checksum.h"
#include "common/mesh_clean.h"
#include "common/mesh_io.h"
#include "common/mesh_io_internal.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "draco/compression/encode.h"
#include "draco/mesh/triangle_soup_mesh_builder.h"
#include "proto/byte_writer.h"
#include "proto/pm_file.h"
#include "proto/pm_format.h"
#include "test_meshes.h"

namespace pm {
namespace {

namespace fs = std::filesystem;

int g_written = 0;

void write_seed(const fs::path& dir, const std::string& name, uint8_t control,
                std::string_view bytes) {
  std::ofstream out(dir / name, std::ios::binary);
  out.put(char(control));
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "pm_fuzz_seeds: cannot write %s\n", (dir / name).c_str());
    std::exit(1);
  }
  ++g_written;
}

std::string_view as_chars(const std::vector<uint8_t>& v) {
  return {reinterpret_cast<const char*>(v.data()), v.size()};
}

// --- .pm streams ----------------------------------------------------------------------------

Result<ProgressiveMesh> build_pm(const Mesh& input, int bits, CollapseMode mode,
                                 uint32_t* checksum) {
  PM_ASSIGN_OR_RETURN(Mesh cleaned, clean_mesh(input, nullptr));
  PM_ASSIGN_OR_RETURN(Quantizer q, fit_quantizer(cleaned, bits));
  BuildOptions options;
  options.mode = mode;
  PM_ASSIGN_OR_RETURN(ProgressiveMesh pm, build_progressive_mesh(quantize(cleaned, q), q, options));
  PM_ASSIGN_OR_RETURN(*checksum, finest_lod_checksum(pm));
  return pm;
}

// A well-formed optional chunk, which decoders must skip.
std::vector<uint8_t> optional_chunk() {
  std::vector<uint8_t> bytes;
  ByteWriter w(&bytes);
  const size_t start = begin_chunk(w, fourcc('n', 'o', 't', 'e'));
  for (char c : std::string_view("seed")) w.write_u8(uint8_t(c));
  end_chunk(w, start);
  return bytes;
}

// The stream, plus cuts at chunk boundaries (valid partial streams), inside a chunk
// (truncation) and an optional chunk spliced in after HEAD.
void write_pm_variants(const fs::path& dir, const std::string& name, const ProgressiveMesh& pm,
                       uint32_t checksum, const EncodeOptions& options) {
  const std::vector<uint8_t> bytes = encode_pm(pm, checksum, options);
  DecodeInfo info;
  if (!decode_pm(bytes.data(), bytes.size(), &info).is_ok() || info.chunks.size() < 3) {
    std::fprintf(stderr, "pm_fuzz_seeds: %s does not decode\n", name.c_str());
    std::exit(1);
  }
  const std::vector<ChunkSpan>& chunks = info.chunks;
  auto prefix = [&](uint64_t n) { return as_chars(bytes).substr(0, n); };
  write_seed(dir, name + ".pm", 0, as_chars(bytes));
  write_seed(dir, name + "-bytewise.pm", 1, as_chars(bytes));
  write_seed(dir, name + "-slices.pm", 2 | 8, as_chars(bytes));  // 8: fix CRCs
  // After BASE (chunks[1]) and after the first batch.
  write_seed(dir, name + "-base-only.pm", 3, prefix(chunks[1].offset + chunks[1].size));
  if (chunks.size() > 3) {
    write_seed(dir, name + "-partial.pm", 8, prefix(chunks[2].offset + chunks[2].size));
  }
  // Inside the last batch: a truncation error.
  const ChunkSpan& last = chunks[chunks.size() - 2];
  write_seed(dir, name + "-truncated.pm", 2, prefix(last.offset + last.size / 2));
  std::vector<uint8_t> spliced(bytes.begin(), bytes.begin() + long(chunks[1].offset));
  const std::vector<uint8_t> note = optional_chunk();
  spliced.insert(spliced.end(), note.begin(), note.end());
  spliced.insert(spliced.end(), bytes.begin() + long(chunks[1].offset), bytes.end());
  write_seed(dir, name + "-optional-chunk.pm", 8, as_chars(spliced));
}

void write_pm_seeds(const fs::path& dir, const Mesh& bunny) {
  struct Source {
    std::string name;
    Mesh mesh;
    int bits;
    CollapseMode mode;
  };
  const std::vector<Source> sources = {
      {"tetrahedron", test::tetrahedron(), 10, CollapseMode::kFull},
      {"plane", test::grid_plane(3), 12, CollapseMode::kHalfEdge},  // borders: one-wing splits
      {"cube", test::subdivided_cube(2), 14, CollapseMode::kFull},
      {"sphere", test::uv_sphere(5, 8), 14, CollapseMode::kFull},
      {"cylinder", test::open_cylinder(3, 8), 16, CollapseMode::kHalfEdge},
      {"bunny", bunny, 14, CollapseMode::kFull},
  };
  for (const Source& s : sources) {
    uint32_t checksum = 0;
    Result<ProgressiveMesh> pm = build_pm(s.mesh, s.bits, s.mode, &checksum);
    if (!pm.is_ok()) {
      std::fprintf(stderr, "pm_fuzz_seeds: %s: %s\n", s.name.c_str(),
                   pm.status().message().c_str());
      std::exit(1);
    }
    // Small batches give the small meshes several VSPL chunks; the bunny keeps the defaults.
    EncodeOptions options = s.name == "bunny" ? EncodeOptions{} : EncodeOptions{2, 2, 16};
    write_pm_variants(dir, s.name, *pm, checksum, options);  // coded VSPL batches (the default)
    EncodeOptions raw = options;
    raw.vsplit_encoding = VsplitEncoding::kRaw;
    write_seed(dir, s.name + "-raw.pm", 0, as_chars(encode_pm(*pm, checksum, raw)));
    write_seed(dir, s.name + "-raw-slices.pm", 2 | 8, as_chars(encode_pm(*pm, checksum, raw)));
#if __has_include("proto/draco_base.h")
    // A Draco BASE chunk: with control bit 3 (fix CRCs) mutations reach Draco's decoder.
    options.base_encoding = BaseEncoding::kDraco;
    Result<std::vector<uint8_t>> draco = encode_pm_file(*pm, options);
    if (!draco.is_ok()) {
      std::fprintf(stderr, "pm_fuzz_seeds: %s (Draco base): %s\n", s.name.c_str(),
                   draco.status().message().c_str());
      std::exit(1);
    }
    write_seed(dir, s.name + "-draco.pm", 8, as_chars(*draco));
    write_seed(dir, s.name + "-draco-slices.pm", 2 | 8, as_chars(*draco));
#endif
  }
}

// --- mesh files -----------------------------------------------------------------------------

// Control bytes of mesh_read_fuzzer: the format, and 14 quantization bits (kBits[3]).
enum : uint8_t { kObj = 0, kPly = 1, kStl = 2, kGltf = 3, kGlb = 4, kOff = 5, kBits14 = 3 << 5 };

std::string base64(std::string_view in) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < in.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
    if (i + 2 < in.size()) v |= uint32_t(uint8_t(in[i + 2]));
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += i + 1 < in.size() ? kAlphabet[v >> 6 & 63] : '=';
    out += i + 2 < in.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

template <typename T>
void append_le(std::string* out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // the generator runs on little-endian hosts only
  out->append(b, sizeof(T));
}

// A binary buffer with float positions then uint16 indices, and the glTF JSON describing it.
std::string gltf_json(const Mesh& m, const std::string& buffer_entry, size_t pos_bytes,
                      size_t index_bytes, const std::string& extra_node_fields) {
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (size_t i = 0; i < m.positions.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], m.positions[i]);
    hi[i % 3] = std::max(hi[i % 3], m.positions[i]);
  }
  auto vec = [](const float* v) {
    return "[" + std::to_string(v[0]) + "," + std::to_string(v[1]) + "," + std::to_string(v[2]) +
           "]";
  };
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],)"
         R"("nodes":[{"mesh":0)" +
         extra_node_fields +
         R"(}],)"
         R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],)"
         R"("buffers":[)" +
         buffer_entry +
         R"(],)"
         R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" +
         std::to_string(pos_bytes) + R"(},{"buffer":0,"byteOffset":)" + std::to_string(pos_bytes) +
         R"(,"byteLength":)" + std::to_string(index_bytes) +
         R"(}],"accessors":[{"bufferView":0,"componentType":5126,"count":)" +
         std::to_string(m.vertex_count()) + R"(,"type":"VEC3","min":)" + vec(lo) + R"(,"max":)" +
         vec(hi) + R"(},{"bufferView":1,"componentType":5123,"count":)" +
         std::to_string(m.indices.size()) + R"(,"type":"SCALAR"}]})";
}

std::string gltf_buffer(const Mesh& m, size_t* pos_bytes, size_t* index_bytes) {
  std::string bin;
  for (float f : m.positions) append_le(&bin, f);
  *pos_bytes = bin.size();
  for (uint32_t i : m.indices) append_le(&bin, uint16_t(i));
  *index_bytes = bin.size() - *pos_bytes;
  while (bin.size() % 4 != 0) bin += '\0';
  return bin;
}

std::string glb(std::string json, std::string bin) {
  while (json.size() % 4 != 0) json += ' ';
  std::string out = "glTF";
  append_le(&out, uint32_t(2));
  append_le(&out, uint32_t(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size())));
  append_le(&out, uint32_t(json.size()));
  append_le(&out, uint32_t(0x4E4F534A));  // "JSON"
  out += json;
  if (!bin.empty()) {
    append_le(&out, uint32_t(bin.size()));
    append_le(&out, uint32_t(0x004E4942));  // "BIN\0"
    out += bin;
  }
  return out;
}

// A GLB whose primitive is KHR_draco_mesh_compression data, so the fuzzer reaches Draco.
std::string draco_glb(const Mesh& m, int speed) {
  draco::TriangleSoupMeshBuilder builder;
  builder.Start(int(m.face_count()));
  const int att = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    const float* p[3];
    for (int k = 0; k < 3; ++k) p[k] = &m.positions[3 * m.indices[3 * f + k]];
    builder.SetAttributeValuesForFace(att, draco::FaceIndex(f), p[0], p[1], p[2]);
  }
  std::unique_ptr<draco::Mesh> dm = builder.Finalize();
  draco::Encoder encoder;
  encoder.SetSpeedOptions(speed, speed);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 11);
  draco::EncoderBuffer buffer;
  if (!dm || !encoder.EncodeMeshToBuffer(*dm, &buffer).ok()) {
    std::fprintf(stderr, "pm_fuzz_seeds: Draco encoding failed\n");
    std::exit(1);
  }
  std::string bin(buffer.data(), buffer.size());
  const size_t length = bin.size();
  while (bin.size() % 4 != 0) bin += '\0';
  const std::string json =
      R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],)"
      R"("nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},)"
      R"("extensions":{"KHR_draco_mesh_compression":{"bufferView":0,)"
      R"("attributes":{"POSITION":)" +
      std::to_string(dm->attribute(att)->unique_id()) + R"(}}}}]}],"buffers":[{"byteLength":)" +
      std::to_string(bin.size()) + R"(}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" +
      std::to_string(length) + R"(}]})";
  return glb(json, bin);
}

std::string ascii_ply(const Mesh& m) {
  std::string out =
      "ply\nformat ascii 1.0\ncomment seed\nelement vertex " + std::to_string(m.vertex_count()) +
      "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
      std::to_string(m.face_count()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    for (int c = 0; c < 3; ++c)
      out += std::to_string(m.positions[3 * v + c]) + (c < 2 ? " " : "\n");
  }
  for (size_t f = 0; f < m.face_count(); ++f) {
    out += "3";
    for (int c = 0; c < 3; ++c) out += " " + std::to_string(m.indices[3 * f + c]);
    out += "\n";
  }
  return out;
}

// Big-endian, double positions, ushort list counts, an extra property: the less common paths.
std::string big_endian_ply(const Mesh& m) {
  std::string out =
      "ply\nformat binary_big_endian 1.0\nelement vertex " + std::to_string(m.vertex_count()) +
      "\nproperty double x\nproperty double y\nproperty double z\n"
      "property uchar red\nelement face " +
      std::to_string(m.face_count()) + "\nproperty list ushort uint vertex_index\nend_header\n";
  auto put_be = [&](const void* p, size_t n) {
    for (size_t i = 0; i < n; ++i) out += static_cast<const char*>(p)[n - 1 - i];
  };
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    for (int c = 0; c < 3; ++c) {
      const double d = m.positions[3 * v + c];
      put_be(&d, 8);
    }
    out += char(200);
  }
  for (size_t f = 0; f < m.face_count(); ++f) {
    const uint16_t n = 3;
    put_be(&n, 2);
    for (int c = 0; c < 3; ++c) put_be(&m.indices[3 * f + c], 4);
  }
  return out;
}

std::string ascii_stl(const Mesh& m) {
  std::string out = "solid seed\n";
  for (size_t f = 0; f < m.face_count(); ++f) {
    out += " facet normal 0 0 1\n  outer loop\n";
    for (int k = 0; k < 3; ++k) {
      const float* p = &m.positions[3 * m.indices[3 * f + k]];
      out += "   vertex " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " +
             std::to_string(p[2]) + "\n";
    }
    out += "  endloop\n endfacet\n";
  }
  return out + "endsolid seed\n";
}

// An ASCII OFF file: `keyword` then the counts (glued to it if it has no line end, as ModelNet
// writes them), with `vertex_extra` (normals, colours) after each vertex's x y z.
std::string off_text(const Mesh& m, const std::string& keyword, const std::string& vertex_extra) {
  std::string out = keyword + std::to_string(m.vertex_count()) + " " +
                    std::to_string(m.face_count()) + " 0\n";
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    for (int c = 0; c < 3; ++c) out += std::to_string(m.positions[3 * v + c]) + " ";
    out += vertex_extra + "\n";
  }
  for (size_t f = 0; f < m.face_count(); ++f) {
    out += "3";
    for (int c = 0; c < 3; ++c) out += " " + std::to_string(m.indices[3 * f + c]);
    out += "\n";
  }
  return out;
}

void append_be(std::string* out, uint32_t v) {
  for (int k = 3; k >= 0; --k) out->push_back(char((v >> (8 * k)) & 0xff));
}

// A binary OFF file (big-endian words), with `vertex_extra` floats after each x y z and one
// colour float after each face.
std::string binary_off(const Mesh& m, const std::string& keyword, int vertex_extra) {
  std::string out = keyword + " BINARY\n";
  auto f32 = [&out](float x) {
    uint32_t u;
    std::memcpy(&u, &x, 4);
    append_be(&out, u);
  };
  append_be(&out, uint32_t(m.vertex_count()));
  append_be(&out, uint32_t(m.face_count()));
  append_be(&out, 0);
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    for (int c = 0; c < 3; ++c) f32(m.positions[3 * v + c]);
    for (int k = 0; k < vertex_extra; ++k) f32(1);
  }
  for (size_t f = 0; f < m.face_count(); ++f) {
    append_be(&out, 3);
    for (int c = 0; c < 3; ++c) append_be(&out, m.indices[3 * f + c]);
    append_be(&out, 1);
    f32(0.5f);
  }
  return out;
}

std::string binary_stl(const Mesh& m) {
  std::string out(80, ' ');
  out.replace(0, 10, "binary STL");
  append_le(&out, uint32_t(m.face_count()));
  for (size_t f = 0; f < m.face_count(); ++f) {
    for (int c = 0; c < 3; ++c) append_le(&out, 0.0f);
    for (int k = 0; k < 3; ++k) {
      for (int c = 0; c < 3; ++c) append_le(&out, m.positions[3 * m.indices[3 * f + k] + c]);
    }
    append_le(&out, uint16_t(0));
  }
  return out;
}

// A 4 x 3 grid of vertices in z = 0 as two triangle strips, one per band of quads, in a PLY
// `tristrips` element (Stanford zipper style). ASCII and big-endian uint lists: the strips are
// separated by -1 (0xffffffff). Little-endian int lists: they are joined into one strip by
// repeating the end of the first and the start of the second (four degenerate join triangles,
// which clean_mesh drops and counts), and a second list item holds one more strip.
std::string strip_ply(bool binary, bool big_endian) {
  std::vector<int64_t> strips;
  for (int band = 0; band < 2; ++band) {
    if (band == 1) {
      if (binary && !big_endian) {
        strips.push_back(strips.back());
        strips.push_back(4 * band);
      } else {
        strips.push_back(-1);
      }
    }
    for (int x = 0; x < 4; ++x) strips.insert(strips.end(), {4 * band + x, 4 * (band + 1) + x});
  }
  const bool little = binary && !big_endian;
  const std::vector<int64_t> extra = {0, 5, 1};  // across the first band: cut, flipped, split
  const char* format =
      !binary ? "ascii" : big_endian ? "binary_big_endian" : "binary_little_endian";
  std::string out = std::string("ply\nformat ") + format +
                    " 1.0\ncomment zipper output\nelement vertex 12\nproperty float x\n"
                    "property float y\nproperty float z\nelement tristrips " +
                    (little ? "2" : "1") + "\nproperty list " +
                    (big_endian ? "uchar uint" : "int int") + " vertex_indices\nend_header\n";
  auto put = [&](uint32_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) {
      out += char(big_endian ? v >> (8 * (bytes - 1 - i)) : v >> (8 * i));
    }
  };
  for (int v = 0; v < 12; ++v) {
    const float xyz[3] = {float(v % 4), float(v / 4), 0};
    for (float c : xyz) {
      if (binary) {
        uint32_t bits;
        std::memcpy(&bits, &c, 4);
        put(bits, 4);
      } else {
        out += std::to_string(int(c)) + (&c == &xyz[2] ? "\n" : " ");
      }
    }
  }
  const std::vector<int64_t>* lists[] = {&strips, &extra};
  for (const std::vector<int64_t>* list : std::span(lists, little ? 2 : 1)) {
    if (binary) {
      put(uint32_t(list->size()), big_endian ? 1 : 4);
      for (int64_t i : *list) put(uint32_t(i), 4);
    } else {
      out += std::to_string(list->size());
      for (int64_t i : *list) out += " " + std::to_string(i);
      out += "\n";
    }
  }
  return out;
}

// Every "\n" of text replaced by a lone "\r" (old Mac line ends) or by a blank (one line).
std::string with_line_ends(std::string text, char end) {
  for (char& c : text) {
    if (c == '\n') c = end;
  }
  return text;
}

// What write_mesh writes, through a temporary file in dir.
std::string written(const fs::path& dir, const Mesh& m, const std::string& ext) {
  const fs::path tmp = dir / ("tmp-written" + ext);
  if (!write_mesh(tmp.string(), m).is_ok()) std::exit(1);
  Result<std::string> bytes = mesh_io::read_file(tmp.string());
  fs::remove(tmp);
  if (!bytes.is_ok()) std::exit(1);
  return *bytes;
}

void write_mesh_seeds(const fs::path& dir, const std::string& bunny_bytes) {
  const Mesh tet = test::tetrahedron();
  const Mesh cube = test::subdivided_cube(2);
  const Mesh sphere = test::uv_sphere(4, 6);
  const Mesh plane = test::grid_plane(2);

  write_seed(dir, "bunny-lowres.ply", kPly | kBits14, bunny_bytes);
  write_seed(dir, "tetrahedron-ascii.ply", kPly | kBits14, ascii_ply(tet));
  write_seed(dir, "cube-big-endian.ply", kPly | (1 << 5), big_endian_ply(cube));
  write_seed(dir, "sphere-binary.ply", kPly | kBits14 | 8, written(dir, sphere, ".ply"));
  write_seed(dir, "grid-tristrips-ascii.ply", kPly | kBits14, strip_ply(false, false));
  write_seed(dir, "grid-tristrips-le.ply", kPly | kBits14 | 16, strip_ply(true, false));
  write_seed(dir, "grid-tristrips-be.ply", kPly | (1 << 5), strip_ply(true, true));
  write_seed(dir, "tetrahedron-cr.ply", kPly | kBits14, with_line_ends(ascii_ply(tet), '\r'));

  write_seed(dir, "sphere.obj", kObj | kBits14, written(dir, sphere, ".obj"));
  // Quads and a pentagon (fan-triangulated), v/vt/vn corners, negative indices, ignored lines.
  write_seed(dir, "mixed.obj", kObj | kBits14 | 16,
             "# seed\nmtllib x.mtl\no box\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
             "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvt 0 0\nvn 0 0 1\ng sides\nusemtl m\ns 1\n"
             "f 1/1/1 4/1/1 3/1/1 2/1/1\nf 5//1 6//1 7//1 8//1\nf -8 -7 -3 -4\n"
             "f 2/1 3/1 7/1 6/1\nf 3 4 8 7\nf 4 1 5 8 8\nl 1 2\n");

  // A pyramid with CR-only line ends; its quad is a continued line.
  write_seed(dir, "quad-cr.obj", kObj | kBits14,
             "# mac\rv 0 0 0\rv 1 0 0\rv 1 1 0\rv 0 1 0\rv 0 0 1\rf 4 3 \\\r2 1\rf 1 2 5\r"
             "f 2 3 5\rf 3 4 5\rf 4 1 5\r");

  write_seed(dir, "tetrahedron-ascii.stl", kStl | kBits14, ascii_stl(tet));
  write_seed(dir, "tetrahedron-one-line.stl", kStl | kBits14,
             with_line_ends(ascii_stl(tet), ' '));
  write_seed(dir, "cube-binary.stl", kStl | kBits14 | 8, binary_stl(cube));

  write_seed(dir, "sphere.off", kOff | kBits14, off_text(sphere, "OFF\n", ""));
  // ModelNet's glued header; COFF colours after vertices and faces, comments, a pentagon.
  write_seed(dir, "cube-modelnet.off", kOff | kBits14 | 16, off_text(cube, "OFF", ""));
  write_seed(dir, "tetrahedron-colors.off", kOff | (1 << 5),
             "# seed\nCOFF\n6 3 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255 # red\n"
             "1 1 0 0 0 255 255\n0 1 0 9 9 9 9\n0.5 0.5 1 1 1 1 1\n\n0 0 -1 0 0 0 0\n"
             "5 0 1 2 3 5 0.5 0.5 0.5 1\n3 0 4 1\n4 1 4 2 3 1 1 1\n");
  write_seed(dir, "tetrahedron-noff-cr.off", kOff | kBits14,
             with_line_ends(off_text(tet, "NOFF\n", " 0 0 1"), '\r'));
  write_seed(dir, "sphere-binary.off", kOff | kBits14, binary_off(sphere, "OFF", 0));
  write_seed(dir, "cube-binary-cn.off", kOff | kBits14, binary_off(cube, "CNOFF", 7));

  size_t pos_bytes = 0, index_bytes = 0;
  const std::string bin = gltf_buffer(cube, &pos_bytes, &index_bytes);
  const std::string data_uri = R"({"byteLength":)" + std::to_string(bin.size()) +
                               R"(,"uri":"data:application/octet-stream;base64,)" + base64(bin) +
                               R"("})";
  write_seed(dir, "cube-data-uri.gltf", kGltf | kBits14,
             gltf_json(cube, data_uri, pos_bytes, index_bytes, ""));
  // Node transforms: a mirroring scale reverses the winding.
  write_seed(dir, "cube-trs.gltf", kGltf | (2 << 5),
             gltf_json(cube, data_uri, pos_bytes, index_bytes,
                       R"(,"translation":[1,2,3],"rotation":[0,0,0.7071068,0.7071068],)"
                       R"("scale":[-1,1,2])"));
  const std::string bin_entry = R"({"byteLength":)" + std::to_string(bin.size()) + "}";
  write_seed(dir, "cube.glb", kGlb | kBits14,
             glb(gltf_json(cube, bin_entry, pos_bytes, index_bytes,
                           R"(,"matrix":[2,0,0,0,0,2,0,0,0,0,2,0,1,1,1,1])"),
                 bin));
  // An open mesh (border splits), built with half-edge collapses.
  const std::string plane_bin = gltf_buffer(plane, &pos_bytes, &index_bytes);
  const std::string plane_entry = R"({"byteLength":)" + std::to_string(plane_bin.size()) + "}";
  write_seed(dir, "plane.glb", kGlb | kBits14 | 16,
             glb(gltf_json(plane, plane_entry, pos_bytes, index_bytes, ""), plane_bin));
  write_seed(dir, "sphere-draco-edgebreaker.glb", kGlb | kBits14, draco_glb(sphere, 5));
  write_seed(dir, "sphere-draco-sequential.glb", kGlb | kBits14, draco_glb(sphere, 10));
}

// A server's frame (unmasked), with the shortest length encoding unless `len_bytes` asks for 2
// or 8 extended length bytes.
std::string ws_frame(uint8_t first, std::string_view payload, int len_bytes = 0) {
  std::string f(1, char(first));
  const uint64_t n = payload.size();
  if (len_bytes == 8 || (len_bytes == 0 && n > 0xffff)) {
    f += char(127);
    for (int i = 7; i >= 0; --i) f += char((n >> (8 * i)) & 0xff);
  } else if (len_bytes == 2 || n > 125) {
    f += char(126);
    f += char((n >> 8) & 0xff);
    f += char(n & 0xff);
  } else {
    f += char(n);
  }
  return f + std::string(payload);
}

// Server byte streams for ws_frames_fuzzer: a stream's hello, chunks and end, pings, a
// fragmented message, the three length encodings and a close. Control bytes: one slice
// pattern each, and a handler stop every 3 calls in some.
void write_ws_seeds(const fs::path& dir) {
  const std::string hello = R"({"type":"hello","model":"bunny","version":"1.5","bytes":300,"batches":2})";
  const std::string end = R"({"type":"end","reason":"complete","bytes_sent":300,"next_batch":2})";
  const std::string chunk(200, '\x5a'), big(70000, '\x01');
  const std::string close = ws_frame(0x88, std::string("\x03\xe8", 2));
  write_seed(dir, "stream", 0x1c, ws_frame(0x81, hello) + ws_frame(0x82, chunk) +
                                      ws_frame(0x82, "HEAD") + ws_frame(0x81, end) + close);
  write_seed(dir, "stream-bytewise", 0x1d, ws_frame(0x81, hello) + ws_frame(0x82, chunk) + close);
  write_seed(dir, "ping-between", 0x0a, ws_frame(0x82, chunk) + ws_frame(0x89, "abc") +
                                            ws_frame(0x82, "") + ws_frame(0x8a, "") + close);
  write_seed(dir, "fragmented", 0x0b, ws_frame(0x02, "first ") + ws_frame(0x89, "p") +
                                          ws_frame(0x00, "middle ") + ws_frame(0x80, "last") + close);
  write_seed(dir, "lengths", 0x1e, ws_frame(0x82, "short", 2) + ws_frame(0x82, "long", 8) +
                                       ws_frame(0x82, big) + close);
  write_seed(dir, "close-reason", 0x1c, ws_frame(0x88, std::string("\x03\xf0going away", 12)));
}

}  // namespace
}  // namespace pm

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: pm_fuzz_seeds OUT_DIR SAMPLE_PLY\n");
    return 2;
  }
  namespace fs = std::filesystem;
  const fs::path out = argv[1];
  fs::create_directories(out / "pm_decode");
  fs::create_directories(out / "mesh_read");
  fs::create_directories(out / "ws_frames");
  pm::Result<std::string> bunny_bytes = pm::mesh_io::read_file(argv[2]);
  pm::Result<pm::Mesh> bunny = pm::read_mesh(argv[2]);
  if (!bunny_bytes.is_ok() || !bunny.is_ok()) {
    std::fprintf(stderr, "pm_fuzz_seeds: cannot read %s\n", argv[2]);
    return 1;
  }
  pm::write_pm_seeds(out / "pm_decode", *bunny);
  pm::write_mesh_seeds(out / "mesh_read", *bunny_bytes);
  pm::write_ws_seeds(out / "ws_frames");
  std::printf("pm_fuzz_seeds: wrote %d seeds to %s\n", pm::g_written, out.c_str());
  return 0;
}
