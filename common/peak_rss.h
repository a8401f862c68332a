// The peak resident set size of the calling process, for the tools' memory reports.
#pragma once

#include <cstdint>

namespace pm {

// This process's own peak RSS in bytes: VmHWM from /proc/self/status. getrusage's ru_maxrss
// is only the fallback where /proc is missing: Linux carries it over fork and exec, so a tool
// started by a 300 MB harness would report the harness's 300 MB. 0 if neither is available.
uint64_t peak_rss_bytes();

}  // namespace pm
