// BASE encoding 1: the base mesh as a Draco bitstream (see draco_base.h, PROTOCOL.md 3.2).
#include "proto/draco_base.h"

#include <exception>
#include <memory>
#include <string>

#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/core/encoder_buffer.h"
#include "draco/mesh/mesh.h"

namespace pm {
namespace {

// The only Draco bitstream this codec writes and reads: Draco 1.5's mesh format 2.2.
constexpr uint8_t kDracoMajor = 2;
constexpr uint8_t kDracoMinor = 2;
constexpr uint8_t kDracoTriangularMesh = 1;       // draco::TRIANGULAR_MESH
constexpr uint8_t kDracoEdgebreaker = 1;          // draco::MESH_EDGEBREAKER_ENCODING
constexpr uint8_t kDracoStandardEdgebreaker = 0;  // traversal types the encoder picks by speed
constexpr uint8_t kDracoValenceEdgebreaker = 2;

Status draco_error(const std::string& what, size_t at) {
  return Status::corrupt("Draco base mesh: " + what + " (Draco byte " + std::to_string(at) + ")");
}

// Draco's unsigned LEB128 varint, at most 5 bytes for a u32.
bool read_varint(const uint8_t* data, size_t size, size_t* pos, uint32_t* out) {
  uint64_t v = 0;
  for (int i = 0; i < 5; ++i) {
    if (*pos >= size) return false;
    const uint8_t b = data[(*pos)++];
    v |= uint64_t(b & 0x7F) << (7 * i);
    if ((b & 0x80) == 0) {
      if (v > UINT32_MAX) return false;
      *out = uint32_t(v);
      return true;
    }
  }
  return false;
}

// Parses what Draco reads before it allocates for connectivity (its header, then the
// edgebreaker counts) and refuses anything but what encode_base_draco writes, with the expected
// counts. Draco sizes its corner table from these counts, so a crafted stream must not get past
// here with larger ones.
Status prevalidate(const uint8_t* data, size_t size, uint32_t vertices, uint32_t faces) {
  static constexpr char kMagic[5] = {'D', 'R', 'A', 'C', 'O'};
  size_t pos = 0;
  auto u8 = [&](uint8_t* out, const char* what) -> Status {
    if (pos >= size) {
      return Status::truncated("Draco base mesh: truncated before " + std::string(what));
    }
    *out = data[pos++];
    return Status::ok();
  };
  auto varint = [&](uint32_t* out, const char* what) -> Status {
    const size_t at = pos;
    if (!read_varint(data, size, &pos, out)) {
      return pos >= size ? Status::truncated("Draco base mesh: truncated in " + std::string(what))
                         : draco_error(std::string("bad varint for ") + what, at);
    }
    return Status::ok();
  };
  for (size_t i = 0; i < sizeof(kMagic); ++i) {
    uint8_t b;
    PM_RETURN_IF_ERROR(u8(&b, "the DRACO signature"));
    if (b != uint8_t(kMagic[i])) {
      return draco_error("not a Draco bitstream (no DRACO signature)", i);
    }
  }
  uint8_t major, minor, type, method, flags_lo, flags_hi, traversal, attribute_data;
  PM_RETURN_IF_ERROR(u8(&major, "the version"));
  PM_RETURN_IF_ERROR(u8(&minor, "the version"));
  if (major != kDracoMajor || minor != kDracoMinor) {
    return draco_error("bitstream version " + std::to_string(major) + "." + std::to_string(minor) +
                           ", expected " + std::to_string(kDracoMajor) + "." +
                           std::to_string(kDracoMinor),
                       5);
  }
  PM_RETURN_IF_ERROR(u8(&type, "the geometry type"));
  if (type != kDracoTriangularMesh) return draco_error("not a triangle mesh", 7);
  PM_RETURN_IF_ERROR(u8(&method, "the encoding method"));
  if (method != kDracoEdgebreaker) return draco_error("connectivity is not edgebreaker", 8);
  PM_RETURN_IF_ERROR(u8(&flags_lo, "the flags"));
  PM_RETURN_IF_ERROR(u8(&flags_hi, "the flags"));
  // No flag (in 2.2 only metadata is defined) is written, so none is accepted.
  if (flags_lo != 0 || flags_hi != 0) return draco_error("flags set (metadata is not allowed)", 9);
  PM_RETURN_IF_ERROR(u8(&traversal, "the edgebreaker type"));
  if (traversal != kDracoStandardEdgebreaker && traversal != kDracoValenceEdgebreaker) {
    return draco_error("unknown edgebreaker type " + std::to_string(traversal), 11);
  }
  uint32_t encoded_vertices, encoded_faces, symbols, split_symbols;
  const size_t vertices_at = pos;
  PM_RETURN_IF_ERROR(varint(&encoded_vertices, "the vertex count"));
  const size_t faces_at = pos;
  PM_RETURN_IF_ERROR(varint(&encoded_faces, "the face count"));
  if (encoded_vertices != vertices) {
    return draco_error("bitstream has " + std::to_string(encoded_vertices) +
                           " vertices, the BASE chunk says " + std::to_string(vertices),
                       vertices_at);
  }
  if (encoded_faces != faces) {
    return draco_error("bitstream has " + std::to_string(encoded_faces) +
                           " faces, the BASE chunk says " + std::to_string(faces),
                       faces_at);
  }
  PM_RETURN_IF_ERROR(u8(&attribute_data, "the attribute data count"));
  // Only positions, which use the main connectivity: no per-attribute seams.
  if (attribute_data != 0) return draco_error("attribute connectivity present", pos - 1);
  const size_t symbols_at = pos;
  PM_RETURN_IF_ERROR(varint(&symbols, "the symbol count"));
  PM_RETURN_IF_ERROR(varint(&split_symbols, "the split symbol count"));
  // Draco adds a vertex per split symbol to its tables; each is a symbol, each symbol a face.
  if (symbols > faces || split_symbols > symbols) {
    return draco_error(std::to_string(symbols) + " symbols and " + std::to_string(split_symbols) +
                           " split symbols for " + std::to_string(faces) + " faces",
                       symbols_at);
  }
  return Status::ok();
}

}  // namespace

Result<std::vector<uint8_t>> encode_base_draco(const QuantizedMesh& base, int bits,
                                               int compression_level) {
  if (bits < 8 || bits > 24) {
    return Status::invalid_argument("Draco base: bits " + std::to_string(bits) +
                                    " outside [8, 24]");
  }
  if (compression_level < 0 || compression_level > 10) {
    return Status::invalid_argument("Draco base: compression level " +
                                    std::to_string(compression_level) + " outside [0, 10]");
  }
  const uint32_t nv = base.vertex_count(), nf = base.face_count();
  if (base.positions.size() != size_t(nv) * 3 || base.indices.size() != size_t(nf) * 3) {
    return Status::invalid_argument("Draco base: arrays are not multiples of 3");
  }
  if (nf == 0) return Status::invalid_argument("Draco base: a mesh with no face (use raw)");
  const int32_t max_value = (int32_t(1) << bits) - 1;
  for (size_t i = 0; i < base.positions.size(); ++i) {
    if (base.positions[i] < 0 || base.positions[i] > max_value) {
      return Status::invalid_argument("Draco base: vertex " + std::to_string(i / 3) +
                                      " is off the " + std::to_string(bits) + "-bit grid");
    }
  }
  for (size_t c = 0; c < base.indices.size(); ++c) {
    if (base.indices[c] >= nv) {
      return Status::invalid_argument("Draco base: face " + std::to_string(c / 3) +
                                      " has an index out of range");
    }
  }

  try {
    // One point per PM vertex with an identity point -> value mapping, and no deduplication:
    // copies of a vertex at one position (from the manifold clean-up) stay distinct points.
    draco::Mesh mesh;
    mesh.set_num_points(nv);
    draco::GeometryAttribute ga;
    ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_INT32, false,
            sizeof(int32_t) * 3, 0);
    const int att_id = mesh.AddAttribute(ga, /*identity_mapping=*/true, nv);
    if (att_id < 0) return Status::internal("Draco base: cannot add the position attribute");
    draco::PointAttribute* att = mesh.attribute(att_id);
    for (uint32_t v = 0; v < nv; ++v) {
      att->SetAttributeValue(draco::AttributeValueIndex(v), &base.positions[3 * size_t(v)]);
    }
    mesh.SetNumFaces(nf);
    for (uint32_t f = 0; f < nf; ++f) {
      draco::Mesh::Face face;
      for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(base.indices[3 * size_t(f) + k]);
      mesh.SetFace(draco::FaceIndex(f), face);
    }

    // Integer attributes are entropy-coded as they are (quantization is for floats only), with
    // the same parallelogram prediction Draco uses for quantized float positions.
    draco::Encoder encoder;
    const int speed = 10 - compression_level;
    encoder.SetSpeedOptions(speed, speed);
    encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
    if (!status.ok()) {
      return Status::internal(std::string("Draco base: encoder failed: ") +
                              status.error_msg_string());
    }
    const uint8_t* bytes = reinterpret_cast<const uint8_t*>(buffer.data());
    return std::vector<uint8_t>(bytes, bytes + buffer.size());
  } catch (const std::exception& e) {
    return Status::internal(std::string("Draco base: encoder threw: ") + e.what());
  }
}

Result<QuantizedMesh> decode_base_draco(const uint8_t* data, size_t size, int bits,
                                        uint32_t expected_vertices, uint32_t expected_faces) {
  if (bits < 8 || bits > 24) {
    return Status::invalid_argument("Draco base: bits " + std::to_string(bits) +
                                    " outside [8, 24]");
  }
  // The counts are checked against the header's before Draco allocates anything for them.
  PM_RETURN_IF_ERROR(prevalidate(data, size, expected_vertices, expected_faces));

  QuantizedMesh out;
  try {
    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char*>(data), size);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) {
      return Status::corrupt(std::string("Draco base mesh: decoder failed: ") +
                             decoded.status().error_msg_string());
    }
    const draco::Mesh& mesh = *decoded.value();
    // The decoder must have read the whole bitstream: trailing bytes mean a different stream.
    if (buffer.remaining_size() != 0) {
      return Status::corrupt("Draco base mesh: " + std::to_string(buffer.remaining_size()) +
                             " bytes after the end of the bitstream");
    }
    // Draco's own counts are not trusted to equal what its header said.
    if (mesh.num_points() != expected_vertices || mesh.num_faces() != expected_faces) {
      return Status::corrupt("Draco base mesh decodes to " + std::to_string(mesh.num_points()) +
                             " vertices and " + std::to_string(mesh.num_faces()) +
                             " faces, the BASE chunk says " + std::to_string(expected_vertices) +
                             " and " + std::to_string(expected_faces));
    }
    if (mesh.num_attributes() != 1) {
      return Status::corrupt("Draco base mesh has " + std::to_string(mesh.num_attributes()) +
                             " attributes, expected positions only");
    }
    const draco::PointAttribute* att = mesh.attribute(0);
    if (att == nullptr || att->attribute_type() != draco::GeometryAttribute::POSITION ||
        att->num_components() != 3 || att->data_type() != draco::DT_INT32) {
      return Status::corrupt("Draco base mesh: the attribute is not 3 x int32 positions");
    }

    const int32_t max_value = (int32_t(1) << bits) - 1;
    out.positions.resize(size_t(expected_vertices) * 3);
    for (uint32_t v = 0; v < expected_vertices; ++v) {
      const draco::AttributeValueIndex avi = att->mapped_index(draco::PointIndex(v));
      if (avi.value() >= att->size()) {
        return Status::corrupt("Draco base mesh: point " + std::to_string(v) + " has no position");
      }
      int32_t* p = &out.positions[3 * size_t(v)];
      att->GetValue(avi, p);
      for (int a = 0; a < 3; ++a) {
        if (p[a] < 0 || p[a] > max_value) {
          return Status::corrupt("Draco base mesh: vertex " + std::to_string(v) + " position " +
                                 std::to_string(p[a]) + " is outside [0, " +
                                 std::to_string(max_value) + "]");
        }
      }
    }
    out.indices.resize(size_t(expected_faces) * 3);
    for (uint32_t f = 0; f < expected_faces; ++f) {
      const draco::Mesh::Face& face = mesh.face(draco::FaceIndex(f));
      for (int k = 0; k < 3; ++k) {
        const uint32_t i = face[k].value();
        if (i >= expected_vertices) {
          return Status::corrupt("Draco base mesh: face " + std::to_string(f) + " uses vertex " +
                                 std::to_string(i) + " >= " + std::to_string(expected_vertices));
        }
        out.indices[3 * size_t(f) + k] = i;
      }
    }
  } catch (const std::exception& e) {
    return Status::corrupt(std::string("Draco base mesh: decoder threw: ") + e.what());
  }
  return out;
}

}  // namespace pm
