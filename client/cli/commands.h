// The pmstream-client subcommands. Each takes the arguments after its name and returns the
// process exit code (cli_common.h). `fetch` and `load` live with the network
// client in client/net/ (library pm_client_net).
#pragma once

#include <string>
#include <vector>

namespace pm::cli {

int run_decode(const std::vector<std::string>& args);  // decode_command.cpp
int run_info(const std::vector<std::string>& args);    // info_command.cpp
int run_fetch(const std::vector<std::string>& args);   // client/net/fetch_command.cpp
int run_load(const std::vector<std::string>& args);    // client/net/load_command.cpp

}  // namespace pm::cli
