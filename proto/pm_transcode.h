// Rewrites a stream for an older decoder: the same meshes, batch for batch, in the encodings of
// an older minor version (proto/PROTOCOL.md section 4). The server does this for a client that
// asks for format 1.M (`format` query parameter, section 6.1).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/status.h"
#include "proto/pm_file.h"

namespace pm {

// The oldest minor version whose decoders read every chunk of a stream that PmStreamDecoder
// accepted, given its chunks (PmStreamDecoder::chunks()): the newest of its VSPL encodings
// (minor_of_vsplit_encoding; the BASE encodings are all in 1.0).
uint16_t minor_needed(const uint8_t* data, const std::vector<ChunkSpan>& chunks);

// The complete stream `data` rewritten as format 1.minor (minor <= kPmVersionMinor): the same
// HEAD fields except version_minor, the BASE chunk as it is, then the same splits in the same
// batches (first index, count, counts and errors after each), coded in the best encoding
// 1.minor has (raw for 1.0), then DONE. Optional chunks are left out. A client decodes it to
// the same meshes with the same finest_checksum, so a resume (from_batch) means the same thing
// in both streams. Fails with kInvalidArgument for a minor this encoder cannot write, and as
// decoding does (naming the byte) if `data` is not a complete valid stream.
Result<std::vector<uint8_t>> transcode_pm(const uint8_t* data, size_t size, uint16_t minor);

}  // namespace pm
