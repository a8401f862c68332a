// The browser viewer's files (pmstream-server --web DIR), served as GET /web/{path}. They are
// named in DIR/served-files.txt (one path relative to DIR a line) and read into memory once,
// at start: a request is only looked up in that table, never joined with a file path, so no
// request can reach a file that is not listed (the same rule as model ids, model_id.h).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>

#include "common/status.h"

namespace pm {

struct WebFile {
  std::string body;
  std::string content_type;
  std::string etag;  // "w-<crc32c of the body>", quoted
};

struct WebFileLimits {
  size_t max_files = 1000;
  uint64_t max_file_bytes = uint64_t(32) << 20;
  uint64_t max_total_bytes = uint64_t(128) << 20;
};

class WebFiles {
 public:
  // Reads DIR/served-files.txt and every file it lists. Refused, with the list's line: a path
  // that is absolute, has an empty, "." or ".." component or a character outside
  // A-Z a-z 0-9 _ - . / @, a file that is missing, not a regular file, outside DIR once
  // symbolic links are followed, of a type not served (.html .js .mjs .css .wasm .json .png
  // .svg .txt), or over the limits.
  static Result<WebFiles> load(const std::string& dir, const WebFileLimits& limits = {});

  // The file served at /web/{path} (`path` as the request has it: not decoded), or null.
  const WebFile* find(std::string_view path) const;
  size_t count() const { return files_.size(); }
  uint64_t bytes() const { return bytes_; }

 private:
  std::map<std::string, WebFile, std::less<>> files_;
  uint64_t bytes_ = 0;
};

}  // namespace pm
