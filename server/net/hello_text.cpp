#include "server/net/hello_text.h"

#include <charconv>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "server/net/model.h"

namespace pm {

std::string hello_prefix(const Model& model) {
  const PmHeader& h = model.header;
  char checksum[12];
  std::snprintf(checksum, sizeof checksum, "%08x", h.finest_checksum);
  const nlohmann::json fixed = {
      {"model", model.id},
      {"version", std::to_string(h.version_major) + "." + std::to_string(h.version_minor)},
      {"bytes", model.bytes.size()},
      {"batches", h.batch_count},
      {"finest_checksum", checksum}};
  std::string out = R"({"type":"hello")";
  for (const auto& [key, value] : fixed.items()) {
    out += ',' + nlohmann::json(key).dump() + ':' + value.dump();
  }
  return out + R"(,"from_batch":)";
}

void hello_text(std::string& out, const std::string& prefix, uint32_t from_batch, uint64_t rate) {
  char digits[24];
  out.assign(prefix);
  out.append(digits, std::to_chars(digits, digits + sizeof digits, from_batch).ptr);
  out.append(R"(,"rate":)");
  out.append(digits, std::to_chars(digits, digits + sizeof digits, rate).ptr);
  out.push_back('}');
}

}  // namespace pm
