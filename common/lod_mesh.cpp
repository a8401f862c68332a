// TEMPORARY placeholder.
#include "common/lod_mesh.h"
namespace pm {
Status LodMesh::reset(const QuantizedMesh&) { return Status::internal("todo"); }
Status LodMesh::refine(const VertexSplit&) { return Status::internal("todo"); }
Status LodMesh::coarsen(const VertexSplit&) { return Status::internal("todo"); }
Status LodMesh::validate() const { return Status::internal("todo"); }
Result<QuantizedMesh> extract_lod(const ProgressiveMesh&, size_t) { return Status::internal("todo"); }
}
