#include "proto/pm_format.h"

#include <cassert>
#include <cmath>
#include <cstdio>

#include "common/crc32c.h"

namespace pm {

std::string version_string(uint16_t major, uint16_t minor) {
  return std::to_string(major) + "." + std::to_string(minor);
}

std::optional<uint16_t> parse_format_version(std::string_view text) {
  const std::string prefix = std::to_string(kPmVersionMajor) + ".";
  if (text.substr(0, prefix.size()) != prefix) return std::nullopt;
  const std::string_view minor = text.substr(prefix.size());
  if (minor.empty() || minor.size() > 5) return std::nullopt;
  uint32_t v = 0;
  for (char c : minor) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + uint32_t(c - '0');
  }
  if (v > UINT16_MAX) return std::nullopt;
  return uint16_t(v);
}

namespace {

bool is_letter(uint8_t c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); }

std::string index_string(uint32_t v) {
  return v == kInvalidIndex ? std::string("absent") : std::to_string(v);
}

Status check_position(const int32_t* p, const Quantizer& q, const std::string& what) {
  for (int a = 0; a < 3; ++a) {
    if (p[a] < 0 || p[a] > q.max_value()) {
      return Status::corrupt(what + " coordinate " + std::to_string(a) + " is " +
                             std::to_string(p[a]) + ", outside [0, " +
                             std::to_string(q.max_value()) + "] for " + std::to_string(q.bits) +
                             "-bit quantization");
    }
  }
  return Status::ok();
}

}  // namespace

bool is_valid_chunk_type(uint32_t type) {
  for (int i = 0; i < 4; ++i) {
    if (!is_letter(uint8_t(type >> (8 * i)))) return false;
  }
  return true;
}

std::string chunk_type_name(uint32_t type) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const uint8_t c = uint8_t(type >> (8 * i));
    if (is_letter(c)) {
      s += char(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02X", c);
      s += buf;
    }
  }
  return s;
}

size_t begin_chunk(ByteWriter& w, uint32_t type) {
  const size_t start = w.size();
  w.write_u32(type);
  w.write_u32(0);  // length, patched by end_chunk
  return start;
}

void end_chunk(ByteWriter& w, size_t start) {
  const size_t length = w.size() - start - kChunkPrefixSize;
  assert(length <= UINT32_MAX);
  w.patch_u32(start + 4, uint32_t(length));
  w.write_u32(crc32c(w.bytes().data() + start, kChunkPrefixSize + length));
}

Status check_header(const PmHeader& h) {
  if (h.version_major != kPmVersionMajor) {
    const std::string mine = version_string(kPmVersionMajor, kPmVersionMinor);
    const std::string theirs = version_string(h.version_major, h.version_minor);
    if (h.version_major > kPmVersionMajor) {
      return Status::unsupported("format version " + theirs + " is newer than this decoder (" +
                                 mine + ")");
    }
    return Status::unsupported("format version " + theirs + " is older than this decoder (" + mine +
                               ") supports");
  }
  const uint32_t unknown_critical = h.flags & kCriticalFlagsMask & ~kKnownFlags;
  if (unknown_critical != 0) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "0x%08X", unsigned(unknown_critical));
    return Status::unsupported(std::string("unknown critical flags ") + buf);
  }
  const Quantizer& q = h.quantizer;
  if (q.bits < kMinQuantBits || q.bits > kMaxQuantBits) {
    return Status::corrupt("quantization bits " + std::to_string(q.bits) + " outside [" +
                           std::to_string(kMinQuantBits) + ", " + std::to_string(kMaxQuantBits) +
                           "]");
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(q.origin[a])) return Status::corrupt("bounding-box origin is not finite");
  }
  if (!std::isfinite(q.step) || !(q.step > 0)) {
    return Status::corrupt("grid step " + std::to_string(q.step) + " is not a positive number");
  }
  if (h.base_vertices == 0) return Status::corrupt("base mesh has no vertices");
  if (uint64_t(h.base_vertices) + h.vsplit_count != h.full_vertices) {
    return Status::corrupt("full vertex count " + std::to_string(h.full_vertices) +
                           " != base vertices " + std::to_string(h.base_vertices) + " + vsplits " +
                           std::to_string(h.vsplit_count));
  }
  // Each split adds one or two faces.
  const uint64_t min_faces = uint64_t(h.base_faces) + h.vsplit_count;
  const uint64_t max_faces = uint64_t(h.base_faces) + 2 * uint64_t(h.vsplit_count);
  if (h.full_faces < min_faces || h.full_faces > max_faces) {
    return Status::corrupt("full face count " + std::to_string(h.full_faces) + " outside [" +
                           std::to_string(min_faces) + ", " + std::to_string(max_faces) + "] for " +
                           std::to_string(h.base_faces) + " base faces and " +
                           std::to_string(h.vsplit_count) + " vsplits");
  }
  if ((h.vsplit_count == 0) != (h.batch_count == 0) || h.batch_count > h.vsplit_count) {
    return Status::corrupt("batch count " + std::to_string(h.batch_count) + " impossible for " +
                           std::to_string(h.vsplit_count) + " vsplits");
  }
  if (!std::isfinite(h.base_error) || !std::isfinite(h.base_error_model)) {
    return Status::corrupt("base error is not finite");
  }
  return Status::ok();
}

Status check_base_mesh(const QuantizedMesh& base, const PmHeader& h) {
  if (base.positions.size() % 3 != 0 || base.indices.size() % 3 != 0) {
    return Status::corrupt("base mesh arrays are not multiples of 3");
  }
  if (base.vertex_count() != h.base_vertices || base.face_count() != h.base_faces) {
    return Status::corrupt("base mesh has " + std::to_string(base.vertex_count()) +
                           " vertices and " + std::to_string(base.face_count()) +
                           " faces, header says " + std::to_string(h.base_vertices) + " and " +
                           std::to_string(h.base_faces));
  }
  for (uint32_t v = 0; v < base.vertex_count(); ++v) {
    PM_RETURN_IF_ERROR(
        check_position(&base.positions[3 * size_t(v)], h.quantizer, "vertex " + std::to_string(v)));
  }
  const uint32_t n = base.vertex_count();
  for (size_t i = 0; i < base.indices.size(); ++i) {
    if (base.indices[i] >= n) {
      return Status::corrupt("face " + std::to_string(i / 3) + " corner " + std::to_string(i % 3) +
                             " has vertex " + std::to_string(base.indices[i]) +
                             " >= vertex count " + std::to_string(n));
    }
  }
  return Status::ok();
}

Status check_vsplit(const VertexSplit& s, uint32_t index, const PmHeader& h) {
  // Built only for a message: this runs once per record.
  const auto name_of = [index] { return "vsplit " + std::to_string(index); };
  // Vertices that exist before split `index`.
  const uint64_t n = uint64_t(h.base_vertices) + index;
  if (s.vs >= n) {
    return Status::corrupt(name_of() + " has vs " + std::to_string(s.vs) + " >= vertex count " +
                           std::to_string(n));
  }
  if (s.vl != kInvalidIndex && s.vl >= n) {
    return Status::corrupt(name_of() + " has vl " + std::to_string(s.vl) + " >= vertex count " +
                           std::to_string(n));
  }
  if (s.vr != kInvalidIndex && s.vr >= n) {
    return Status::corrupt(name_of() + " has vr " + std::to_string(s.vr) + " >= vertex count " +
                           std::to_string(n));
  }
  if (s.vl == kInvalidIndex && s.vr == kInvalidIndex) {
    return Status::corrupt(name_of() + " has neither vl nor vr");
  }
  if (s.vl == s.vr || s.vl == s.vs || s.vr == s.vs) {
    return Status::corrupt(name_of() + " repeats a vertex: vs " + std::to_string(s.vs) + ", vl " +
                           index_string(s.vl) + ", vr " + index_string(s.vr));
  }
  const auto on_grid = [&](const Int3& p) {
    return p[0] >= 0 && p[0] <= h.quantizer.max_value() && p[1] >= 0 &&
           p[1] <= h.quantizer.max_value() && p[2] >= 0 && p[2] <= h.quantizer.max_value();
  };
  if (!on_grid(s.vs_position) || !on_grid(s.vt_position)) {
    PM_RETURN_IF_ERROR(check_position(s.vs_position.data(), h.quantizer, name_of() + " vs position"));
    PM_RETURN_IF_ERROR(check_position(s.vt_position.data(), h.quantizer, name_of() + " vt position"));
  }
  if (!std::isfinite(s.error) || !std::isfinite(s.error_model)) {
    return Status::corrupt(name_of() + " has a non-finite error");
  }
  return Status::ok();
}

PmHeader make_header(const ProgressiveMesh& pm, uint32_t finest_checksum, uint32_t batch_count) {
  PmHeader h;
  h.quantizer = pm.quantizer;
  h.base_vertices = pm.base_vertices();
  h.base_faces = pm.base_faces();
  h.vsplit_count = uint32_t(pm.vsplits.size());
  h.full_vertices = pm.full_vertices();
  uint64_t faces = pm.base_faces();
  for (const VertexSplit& s : pm.vsplits) faces += s.face_count();
  h.full_faces = uint32_t(faces);
  h.batch_count = batch_count;
  h.finest_checksum = finest_checksum;
  h.base_error = pm.base_error;
  h.base_error_model = pm.base_error_model;
  return h;
}

Status validate_pm(const ProgressiveMesh& pm) {
  if (uint64_t(pm.base.vertex_count()) + pm.vsplits.size() > UINT32_MAX) {
    return Status::invalid_argument("too many vertices for 32-bit indices");
  }
  if (uint64_t(pm.base.face_count()) + 2 * uint64_t(pm.vsplits.size()) > UINT32_MAX) {
    return Status::invalid_argument("too many faces for 32-bit indices");
  }
  const PmHeader h = make_header(pm, 0, pm.vsplits.empty() ? 0 : 1);
  PM_RETURN_IF_ERROR(check_header(h));
  PM_RETURN_IF_ERROR(check_base_mesh(pm.base, h).with_context("base mesh"));
  for (size_t i = 0; i < pm.vsplits.size(); ++i) {
    PM_RETURN_IF_ERROR(check_vsplit(pm.vsplits[i], uint32_t(i), h));
  }
  return Status::ok();
}

}  // namespace pm
