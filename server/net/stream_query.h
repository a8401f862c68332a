// The query string of a stream request (proto/PROTOCOL.md section 6.1).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "common/status.h"
#include "proto/pm_format.h"

namespace pm {

// Stop limits of a stream; a limit that is not set does not stop it.
struct StreamLimits {
  std::optional<uint64_t> max_faces;  // stop after the first batch with faces_after >= N
  std::optional<double> max_error;    // stop after the first batch with error_model_after <= E
  std::optional<uint64_t> max_bytes;  // stop before a chunk that would exceed B binary bytes
};

struct StreamQuery {
  StreamLimits limits;
  uint64_t rate = 0;                   // bytes per second asked by the client, 0: no cap
  std::optional<uint32_t> from_batch;  // resume from this batch
  std::optional<uint32_t> checksum;    // finest_checksum the client has (with from_batch)
  std::optional<std::string> token;    // the `token` parameter, percent-decoded
  bool keep_open = false;              // keep_open=1: more streams on this connection (6.7)
  // format=1.M: the newest format the client reads, as a minor version of major 1 (a newer
  // minor than the server's is taken as the server's); the server sends nothing newer.
  uint16_t format_minor = kPmVersionMinor;
};

// Parses "max_faces=100&rate=5000". Unknown parameters are ignored; a known one with a value
// that is not a decimal number in range (or, for checksum, not 8 hex digits), a malformed
// percent escape, a format that is not 1.M, or from_batch without checksum is kInvalidArgument naming the parameter,
// e.g. "bad query parameter max_faces: 'ten' is not a decimal number".
Result<StreamQuery> parse_stream_query(std::string_view query);

// The `format` parameter alone, for the model detail and file routes (PROTOCOL.md 6.6): the
// minor it names, capped to this server's; nullopt without one (the model as it is). A value
// that is not 1.M, or a malformed escape, is kInvalidArgument as in parse_stream_query.
Result<std::optional<uint16_t>> parse_format_query(std::string_view query);

// Whether a model with this finest checksum and batch count can serve the resume that `q` asks
// for (from_batch with checksum); a query that is no resume always can. The checksum is
// checked first: a model that changed cannot be resumed at any batch.
enum class ResumeRefusal { kNone, kChecksumMismatch, kBeyondLastBatch };
ResumeRefusal check_resume(const StreamQuery& q, uint32_t finest_checksum, uint32_t batch_count);

// Parses a whole decimal number (digits only, at most 20, no sign) that fits in uint64_t.
std::optional<uint64_t> parse_decimal_u64(std::string_view s);

}  // namespace pm
