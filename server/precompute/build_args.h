// Command line of pmstream-build.
#pragma once

#include <string>
#include <vector>

#include "common/status.h"
#include "server/precompute/precompute.h"

namespace pm {

struct BuildArgs {
  PrecomputeOptions precompute;
  bool json = false;   // one JSON object on stdout instead of the human summary
  bool quiet = false;  // no progress bar, no human summary (errors and --json still print)
  bool help = false;   // --help: print build_usage() and exit 0, other arguments are ignored
};

// Parses the arguments after the program name. A usage error (unknown option, missing or bad
// value, no input or no -o) is kInvalidArgument with a one-line message such as
// "--bits must be an integer in 8..24 (got '30')".
Result<BuildArgs> parse_build_args(const std::vector<std::string>& args);

// The --help text.
std::string build_usage();

}  // namespace pm
