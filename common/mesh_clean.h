// Clean-up between import and quantization: after it, the mesh is an oriented 2-manifold
// (possibly with boundary) that the PM builder can collapse safely.
#pragma once

#include <cstdint>

#include "common/mesh.h"
#include "common/status.h"

namespace pm {

struct CleanReport {
  uint32_t input_vertices = 0;
  uint32_t input_faces = 0;
  uint32_t welded_vertices = 0;        // vertices merged into an earlier one at the same position
  uint32_t unreferenced_vertices = 0;  // dropped: no face uses them
  uint32_t degenerate_faces = 0;       // dropped: a repeated vertex index
  uint32_t duplicate_faces = 0;        // dropped: same three vertices as an earlier face
  uint32_t cut_edges = 0;              // edges treated as boundary: non-manifold or inconsistently oriented
  uint32_t split_vertices = 0;         // vertex copies added so that every vertex has one fan
  uint32_t output_vertices = 0;
  uint32_t output_faces = 0;
};

// Welds exactly coincident vertices, drops unreferenced vertices and degenerate or duplicate
// faces, and splits non-manifold vertices and edges, so that in the result every edge has at
// most two faces, traversed in opposite directions, and every vertex's faces form one fan.
// Fails if no face is left.
Result<Mesh> clean_mesh(const Mesh& mesh, CleanReport* report);

// True if the mesh is manifold in the sense above (used by tests and assertions).
bool is_oriented_manifold(const uint32_t* indices, uint32_t face_count, uint32_t vertex_count);

}  // namespace pm
