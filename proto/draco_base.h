// The Draco encoding of the BASE chunk (encoding 1, proto/PROTOCOL.md section 3.2): the base mesh
// as a Draco 2.2 mesh bitstream with edgebreaker connectivity and one POSITION attribute of
// 3 x DT_INT32 that holds the grid values themselves, so Draco codes them losslessly (it
// quantizes only floats) and a decoder gets back exactly the PM's integer grid.
//
// Draco renumbers vertices and faces (and may rotate a face's corners). The PM follows Draco's
// order instead of carrying a mapping table: PM base vertex i is Draco point i, PM base face j is
// Draco face j, corners as Draco decodes them. So the server encodes, decodes its own bitstream
// and renumbers the PM to match (common/pm_renumber.h) before it computes the finest-LOD checksum;
// encode_pm_file() (proto/pm_file.h) does the whole sequence.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/mesh.h"
#include "common/status.h"

namespace pm {

inline constexpr int kDefaultDracoCompressionLevel = 7;  // draco_encoder's default -cl

// Encodes `base` (positions on a grid of `bits` bits, every vertex used by a face, an oriented
// manifold as LodMesh requires) as a Draco mesh. compression_level is draco_encoder's -cl, 0-10
// (Draco speed 10 - level); the bitstream is edgebreaker at every level. Fails with
// kInvalidArgument on bits outside [8, 24], a level outside [0, 10], no face, a position off the
// grid or an index out of range, and with kInternal if Draco refuses the mesh. Draco does not
// merge vertices at equal positions here (no deduplication is run), but it keeps only vertices
// that faces use; the decoded counts are checked by the caller's round trip.
Result<std::vector<uint8_t>> encode_base_draco(
    const QuantizedMesh& base, int bits, int compression_level = kDefaultDracoCompressionLevel);

// Decodes a bitstream from encode_base_draco, treating it as untrusted: before Draco sees it, the
// Draco header and the edgebreaker counts are parsed here and must announce exactly version 2.2,
// a triangle mesh, edgebreaker, no metadata, expected_vertices vertices and expected_faces faces
// (so Draco never sizes its tables from counts other than the header's). After Draco: exactly one
// POSITION attribute of 3 DT_INT32 components, the point and face counts equal the expected ones,
// every index is < expected_vertices, every position in [0, 2^bits), and no byte is left over. Any
// failure, including an exception inside Draco, is a Status (kCorrupt; kTruncated if the bytes end
// inside the header; kInvalidArgument for bits outside [8, 24]), never an abort.
//
// The caller bounds expected_vertices and expected_faces (Draco allocates in proportion to them;
// PmStreamDecoder caps them by what a raw BASE under its payload limit could hold).
//
// Limits, stated honestly: Draco 1.5's decoder is not hardened against crafted bitstreams. The
// BASE chunk is CRC-protected, so damaged bytes never reach it; only a hostile peer that
// computes a valid CRC can feed it crafted data, and the checks above then bound the sizes Draco
// allocates for connectivity but cannot prove that its entropy decoders are memory safe. When
// this was written, every truncation and every single-bit flip of a 199-face and a 1000-face
// base bitstream (30 000 inputs, one process each) failed cleanly or decoded, with no crash or
// hang; most bit flips decode to some mesh, since Draco has no checksum of its own.
Result<QuantizedMesh> decode_base_draco(const uint8_t* data, size_t size, int bits,
                                        uint32_t expected_vertices, uint32_t expected_faces);

}  // namespace pm
