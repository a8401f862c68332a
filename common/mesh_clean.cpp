// TEMPORARY placeholder: being implemented (issue 2, clean-up).
#include "common/mesh_clean.h"
namespace pm {
Result<Mesh> clean_mesh(const Mesh& mesh, CleanReport*) { return mesh; }
bool is_oriented_manifold(const uint32_t*, uint32_t, uint32_t) { return false; }
}  // namespace pm
