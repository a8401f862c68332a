// pmstream-build: mesh file -> .pm file (see build_args.cpp for the command line).
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "server/precompute/build_args.h"
#include "server/precompute/build_report.h"
#include "server/precompute/precompute.h"
#include "server/precompute/progress_bar.h"

namespace {

constexpr int kExitInputError = 1;
constexpr int kExitUsage = 2;

int run(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  pm::Result<pm::BuildArgs> parsed = pm::parse_build_args(args);
  if (!parsed) {
    std::fprintf(stderr, "pmstream-build: %s\nTry 'pmstream-build --help' for usage.\n",
                 parsed.status().message().c_str());
    return kExitUsage;
  }
  if (parsed->help) {
    std::fputs(pm::build_usage().c_str(), stdout);
    return 0;
  }
  const pm::BuildArgs& a = *parsed;

  pm::PrecomputeReport report;
  pm::Status status;
  {
    pm::ProgressBar bar(stderr, !a.quiet);
    status = pm::run_precompute(a.precompute, &report,
                                [&bar](const char* stage, double f) { bar.update(stage, f); });
  }
  if (!status) {
    std::fprintf(stderr, "pmstream-build: %s\n", status.message().c_str());
    // Internal errors are our bugs, not the input's; say so with a distinct code.
    return status.code() == pm::StatusCode::kInternal ? 3 : kExitInputError;
  }
  const uint64_t peak = pm::peak_rss_bytes();
  if (a.json) {
    std::cout << pm::build_report_json(a, report, peak).dump(2) << "\n";
  } else if (!a.quiet) {
    std::cout << pm::format_build_summary(a, report, peak);
  }
  std::cout.flush();
  return std::cout ? 0 : kExitInputError;
}

}  // namespace

int main(int argc, char** argv) {
  // nlohmann and the standard library may throw (bad_alloc); report instead of aborting.
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmstream-build: error: %s\n", e.what());
    return 3;
  }
}
