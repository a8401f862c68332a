// Shared plumbing of the pmstream-client subcommands: exit codes, argument parsing, messages.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"

namespace pm::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInputError = 1;  // a file is missing, unreadable, corrupt or truncated
inline constexpr int kExitUsage = 2;       // bad command line
inline constexpr int kExitInternal = 3;    // a bug in pmstream

inline constexpr const char* kProgram = "pmstream-client";

// Walks the arguments of one subcommand. Options may be written "--opt value" or
// "--opt=value"; anything not starting with '-' is a positional argument.
class ArgCursor {
 public:
  explicit ArgCursor(std::vector<std::string> args) : args_(std::move(args)) {}

  // Moves to the next argument; false at the end. Then name() is the option name (or the
  // positional argument itself) and is_option() says which.
  bool next();
  const std::string& name() const { return name_; }
  bool is_option() const { return is_option_; }

  // The value of the current option (the inline "=value" or the next argument).
  Result<std::string> value();
  // Fails if the current option was given an inline value.
  Status no_value() const;
  // Takes the current positional argument as the command's one URL; a second one is an error.
  Status take_url(std::string* url) const;

 private:
  std::vector<std::string> args_;
  size_t i_ = 0;
  std::string name_;
  std::string inline_value_;
  bool has_inline_ = false;
  bool is_option_ = false;
};

// Whole-string parses; the error says which option and what was given.
Result<uint64_t> parse_count(const std::string& option, const std::string& text);
Result<double> parse_non_negative(const std::string& option, const std::string& text);

// Prints "pmstream-client COMMAND: MESSAGE" and the --help hint; returns kExitUsage.
int usage_error(const std::string& command, const std::string& message);
// Prints "pmstream-client COMMAND: MESSAGE"; returns kExitInternal for kInternal, else
// kExitInputError (usage errors go through usage_error()).
int fail(const std::string& command, const Status& status);

// Lower-case extension with the dot (".ply"), or "" if none.
std::string file_extension(const std::string& path);

}  // namespace pm::cli
