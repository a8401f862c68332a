// The pmstream-client subcommands. Each takes the arguments after its name and returns the
// process exit code (cli_common.h). `fetch` and `load` join them with the network client.
#pragma once

#include <string>
#include <vector>

namespace pm::cli {

int run_decode(const std::vector<std::string>& args);  // decode_command.cpp
int run_info(const std::vector<std::string>& args);    // info_command.cpp

}  // namespace pm::cli
