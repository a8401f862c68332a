// TEMPORARY placeholder.
#include "common/pm_builder.h"
namespace pm {
Result<ProgressiveMesh> build_progressive_mesh(const QuantizedMesh&, const Quantizer&, const BuildOptions&, BuildStats*) { return Status::internal("todo"); }
}
