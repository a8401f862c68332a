// Checks of the Metro distance and its spatial index on meshes with known answers
// (run by `pm_bench_simplify --self-test`).
#pragma once

namespace pm {

// Prints one line per check to stdout; returns the number of failed checks.
int run_metro_self_test();

}  // namespace pm
