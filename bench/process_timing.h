// Timing of whole programs for the benchmark: runs a command line as a child process (no
// shell) and measures its wall time and the CPU time (user + system) the kernel charged to it,
// so that a decoder executable can be compared with another one end to end: start-up, reading
// the input, decoding and writing the output.
#pragma once

#include <string>
#include <vector>

#include "bench/timing.h"

namespace pm {

// Runs `argv` (argv[0] looked up in PATH), stdout and stderr to /dev/null. Returns false if it
// could not start or did not exit with status 0.
bool run_process(const std::vector<std::string>& argv, Elapsed* elapsed);

// The medians over up to max_runs runs (time_median's rule); runs == 0 if any run failed.
Timing time_process(const std::vector<std::string>& argv, int max_runs);

}  // namespace pm
