// pmstream-server: streams progressive meshes over HTTP and WebSocket (see server_args.cpp for
// the command line, proto/PROTOCOL.md section 6 for the protocol).
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "server/net/server.h"

namespace {

constexpr int kExitStartup = 1;
constexpr int kExitUsage = 2;

int run(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  pm::Result<pm::ServerOptions> options = pm::parse_server_args(args);
  if (!options) {
    std::fprintf(stderr, "pmstream-server: %s\nTry 'pmstream-server --help' for usage.\n",
                 options.status().message().c_str());
    return kExitUsage;
  }
  if (options->help) {
    std::fputs(pm::server_usage().c_str(), stdout);
    return 0;
  }
  pm::Result<std::unique_ptr<pm::Server>> server = pm::Server::create(*options);
  if (!server) {
    std::fprintf(stderr, "pmstream-server: %s\n", server.status().message().c_str());
    return kExitStartup;
  }
  (*server)->handle_signals();
  (*server)->start();
  (*server)->wait();  // until SIGINT or SIGTERM, then a graceful stop
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmstream-server: error: %s\n", e.what());
    return 3;
  }
}
