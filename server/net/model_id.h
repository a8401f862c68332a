// Model ids and request targets: the only way a client names a model. Ids are checked against
// a strict pattern and then looked up in the model table, never turned into a path, so nothing
// a client sends can reach a file outside the models folder.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace pm {

inline constexpr size_t kMaxModelIdLength = 64;

// True for 1 to 64 characters from A-Z a-z 0-9 _ - and '.', where '.' is neither first nor
// last and never doubled (so "..", "/", "\", NUL, "%" and absolute paths are all refused).
bool is_valid_model_id(std::string_view id);

// Decodes %XX escapes (and nothing else: '+' stays '+'). nullopt for a malformed escape
// ("%", "%4", "%zz") or an escape that decodes to NUL.
std::optional<std::string> percent_decode(std::string_view s);

// A request target split at the first '?': "/v1/models?x=1" -> path "/v1/models", query "x=1".
struct RequestTarget {
  std::string_view path;
  std::string_view query;  // without the '?'; empty when there is none
};
RequestTarget split_target(std::string_view target);

// The model id of a path below `prefix` ("/v1/stream/"), percent-decoded and validated;
// nullopt when the path is not below the prefix or the id is not valid.
std::optional<std::string> model_id_from_path(std::string_view path, std::string_view prefix);

}  // namespace pm
