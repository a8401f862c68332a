// The command line of `pmstream-client load`, parsed apart from running it (unit-tested).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "client/net/stream_session.h"
#include "common/status.h"

namespace pm::net {

extern const char* const kLoadUsage;

struct LoadArgs {
  StreamRequest request;   // URL, token, rate
  uint32_t clients = 0;    // concurrent sessions (required, >= 1)
  double duration = 0;     // > 0: stream again and again for this many seconds
  uint64_t streams = 0;    // else this many streams in all (default: one per client)
  double ramp = 0;         // seconds over which the clients start
  double drop = 0;         // probability per stream of a forced drop and resume
  bool discard = false;    // receive only, no decoding
  bool reuse_connection = false;  // stream again on the same WebSocket (keep_open)
  uint32_t threads = 2;    // io_context threads
  bool json = false;
  bool insecure = false;
  std::string ca_file;
  uint64_t seed = 1;       // for the drop points
  bool help = false;
};

// Parses the arguments after "load". kInvalidArgument naming the option on a bad command line
// (missing URL or --clients, --duration with --streams, --drop outside [0, 1], --threads 0...).
Result<LoadArgs> parse_load_args(const std::vector<std::string>& args);

}  // namespace pm::net
