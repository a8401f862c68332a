#include "client/cli/cli_common.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace pm::cli {

bool ArgCursor::next() {
  if (i_ >= args_.size()) return false;
  const std::string& a = args_[i_++];
  has_inline_ = false;
  inline_value_.clear();
  is_option_ = a.size() > 1 && a[0] == '-';
  name_ = a;
  if (a.rfind("--", 0) == 0) {
    const size_t eq = a.find('=');
    if (eq != std::string::npos) {
      name_ = a.substr(0, eq);
      inline_value_ = a.substr(eq + 1);
      has_inline_ = true;
    }
  }
  return true;
}

Result<std::string> ArgCursor::value() {
  if (has_inline_) return inline_value_;
  if (i_ >= args_.size()) return Status::invalid_argument(name_ + " needs a value");
  return args_[i_++];
}

Status ArgCursor::no_value() const {
  if (has_inline_) return Status::invalid_argument(name_ + " takes no value");
  return Status::ok();
}

Status ArgCursor::take_url(std::string* url) const {
  if (!url->empty()) {
    return Status::invalid_argument("more than one URL ('" + *url + "' and '" + name_ + "')");
  }
  *url = name_;
  return Status::ok();
}

Result<uint64_t> parse_count(const std::string& option, const std::string& text) {
  uint64_t v = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || ptr != end) {
    return Status::invalid_argument(option + " must be a non-negative integer (got '" + text +
                                    "')");
  }
  return v;
}

Result<double> parse_non_negative(const std::string& option, const std::string& text) {
  // strtod accepts "1e-3" and "0.5"; reject trailing junk, NaN and negatives ourselves.
  char* end = nullptr;
  const double v = text.empty() ? NAN : std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < 0) {
    return Status::invalid_argument(option + " must be a non-negative number (got '" + text + "')");
  }
  return v;
}

int usage_error(const std::string& command, const std::string& message) {
  std::fprintf(stderr, "%s %s: %s\nTry '%s %s --help' for usage.\n", kProgram, command.c_str(),
               message.c_str(), kProgram, command.c_str());
  return kExitUsage;
}

int fail(const std::string& command, const Status& status) {
  std::fprintf(stderr, "%s %s: %s\n", kProgram, command.c_str(), status.message().c_str());
  if (status.code() == StatusCode::kInternal) return kExitInternal;
  return kExitInputError;
}

std::string file_extension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

}  // namespace pm::cli
