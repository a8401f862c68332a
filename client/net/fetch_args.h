// The command line of `pmstream-client fetch`, parsed apart from running it (unit-tested).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "client/cli/lod_select.h"
#include "client/net/stream_session.h"
#include "common/status.h"

namespace pm::net {

extern const char* const kFetchUsage;

struct FetchArgs {
  StreamRequest request;       // URL, token, limits and rate asked of the server
  cli::LodTarget target;       // the LOD written to -o: --faces / --error cut locally
  std::string output;          // "" for none
  std::vector<double> snapshots;  // percents of the full face count, ascending, in (0, 100]
  bool quiet = false;
  bool json = false;
  bool insecure = false;       // wss: do not verify the server certificate
  std::string ca_file;         // wss: trusted roots instead of the system's
  bool help = false;           // --help was given (nothing else is filled in)
};

// Parses the arguments after "fetch". kInvalidArgument with a message that names the option on
// a bad command line (unknown option, missing URL or value, two of --faces/--error/--bytes,
// --snapshots without -o, a bad number or URL).
Result<FetchArgs> parse_fetch_args(const std::vector<std::string>& args);

// Parses "1,5,25,100": percents in (0, 100], sorted and deduplicated.
Result<std::vector<double>> parse_snapshot_list(const std::string& option, const std::string& text);

// "1.4" -> 4: a format version this client decodes (1.0 to its own), for --format.
Result<uint16_t> parse_format_version(const std::string& option, const std::string& text);

// "out/bunny.ply" and 5 -> "out/bunny-5pct.ply"; 2.5 -> "out/bunny-2.5pct.ply".
std::string snapshot_path(const std::string& output, double percent);

}  // namespace pm::net
