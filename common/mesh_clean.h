// Clean-up between import and quantization: after it, the mesh is an oriented 2-manifold
// (possibly with boundary) that the PM builder can collapse safely.
#pragma once

#include <cstdint>

#include "common/mesh.h"
#include "common/status.h"

namespace pm {

// What clean_mesh did. Counts add up:
//   output_vertices = input_vertices - welded_vertices - unreferenced_vertices + split_vertices
//   output_faces = input_faces - degenerate_faces - duplicate_faces
struct CleanReport {
  uint32_t input_vertices = 0;
  uint32_t input_faces = 0;
  uint32_t welded_vertices = 0;        // vertices merged into an earlier one at the same position
  uint32_t unreferenced_vertices = 0;  // dropped: no face uses them
  uint32_t degenerate_faces = 0;       // dropped: a repeated vertex index
  uint32_t duplicate_faces = 0;        // dropped: same three vertices as an earlier face
  uint32_t flipped_faces = 0;          // reversed so that their component is consistently oriented
  uint32_t cut_edges = 0;              // made boundary: 3+ faces, or two in the same direction
  uint32_t split_vertices = 0;         // vertex copies added so that every vertex has one fan
  uint32_t output_vertices = 0;
  uint32_t output_faces = 0;
};

// Cleans a triangle soup or indexed mesh, in this order:
//  1. welds vertices with bitwise-equal positions (-0.0 == +0.0) into the first one that a face
//     uses (vertices no face uses are neither welded nor kept);
//  2. drops degenerate faces (a repeated index after welding) and duplicate faces (the vertex set
//     of an earlier face, in any order or orientation);
//  3. reverses faces where that orients a component (faces connected through edges with exactly
//     two faces) consistently, keeping the orientation of most of its faces; components that are
//     not orientable, such as a Moebius strip, are left as they are;
//  4. cuts edges with three or more faces, or with two faces in the same direction: they become
//     boundary for each of their faces;
//  5. splits vertices whose faces form several fans: the fan of the vertex's first face keeps it,
//     each other one gets a copy (same position), appended after the original vertices in the
//     order of their first face;
//  6. drops unreferenced vertices.
// Vertices and faces keep their relative order. The result has every edge used by at most two
// faces, traversed in opposite directions, and every vertex's faces form one fan.
// Fails if an index is out of range or the sizes are not multiples of 3 (the message names the
// face), or if no face is left. `report` may be null; it is filled as far as the clean-up got.
Result<Mesh> clean_mesh(const Mesh& mesh, CleanReport* report);

// True if the mesh is an oriented 2-manifold with boundary in the sense above: every index is
// below vertex_count, no face repeats a vertex, no two faces have the same vertex set, every
// directed edge is in at most one face and every undirected edge in at most two, every vertex is
// used and its faces form exactly one edge-connected fan. `indices` holds 3 * face_count entries.
bool is_oriented_manifold(const uint32_t* indices, uint32_t face_count, uint32_t vertex_count);

}  // namespace pm
