// The JSON control messages a server sends in text frames (PROTOCOL.md section 6.2).
#pragma once

#include <cstdint>
#include <string>
#include <variant>

#include "common/status.h"

namespace pm::net {

struct ServerHello {
  std::string model;
  std::string version;        // the model's format version, e.g. "1.3"
  uint64_t bytes = 0;         // size of the whole .pm file
  uint32_t batches = 0;       // its batch_count
  uint32_t from_batch = 0;    // first batch this session sends
  uint32_t finest_checksum = 0;
  uint64_t rate = 0;          // cap in force, bytes/s (0: none)
};

struct ServerEnd {
  std::string reason;         // "complete", "limit" or "stopped"
  uint64_t bytes_sent = 0;    // binary payload bytes of this session
  uint32_t batches_sent = 0;
  uint32_t next_batch = 0;    // what a later from_batch would ask for
};

using ServerMessage = std::variant<ServerHello, ServerEnd>;

// Parses one text frame. kParseError, naming the field, if it is not a JSON object with a
// string "type", if "type" is unknown (PROTOCOL.md 6: an error), or if a known field has the
// wrong type or range (a checksum that is not 8 hex digits, a negative count). Fields it does
// not know are ignored.
Result<ServerMessage> parse_server_message(const std::string& text);

// Major version of a "MAJOR.MINOR" string, or -1 if it is not one.
int version_major(const std::string& version);

}  // namespace pm::net
