#include "test_meshes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

namespace pm::test {

namespace {
uint32_t add_vertex(Mesh& m, double x, double y, double z) {
  m.positions.push_back(float(x));
  m.positions.push_back(float(y));
  m.positions.push_back(float(z));
  return m.vertex_count() - 1;
}
void add_face(Mesh& m, uint32_t a, uint32_t b, uint32_t c) {
  m.indices.insert(m.indices.end(), {a, b, c});
}
}  // namespace

Mesh tetrahedron() {
  Mesh m;
  add_vertex(m, 0, 0, 0);
  add_vertex(m, 1, 0, 0);
  add_vertex(m, 0, 1, 0);
  add_vertex(m, 0, 0, 1);
  add_face(m, 0, 2, 1);
  add_face(m, 0, 1, 3);
  add_face(m, 0, 3, 2);
  add_face(m, 1, 2, 3);
  return m;
}

Mesh grid_plane(int n) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) add_vertex(m, double(i) / n, double(j) / n, 0);
  auto id = [n](int i, int j) { return uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      add_face(m, id(i, j), id(i + 1, j), id(i + 1, j + 1));
      add_face(m, id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return m;
}

Mesh holed_bumpy_grid(int n, unsigned seed) {
  Mesh m = grid_plane(n);
  for (uint32_t v = 0; v < m.vertex_count(); ++v) {
    m.positions[3 * v + 2] =
        0.05f * float(std::sin(7.0 * m.positions[3 * v]) * std::cos(5.0 * m.positions[3 * v + 1]));
  }
  std::mt19937 rng(seed);
  std::vector<uint32_t> kept;
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    if (rng() % 5 == 0) continue;
    kept.insert(kept.end(), &m.indices[3 * f], &m.indices[3 * f] + 3);
  }
  m.indices = kept;
  return m;
}

Mesh subdivided_cube(int n) {
  // Six grids, welded along the cube's edges by a position lookup.
  Mesh m;
  std::vector<std::array<int, 3>> keys;
  auto vertex = [&](std::array<int, 3> key) {
    auto it = std::find(keys.begin(), keys.end(), key);
    if (it != keys.end()) return uint32_t(it - keys.begin());
    keys.push_back(key);
    return add_vertex(m, double(key[0]) / n, double(key[1]) / n, double(key[2]) / n);
  };
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const int u_axis = (axis + 1) % 3, v_axis = (axis + 2) % 3;
      auto key = [&](int i, int j) {
        std::array<int, 3> k{};
        k[axis] = side * n;
        k[u_axis] = i;
        k[v_axis] = j;
        return vertex(k);
      };
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          uint32_t a = key(i, j), b = key(i + 1, j), c = key(i + 1, j + 1), d = key(i, j + 1);
          // (u, v, axis) is right-handed, so u x v points along +axis: flip for the low side.
          if (side == 1) {
            add_face(m, a, b, c);
            add_face(m, a, c, d);
          } else {
            add_face(m, a, c, b);
            add_face(m, a, d, c);
          }
        }
    }
  }
  return m;
}

Mesh uv_sphere(int rings, int segments) {
  Mesh m;
  const double pi = 3.14159265358979323846;
  const uint32_t north = add_vertex(m, 0, 0, 1);
  for (int r = 1; r < rings; ++r) {
    const double t = pi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double p = 2 * pi * s / segments;
      add_vertex(m, std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
    }
  }
  const uint32_t south = add_vertex(m, 0, 0, -1);
  auto id = [&](int r, int s) { return uint32_t(1 + (r - 1) * segments + (s % segments)); };
  for (int s = 0; s < segments; ++s) add_face(m, north, id(1, s), id(1, s + 1));
  for (int r = 1; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      add_face(m, id(r, s), id(r + 1, s), id(r + 1, s + 1));
      add_face(m, id(r, s), id(r + 1, s + 1), id(r, s + 1));
    }
  for (int s = 0; s < segments; ++s) add_face(m, id(rings - 1, s), south, id(rings - 1, s + 1));
  return m;
}

Mesh open_cylinder(int rings, int segments) {
  Mesh m;
  const double pi = 3.14159265358979323846;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double p = 2 * pi * s / segments;
      add_vertex(m, std::cos(p), std::sin(p), double(r) / rings * 2.0);
    }
  auto id = [&](int r, int s) { return uint32_t(r * segments + (s % segments)); };
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      add_face(m, id(r, s), id(r, s + 1), id(r + 1, s + 1));
      add_face(m, id(r, s), id(r + 1, s + 1), id(r + 1, s));
    }
  return m;
}

std::string corpus_dir() {
  const char* dir = std::getenv("PMSTREAM_TEST_MESHES");
  return dir ? std::string(dir) : std::string();
}

std::vector<std::string> corpus_files(bool include_large) {
  std::vector<std::string> files;
  const std::string dir = corpus_dir();
  if (dir.empty() || !std::filesystem::is_directory(dir)) return files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".ply" && ext != ".obj" && ext != ".stl" && ext != ".glb" && ext != ".gltf") continue;
    if (!include_large && entry.file_size() > (4u << 20)) continue;
    files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string sample_path() { return std::string(PM_SAMPLE_DIR) + "/bunny-lowres.ply"; }

}  // namespace pm::test
