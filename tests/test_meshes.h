// Small meshes built in code, and access to the shared real-mesh corpus.
#pragma once

#include <string>
#include <vector>

#include "common/mesh.h"

namespace pm::test {

Mesh tetrahedron();                    // 4 vertices, 4 faces, closed
Mesh grid_plane(int n);                // flat n x n quads in z = 0, with a border, 2 n^2 faces
Mesh subdivided_cube(int n);           // unit cube, each side an n x n grid of quads, closed
Mesh uv_sphere(int rings, int segments);
Mesh open_cylinder(int rings, int segments);  // two border loops
// grid_plane(n) made bumpy, with a fifth of its faces removed at random (`seed`): borders
// everywhere and bowtie vertices, for clean_mesh to split.
Mesh holed_bumpy_grid(int n, unsigned seed);

// The folder named by PMSTREAM_TEST_MESHES, or "" when it is not set.
std::string corpus_dir();
// Mesh files of the corpus (sorted), largest ones excluded unless include_large.
std::vector<std::string> corpus_files(bool include_large = false);
// The bundled sample (data/bunny-lowres.ply), always present.
std::string sample_path();

}  // namespace pm::test
