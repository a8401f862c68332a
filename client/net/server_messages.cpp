#include "client/net/server_messages.h"

#include <charconv>
#include <limits>
#include <nlohmann/json.hpp>

namespace pm::net {
namespace {

using nlohmann::json;

Status field_error(const char* message_type, const char* field, const char* what) {
  return Status::parse_error(std::string("server message '") + message_type + "': field '" +
                             field + "' " + what);
}

// Reads an optional unsigned field; absent leaves *out unchanged.
template <typename T>
Status read_unsigned(const json& j, const char* type, const char* field, T* out) {
  const auto it = j.find(field);
  if (it == j.end()) return Status::ok();
  if (!it->is_number_unsigned()) return field_error(type, field, "must be a non-negative integer");
  const uint64_t v = it->get<uint64_t>();
  if (v > std::numeric_limits<T>::max()) return field_error(type, field, "is out of range");
  *out = T(v);
  return Status::ok();
}

Status read_string(const json& j, const char* type, const char* field, std::string* out) {
  const auto it = j.find(field);
  if (it == j.end()) return Status::ok();
  if (!it->is_string()) return field_error(type, field, "must be a string");
  *out = it->get<std::string>();
  return Status::ok();
}

}  // namespace

int version_major(const std::string& version) {
  int major = -1;
  const char* end = version.data() + version.size();
  const auto [ptr, ec] = std::from_chars(version.data(), end, major);
  if (ec != std::errc() || ptr == end || *ptr != '.' || major < 0) return -1;
  return major;
}

Result<ServerMessage> parse_server_message(const std::string& text) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return Status::parse_error("server text message is not a JSON object: '" + text.substr(0, 80) +
                               "'");
  }
  const auto type_it = j.find("type");
  if (type_it == j.end() || !type_it->is_string()) {
    return Status::parse_error("server text message has no string \"type\"");
  }
  const std::string type = type_it->get<std::string>();
  if (type == "hello") {
    ServerHello h;
    PM_RETURN_IF_ERROR(read_string(j, "hello", "model", &h.model));
    PM_RETURN_IF_ERROR(read_string(j, "hello", "version", &h.version));
    PM_RETURN_IF_ERROR(read_unsigned(j, "hello", "bytes", &h.bytes));
    PM_RETURN_IF_ERROR(read_unsigned(j, "hello", "batches", &h.batches));
    PM_RETURN_IF_ERROR(read_unsigned(j, "hello", "from_batch", &h.from_batch));
    PM_RETURN_IF_ERROR(read_unsigned(j, "hello", "rate", &h.rate));
    std::string checksum;
    PM_RETURN_IF_ERROR(read_string(j, "hello", "finest_checksum", &checksum));
    if (!checksum.empty()) {
      const char* end = checksum.data() + checksum.size();
      const auto [ptr, ec] = std::from_chars(checksum.data(), end, h.finest_checksum, 16);
      if (checksum.size() != 8 || ec != std::errc() || ptr != end) {
        return field_error("hello", "finest_checksum", "must be 8 hex digits");
      }
    }
    return ServerMessage(h);
  }
  if (type == "end") {
    ServerEnd e;
    PM_RETURN_IF_ERROR(read_string(j, "end", "reason", &e.reason));
    PM_RETURN_IF_ERROR(read_unsigned(j, "end", "bytes_sent", &e.bytes_sent));
    PM_RETURN_IF_ERROR(read_unsigned(j, "end", "batches_sent", &e.batches_sent));
    PM_RETURN_IF_ERROR(read_unsigned(j, "end", "next_batch", &e.next_batch));
    return ServerMessage(e);
  }
  return Status::parse_error("server sent an unknown message type '" + type + "'");
}

}  // namespace pm::net
