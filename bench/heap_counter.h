// Counts the bytes held through operator new, so the benchmark can report each tool's peak
// heap use in-process (getrusage's ru_maxrss is the whole process's high-water mark, which
// the Metro index and earlier tools already set). heap_counter.cpp replaces the global
// operator new and delete of this program; malloc() calls made directly by a library are not
// seen (meshoptimizer, OpenMesh, CGAL and pmstream all allocate through operator new).
#pragma once

#include <cstddef>

namespace pm {

size_t heap_bytes_now();

// Starts a measurement: sets the high-water mark to the current level and returns it.
size_t heap_reset_peak();

// The high-water mark since the last heap_reset_peak().
size_t heap_peak_bytes();

}  // namespace pm
