// The `hello` message that opens every stream (proto/PROTOCOL.md, section 6). Most of its fields
// belong to the model, so the model keeps them serialized once (Model::hello_prefix) and a
// session appends only the two that are its own: a stream then costs no JSON object and, on a
// kept-open connection, no allocation.
#pragma once

#include <cstdint>
#include <string>

namespace pm {

struct Model;

// `{"type":"hello",` ... up to and including `"from_batch":`, for `model`'s header and id.
std::string hello_prefix(const Model& model);

// Sets `out` to the hello of a stream of the model whose hello_prefix is `prefix`, starting at
// batch `from_batch` under rate cap `rate` (bytes per second, 0 for none).
void hello_text(std::string& out, const std::string& prefix, uint32_t from_batch, uint64_t rate);

}  // namespace pm
