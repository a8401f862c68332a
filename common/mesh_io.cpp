// TEMPORARY placeholder: being implemented (issue 2, import).
#include "common/mesh_io.h"
namespace pm {
Result<Mesh> read_mesh(const std::string& path) { return Status::unsupported(path + ": not implemented yet"); }
Status write_mesh(const std::string& path, const Mesh&) { return Status::unsupported(path + ": not implemented yet"); }
}  // namespace pm
