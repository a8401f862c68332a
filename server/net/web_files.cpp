#include "server/net/web_files.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/crc32c.h"

namespace pm {
namespace {

namespace fs = std::filesystem;

constexpr const char* kListName = "served-files.txt";

// The types a page needs; anything else in the list is a mistake worth stopping for.
const char* content_type_of(std::string_view path) {
  const size_t dot = path.rfind('.');
  const std::string_view ext = dot == std::string_view::npos ? std::string_view() : path.substr(dot);
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  return nullptr;
}

// Why `path` may not be listed, or "" when it may: relative, components that are neither
// empty nor "." nor "..", and only characters that need no escaping in a URL path.
std::string path_problem(std::string_view path) {
  if (path.empty()) return "empty path";
  if (path.front() == '/') return "absolute path";
  for (const char c : path) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.' || c == '/' || c == '@';
    if (!ok) return "character outside A-Z a-z 0-9 _ - . / @";
  }
  size_t start = 0;
  while (start <= path.size()) {
    const size_t slash = std::min(path.find('/', start), path.size());
    const std::string_view part = path.substr(start, slash - start);
    if (part.empty() || part == "." || part == "..") return "empty, \".\" or \"..\" component";
    start = slash + 1;
  }
  return "";
}

std::string hex32(uint32_t v) {
  char buf[12];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

}  // namespace

Result<WebFiles> WebFiles::load(const std::string& dir, const WebFileLimits& limits) {
  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec || !fs::is_directory(root)) return Status::io_error("--web " + dir + ": not a folder");
  const fs::path list_path = root / kListName;
  std::ifstream list(list_path);
  if (!list) return Status::io_error(list_path.string() + ": cannot read the list of files to serve");
  WebFiles out;
  std::string line;
  for (int line_no = 1; std::getline(list, line); ++line_no) {
    const auto where = [&](const std::string& what) {
      return Status::invalid_argument(list_path.string() + ":" + std::to_string(line_no) + ": " + what);
    };
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    if (line.empty() || line.front() == '#') continue;
    if (const std::string problem = path_problem(line); !problem.empty()) {
      return where("\"" + line + "\": " + problem);
    }
    const char* type = content_type_of(line);
    if (!type) return where("\"" + line + "\": not a type the server serves");
    if (out.files_.count(line)) return where("\"" + line + "\" is listed twice");
    if (out.files_.size() >= limits.max_files) {
      return where("more than " + std::to_string(limits.max_files) + " files");
    }
    // Symbolic links are followed, but the file they reach must be inside the folder.
    const fs::path file = fs::canonical(root / line, ec);
    if (ec) return where("\"" + line + "\": " + ec.message());
    const std::string root_str = root.string() + "/";
    if (file.string().compare(0, root_str.size(), root_str) != 0) {
      return where("\"" + line + "\" leads outside " + root.string());
    }
    struct stat st {};
    if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
      return where("\"" + line + "\" is not a regular file");
    }
    if (uint64_t(st.st_size) > limits.max_file_bytes ||
        out.bytes_ + uint64_t(st.st_size) > limits.max_total_bytes) {
      return where("\"" + line + "\": over the size limit (" + std::to_string(limits.max_file_bytes) +
                   " bytes a file, " + std::to_string(limits.max_total_bytes) + " in all)");
    }
    std::ifstream in(file, std::ios::binary);
    std::ostringstream body;
    body << in.rdbuf();
    if (!in && !in.eof()) return where("\"" + line + "\": cannot read it");
    WebFile f;
    f.body = std::move(body).str();
    f.content_type = type;
    f.etag = "\"w-" + hex32(crc32c(reinterpret_cast<const uint8_t*>(f.body.data()), f.body.size())) + "\"";
    out.bytes_ += f.body.size();
    out.files_.emplace(line, std::move(f));
  }
  if (out.files_.empty()) return Status::invalid_argument(list_path.string() + ": lists no file");
  return out;
}

const WebFile* WebFiles::find(std::string_view path) const {
  const auto it = files_.find(path);
  return it == files_.end() ? nullptr : &it->second;
}

}  // namespace pm
