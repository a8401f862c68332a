// The precompute pipeline behind pmstream-build: mesh file -> clean-up -> quantization ->
// progressive mesh -> .pm file. Kept out of main() so that tests can run it in process.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/mesh_clean.h"
#include "common/pm_builder.h"
#include "common/quantize.h"
#include "common/status.h"
#include "proto/pm_file.h"

namespace pm {

// The base mesh pmstream-build stops at unless told otherwise: 1/200 of the cleaned mesh's
// faces, at least 128 and at most 4096, and never more than a quarter of the mesh. The
// coarsest vertex splits are the dearest to send (100-130 bits each on bunny and fandisk, where
// Draco codes a base of 100-200 vertices in 45-55 bits a vertex), so a slightly finer base
// gets a client a better first mesh for fewer bytes, and the stream is smaller; the cap keeps
// the base of a large model at a few kilobytes (bench/RESULTS.md, rate-distortion).
uint32_t default_base_faces(uint32_t faces);

struct PrecomputeOptions {
  std::string input;   // mesh file (.obj .ply .stl .gltf .glb)
  std::string output;  // .pm file, written atomically (see write_pm_file)
  int bits = kDefaultQuantBits;
  // true: build.base_faces = default_base_faces(faces of the cleaned mesh); false: as set
  // (0: simplify as far as the mesh can go).
  bool auto_base_faces = true;
  BuildOptions build;    // its progress callback is ignored: use run_precompute's
  EncodeOptions encode;  // batch plan and base mesh encoding (Draco by default)
};

// Wall-clock seconds of each stage.
struct StageSeconds {
  double read = 0;
  double clean = 0;
  double quantize = 0;
  double build = 0;
  double base = 0;  // prepare_for_encoding: Draco-encode the base, renumber the PM to match
  double checksum = 0;  // 0: the encoder takes the checksum from its own rebuild (in encode)
  double encode = 0;
  double write = 0;
  double total() const {
    return read + clean + quantize + build + base + checksum + encode + write;
  }
};

struct PrecomputeReport {
  CleanReport clean;  // input_* and output_* are the input and cleaned counts
  std::vector<std::string> ignored;  // what the input held besides positions and faces (Mesh::ignored)
  BuildStats build;
  Quantizer quantizer;
  uint32_t base_faces_asked = 0;  // the builder's base_faces (0: as far as the mesh can go)
  uint32_t base_vertices = 0;
  uint32_t base_faces = 0;
  uint32_t vsplits = 0;
  uint32_t full_vertices = 0;
  uint32_t full_faces = 0;
  uint32_t batches = 0;
  float base_error = 0;        // quadric error, squared grid units
  float base_error_model = 0;  // RMS distance estimate, model units
  uint32_t finest_checksum = 0;
  BaseEncoding base_encoding = BaseEncoding::kRaw;  // as written
  uint64_t base_chunk_bytes = 0;                    // BASE chunk, framing included
  uint64_t bytes = 0;                               // size of the .pm file
  StageSeconds seconds;
};

// Progress of the pipeline: the stage name ("read", "clean", "quantize", "build", "base",
// "checksum", "encode", "write") and the fraction of it done, in [0, 1].
using PrecomputeProgress = std::function<void(const char* stage, double fraction)>;

// Runs the whole pipeline. On error the message names the input (or output) file and the
// problem, e.g. "bunny.stl: truncated binary STL: ..."; nothing is written unless every stage
// succeeded. `report` (may be null) is filled as far as the pipeline got. `progress` may be
// empty.
Status run_precompute(const PrecomputeOptions& options, PrecomputeReport* report,
                      const PrecomputeProgress& progress = {});

}  // namespace pm
