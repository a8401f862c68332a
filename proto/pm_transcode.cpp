#include "proto/pm_transcode.h"

#include <algorithm>
#include <string>
#include <utility>

#include "proto/byte_reader.h"
#include "proto/pm_format.h"

namespace pm {
namespace {

// What transcode_pm keeps of a decoded stream.
struct DecodedStream {
  PmHeader header;
  ProgressiveMesh pm;
  std::vector<uint32_t> batch_sizes;
  ChunkSpan base;  // where the BASE chunk lies in the input
};

Result<DecodedStream> decode_complete(const uint8_t* data, size_t size) {
  DecodeOptions options;
  options.stream_bytes = size;
  DecodeInfo info;
  Result<ProgressiveMesh> pm = decode_pm(data, size, &info, options);
  if (!pm) return pm.status();
  if (!info.complete) {
    return Status::invalid_argument("the stream ends after " + std::to_string(info.batches_received) +
                                    " batches, without DONE: only a complete stream is rewritten");
  }
  DecodedStream out{info.header, std::move(*pm), {}, {}};
  for (const ChunkSpan& c : info.chunks) {
    if (c.type == kChunkBase) out.base = c;
    if (c.type == kChunkVspl) {  // count: the u32 after first_index (PROTOCOL.md 3.3)
      out.batch_sizes.push_back(load_u32_le(data + c.offset + kChunkPrefixSize + 4));
    }
  }
  return out;
}

}  // namespace

uint16_t minor_needed(const uint8_t* data, const std::vector<ChunkSpan>& chunks) {
  uint16_t minor = 0;
  for (const ChunkSpan& c : chunks) {
    // An accepted VSPL chunk has its encoding byte after the 24 bytes of batch fields.
    if (c.type == kChunkVspl) {
      minor = std::max(minor, minor_of_vsplit_encoding(data[c.offset + kChunkPrefixSize + 24]));
    }
  }
  return minor;
}

Result<std::vector<uint8_t>> transcode_pm(const uint8_t* data, size_t size, uint16_t minor) {
  // The format first (no plan yet, so only it is checked), before the stream is decoded.
  EncodeOptions options;
  options.format_minor = minor;  // 1.0 writes raw batches (write_stream)
  PM_RETURN_IF_ERROR(check_encode_options(options, 0));
  PM_ASSIGN_OR_RETURN(DecodedStream in, decode_complete(data, size));
  options.batch_sizes = std::move(in.batch_sizes);
  PM_RETURN_IF_ERROR(check_encode_options(options, uint32_t(in.pm.vsplits.size())));

  // The BASE chunk goes out as it came: a Draco base is written from its own bitstream, which
  // decodes to exactly this base (re-encoding it could renumber it).
  EncodedBase base;
  const uint8_t* payload = data + in.base.offset + kChunkPrefixSize;
  if (payload[0] == kBaseEncodingDraco) {
    base.encoding = BaseEncoding::kDraco;
    base.bytes.assign(payload + kBasePrefixSize, data + in.base.offset + in.base.size - kChunkCrcSize);
  }
  std::vector<uint8_t> out = encode_pm(in.pm, in.header.finest_checksum, options, base);
  return out;
}

}  // namespace pm
