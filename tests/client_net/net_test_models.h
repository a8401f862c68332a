// Real .pm streams built in code for the network client tests: a mesh from tests/test_meshes.h
// (or the bundled sample) through clean-up, quantization, the PM builder and encode_pm_file.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "common/pm.h"
#include "proto/pm_file.h"

namespace pm::test {

struct EncodedModel {
  std::vector<uint8_t> bytes;  // the .pm file
  ProgressiveMesh pm;          // what a client decodes (renumbered for Draco)
  uint32_t checksum = 0;       // finest_checksum in the header
};

// Builds and encodes `mesh` (fast builder options); aborts the test on failure via ADD_FAILURE
// and returns an empty model.
EncodedModel encode_model(const Mesh& mesh, const EncodeOptions& options = {});

// A sphere of about 2 * rings * segments faces.
EncodedModel sphere_model(int rings, int segments, const EncodeOptions& options = {});

// The bundled bunny (data/bunny-lowres.ply, 3674 faces).
EncodedModel bunny_model(const EncodeOptions& options = {});

}  // namespace pm::test
