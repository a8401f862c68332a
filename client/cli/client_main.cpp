// pmstream-client: the client command line. Each subcommand lives in its own file
// (decode_command.cpp, info_command.cpp; fetch and load in client/net/).
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include "client/cli/cli_common.h"
#include "client/cli/commands.h"

namespace {

struct Subcommand {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>& args);
};

constexpr Subcommand kSubcommands[] = {
    {"decode", "write one LOD of a .pm file as PLY or OBJ", pm::cli::run_decode},
    {"info", "print the header, sizes and LOD table of a .pm file", pm::cli::run_info},
    {"fetch", "stream a model from a server and write LODs as they arrive", pm::cli::run_fetch},
    {"load", "load-test a server with many concurrent streams", pm::cli::run_load},
};

void print_usage(std::FILE* out) {
  std::fprintf(out, "Usage: pmstream-client COMMAND [ARGS...]\n\nCommands:\n");
  for (const Subcommand& c : kSubcommands) std::fprintf(out, "  %-8s %s\n", c.name, c.summary);
  std::fprintf(out, "\nRun 'pmstream-client COMMAND --help' for the options of a command.\n");
}

int run(int argc, char** argv) {
  if (argc < 2) {
    print_usage(stderr);
    return pm::cli::kExitUsage;
  }
  const std::string command = argv[1];
  if (command == "-h" || command == "--help" || command == "help") {
    print_usage(stdout);
    return pm::cli::kExitOk;
  }
  for (const Subcommand& c : kSubcommands) {
    if (command == c.name) return c.run(std::vector<std::string>(argv + 2, argv + argc));
  }
  std::fprintf(stderr, "pmstream-client: unknown command '%s'\n", command.c_str());
  print_usage(stderr);
  return pm::cli::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  // Exceptions (bad_alloc, nlohmann) stop here with a message, never an abort.
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "pmstream-client: error: out of memory\n");
    return pm::cli::kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmstream-client: error: %s\n", e.what());
    return pm::cli::kExitInternal;
  }
}
