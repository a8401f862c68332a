#include "proto/pm_transcode.h"

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <variant>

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
  PmStreamDecoder decoder(options);
  PM_RETURN_IF_ERROR(decoder.feed(data, size));
  PM_RETURN_IF_ERROR(decoder.finish());
  if (!decoder.complete()) {
    return Status::invalid_argument("the stream ends after " +
                                    std::to_string(decoder.batches_received()) +
                                    " batches, without DONE: only a complete stream is rewritten");
  }
  DecodedStream out;
  while (std::optional<PmEvent> event = decoder.next_event()) {
    if (const PmHeader* h = std::get_if<PmHeader>(&*event)) {
      out.header = *h;
      out.pm.quantizer = h->quantizer;
      out.pm.base_error = h->base_error;
      out.pm.base_error_model = h->base_error_model;
      out.pm.vsplits.reserve(h->vsplit_count);
    } else if (QuantizedMesh* base = std::get_if<QuantizedMesh>(&*event)) {
      out.pm.base = std::move(*base);
    } else if (VsplitBatch* batch = std::get_if<VsplitBatch>(&*event)) {
      out.batch_sizes.push_back(uint32_t(batch->vsplits.size()));
      out.pm.vsplits.insert(out.pm.vsplits.end(), batch->vsplits.begin(), batch->vsplits.end());
    }
  }
  for (const ChunkSpan& c : decoder.chunks()) {
    if (c.type == kChunkBase) out.base = c;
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
  if (minor > kPmVersionMinor) {
    return Status::invalid_argument("format " + version_string(kPmVersionMajor, minor) +
                                    " is newer than this encoder (" +
                                    version_string(kPmVersionMajor, kPmVersionMinor) + ")");
  }
  PM_ASSIGN_OR_RETURN(DecodedStream in, decode_complete(data, size));
  EncodeOptions options;
  options.format_minor = minor;
  options.batch_sizes = std::move(in.batch_sizes);
  options.vsplit_encoding = minor == 0 ? VsplitEncoding::kRaw : VsplitEncoding::kCoded;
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
