// Mesh clean-up: welding, degenerate/duplicate faces, orientation, and the split of non-manifold
// edges and vertices, so that a corner table (opposite-corner pairing) can be built on the result.
//
// Everything works on flat arrays of corners: corner c = 3 f + k is vertex k of face f, and it
// also names the half-edge that leaves it, tri[c] -> tri[next(c)]. The two half-edges of a vertex
// in a face are its outgoing one (c) and its incoming one (prev(c)):
//
//                tri[prev(c)]
//   half-edge     /      ^    half-edge
//    prev(c)     v   f    \    next(c)
//         tri[c] ------> tri[next(c)]
//                   c
//
// Edges are matched by grouping half-edges by their lower endpoint (a counting sort, CSR) and
// sorting each small group by the upper endpoint. Two faces with the same vertex set share an
// edge and its opposite vertex, so duplicates are found there too, without a table of faces.
// Fans are walked around a vertex across paired half-edges, visiting corners in order.
#include "common/mesh_clean.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <string>
#include <vector>

namespace pm {
namespace {

// Half-edge ids are 32-bit, and kInvalidIndex must stay free.
constexpr uint64_t kMaxCorners = uint64_t(kInvalidIndex) - 1;

inline uint32_t next_corner(uint32_t c) { return c % 3 == 2 ? c - 2 : c + 1; }
inline uint32_t prev_corner(uint32_t c) { return c % 3 == 0 ? c + 2 : c - 1; }

inline uint64_t mix64(uint64_t x) {  // splitmix64 finalizer
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Open-addressing hash set of vertices keyed by position bits (-0.0 read as +0.0, so that they
// weld). Holds only vertex ids; keys are reread from the positions. Sized once for `capacity`
// vertices at most half full, so probing ends.
class WeldTable {
 public:
  WeldTable(const float* positions, size_t capacity) : positions_(positions) {
    size_t size = 16;
    while (size < 2 * capacity) size *= 2;
    slots_.assign(size, kInvalidIndex);
    mask_ = size - 1;
  }

  // Returns the vertex stored at v's position, or stores v (at most `capacity` times).
  uint32_t find_or_insert(uint32_t v) {
    const std::array<uint32_t, 3> key = key_of(v);
    const uint64_t hash = mix64(((uint64_t(key[0]) << 32) | key[1]) ^ mix64(key[2] + 1));
    for (size_t i = hash & mask_;; i = (i + 1) & mask_) {
      const uint32_t s = slots_[i];
      if (s == kInvalidIndex) {
        slots_[i] = v;
        return v;
      }
      if (key_of(s) == key) return s;
    }
  }

 private:
  std::array<uint32_t, 3> key_of(uint32_t v) const {
    std::array<uint32_t, 3> key;
    std::memcpy(key.data(), positions_ + 3 * size_t(v), sizeof(key));
    for (uint32_t& bits : key)
      if (bits == 0x80000000u) bits = 0;
    return key;
  }

  const float* positions_;
  std::vector<uint32_t> slots_;
  size_t mask_ = 0;
};

// Counting sort of items 0..count-1 into `vertex_count` buckets: offsets gets vertex_count + 1
// entries, and bucket b is items[offsets[b], offsets[b + 1]), item_of(i) in increasing i.
template <typename BucketOf, typename ItemOf, typename Item>
void bucket_sort(uint32_t count, uint32_t vertex_count, const BucketOf& bucket_of,
                 const ItemOf& item_of, std::vector<uint32_t>* offsets, std::vector<Item>* items) {
  offsets->assign(size_t(vertex_count) + 1, 0);
  uint32_t* o = offsets->data();
  for (uint32_t i = 0; i < count; ++i) ++o[bucket_of(i) + 1];
  for (uint32_t v = 0; v < vertex_count; ++v) o[v + 1] += o[v];
  items->resize(count);
  // Fill through o[b] as a cursor, which leaves o[b] at the start of bucket b + 1; shift back.
  for (uint32_t i = 0; i < count; ++i) (*items)[o[bucket_of(i)]++] = item_of(i);
  for (uint32_t v = vertex_count; v > 0; --v) o[v] = o[v - 1];
  o[0] = 0;
}

// Half-edges grouped by undirected edge. keys holds (upper endpoint << 32 | half-edge), grouped
// by lower endpoint (offsets) and sorted within each group, so the uses of an edge are adjacent
// and in half-edge order.
struct EdgeGroups {
  std::vector<uint32_t> offsets;
  std::vector<uint64_t> keys;
};

void group_edges(const uint32_t* tri, uint32_t corner_count, uint32_t vertex_count,
                 EdgeGroups* groups) {
  bucket_sort(
      corner_count, vertex_count,
      [tri](uint32_t h) { return std::min(tri[h], tri[next_corner(h)]); },
      [tri](uint32_t h) { return (uint64_t(std::max(tri[h], tri[next_corner(h)])) << 32) | h; },
      &groups->offsets, &groups->keys);
  for (uint32_t v = 0; v < vertex_count; ++v) {
    uint64_t* begin = groups->keys.data() + groups->offsets[v];
    uint64_t* end = groups->keys.data() + groups->offsets[v + 1];
    if (end - begin > 1) std::sort(begin, end);
  }
}

// Calls fn(uses, count) for each undirected edge, with a scratch list of its half-edges in
// increasing order; stops and returns false as soon as fn does.
template <typename Fn>
bool for_each_edge(const EdgeGroups& groups, uint32_t vertex_count, const Fn& fn) {
  std::array<uint32_t, 16> inline_uses;
  std::vector<uint32_t> more_uses;  // only for edges with more than 16 faces
  const uint64_t* keys = groups.keys.data();
  for (uint32_t v = 0; v < vertex_count; ++v) {
    const uint32_t end = groups.offsets[v + 1];
    for (uint32_t i = groups.offsets[v]; i < end;) {
      uint32_t j = i + 1;
      while (j < end && (keys[j] >> 32) == (keys[i] >> 32)) ++j;
      uint32_t* uses = inline_uses.data();
      if (j - i > inline_uses.size()) {
        more_uses.resize(j - i);
        uses = more_uses.data();
      }
      for (uint32_t k = i; k < j; ++k) uses[k - i] = uint32_t(keys[k]);
      if (!fn(static_cast<const uint32_t*>(uses), j - i)) return false;
      i = j;
    }
  }
  return true;
}

// Calls visit(c) for the corners of the fan around tri[start] that holds `start`, and marks them
// visited: walks across paired half-edges, first over outgoing ones, then from `start` over
// incoming ones. A visited corner stops a walk, so it ends even if `opp` were not symmetric.
template <typename Visit>
void walk_fan(const uint32_t* opp, uint32_t start, uint8_t* visited, const Visit& visit) {
  visited[start] = 1;
  visit(start);
  // Across the outgoing half-edge c, the neighbour's half-edge comes back into this vertex.
  for (uint32_t c = start;;) {
    const uint32_t o = opp[c];
    if (o == kInvalidIndex) break;
    c = next_corner(o);
    if (visited[c]) return;  // back at `start`: a closed fan (disk)
    visited[c] = 1;
    visit(c);
  }
  // Open fan: the other side of `start`, across incoming half-edges.
  for (uint32_t c = start;;) {
    const uint32_t o = opp[prev_corner(c)];
    if (o == kInvalidIndex) break;
    c = o;
    if (visited[c]) return;
    visited[c] = 1;
    visit(c);
  }
}

// Faces connected through two-face edges (mate) get a common orientation, by breadth-first
// search; a component is reversed where that flips fewer faces, and left alone if it is not
// orientable. Returns the number of faces reversed (then the half-edge ids in tri have changed).
uint32_t orient_components(const std::vector<uint32_t>& mate, std::vector<uint32_t>* tri_io) {
  std::vector<uint32_t>& tri = *tri_io;
  const uint32_t face_count = uint32_t(tri.size() / 3);
  std::vector<uint8_t> flip(face_count, 0);
  std::vector<uint8_t> seen(face_count, 0);
  std::vector<uint32_t> queue;  // all components, one after another
  queue.reserve(face_count);
  uint32_t flipped_total = 0;
  for (uint32_t seed = 0; seed < face_count; ++seed) {
    if (seen[seed]) continue;
    const size_t first = queue.size();
    seen[seed] = 1;
    queue.push_back(seed);
    bool orientable = true;
    uint32_t flips = 0;
    for (size_t head = first; head < queue.size(); ++head) {
      const uint32_t f = queue[head];
      for (uint32_t h = 3 * f; h < 3 * f + 3; ++h) {
        const uint32_t o = mate[h];
        if (o == kInvalidIndex) continue;
        // Same start vertex = same direction: then exactly one of the two faces must turn.
        const uint32_t g = o / 3;
        const uint8_t want = flip[f] ^ uint8_t(tri[h] == tri[o]);
        if (!seen[g]) {
          seen[g] = 1;
          flip[g] = want;
          flips += want;
          queue.push_back(g);
        } else if (flip[g] != want) {
          orientable = false;
        }
      }
    }
    if (!orientable || flips == 0) continue;
    const size_t size = queue.size() - first;
    // Keep the orientation most faces have (on a tie, the seed's).
    const uint8_t invert = uint8_t(2 * size_t(flips) > size);
    for (size_t i = first; i < queue.size(); ++i) {
      const uint32_t f = queue[i];
      if (flip[f] ^ invert) {
        std::swap(tri[3 * size_t(f) + 1], tri[3 * size_t(f) + 2]);
        ++flipped_total;
      }
    }
  }
  return flipped_total;
}

// Flags in `duplicate` (one byte per face) each face whose vertex set an earlier face has,
// given the half-edges of one edge in increasing order: the two faces also share the vertex
// opposite the edge. Returns the number of faces newly flagged.
uint32_t flag_duplicates(const uint32_t* tri, const uint32_t* uses, uint32_t count,
                         std::vector<uint64_t>* scratch, std::vector<uint8_t>* duplicate) {
  auto flag = [&](uint32_t h) {
    if ((*duplicate)[h / 3]) return 0u;
    (*duplicate)[h / 3] = 1;
    return 1u;
  };
  if (count == 2) return tri[prev_corner(uses[0])] == tri[prev_corner(uses[1])] ? flag(uses[1]) : 0;
  // Rare (non-manifold edges): sort by opposite vertex, then half-edge, and flag all but the first.
  std::vector<uint64_t>& keyed = *scratch;
  keyed.clear();
  for (uint32_t i = 0; i < count; ++i)
    keyed.push_back((uint64_t(tri[prev_corner(uses[i])]) << 32) | uses[i]);
  std::sort(keyed.begin(), keyed.end());
  uint32_t flagged = 0;
  for (uint32_t i = 1; i < count; ++i)
    if ((keyed[i] >> 32) == (keyed[i - 1] >> 32)) flagged += flag(uint32_t(keyed[i]));
  return flagged;
}

struct EdgeMatch {
  std::vector<uint32_t> mate;  // the other half-edge of a two-use edge (either direction)
  uint32_t non_manifold = 0;   // edges with three or more uses
  uint32_t inconsistent = 0;   // two-use edges traversed in the same direction
  uint32_t duplicates = 0;     // faces flagged in `duplicate`, if asked for
};

// Matches the half-edges of tri. With `duplicate`, also flags duplicate faces; the rest of the
// match is only valid when there are none.
void match_edges(const std::vector<uint32_t>& tri, uint32_t vertex_count, EdgeGroups* groups,
                 std::vector<uint8_t>* duplicate, EdgeMatch* match) {
  const uint32_t corner_count = uint32_t(tri.size());
  group_edges(tri.data(), corner_count, vertex_count, groups);
  match->mate.assign(corner_count, kInvalidIndex);
  match->non_manifold = match->inconsistent = match->duplicates = 0;
  std::vector<uint64_t> scratch;  // for edges with three or more uses
  if (duplicate) duplicate->assign(corner_count / 3, 0);
  for_each_edge(*groups, vertex_count, [&](const uint32_t* uses, uint32_t count) {
    if (count == 1) return true;
    if (duplicate)
      match->duplicates += flag_duplicates(tri.data(), uses, count, &scratch, duplicate);
    if (count == 2) {
      match->mate[uses[0]] = uses[1];
      match->mate[uses[1]] = uses[0];
      match->inconsistent += tri[uses[0]] == tri[uses[1]];
    } else {
      ++match->non_manifold;
    }
    return true;
  });
}

}  // namespace

Result<Mesh> clean_mesh(const Mesh& mesh, CleanReport* report) {
  CleanReport local_report;
  CleanReport& r = report ? *report : local_report;
  r = CleanReport{};
  if (mesh.positions.size() % 3 != 0)
    return Status::invalid_argument("clean_mesh: " + std::to_string(mesh.positions.size()) +
                                    " position floats, not a multiple of 3");
  if (mesh.indices.size() % 3 != 0)
    return Status::invalid_argument("clean_mesh: " + std::to_string(mesh.indices.size()) +
                                    " indices, not a multiple of 3");
  // Vertex copies are appended, so vertices plus corners must stay below kInvalidIndex.
  if (mesh.positions.size() / 3 + mesh.indices.size() > kMaxCorners)
    return Status::invalid_argument("clean_mesh: mesh too large for 32-bit indices");
  const uint32_t vertex_count = mesh.vertex_count();
  const uint32_t face_count = mesh.face_count();
  r.input_vertices = vertex_count;
  r.input_faces = face_count;
  const uint32_t* in = mesh.indices.data();
  const float* positions = mesh.positions.data();

  // remap[v]: the vertex v welds into, or kInvalidIndex while no face uses v.
  std::vector<uint32_t> remap(vertex_count, kInvalidIndex);
  for (uint32_t f = 0; f < face_count; ++f) {
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t v = in[3 * size_t(f) + k];
      if (v >= vertex_count)
        return Status::invalid_argument(
            "clean_mesh: face " + std::to_string(f) + " has vertex index " + std::to_string(v) +
            ", but the mesh has " + std::to_string(vertex_count) + " vertices");
      remap[v] = v;
    }
  }

  // 1. Weld used vertices into the first used one at the same position (in index order, so
  // representatives keep their relative order).
  {
    WeldTable table(positions, vertex_count);
    for (uint32_t v = 0; v < vertex_count; ++v) {
      if (remap[v] == kInvalidIndex) continue;
      remap[v] = table.find_or_insert(v);
      r.welded_vertices += remap[v] != v;
    }
  }

  // 2. Keep faces with three distinct vertices.
  std::vector<uint32_t> tri;  // becomes the output's indices
  tri.reserve(mesh.indices.size());
  for (uint32_t f = 0; f < face_count; ++f) {
    const uint32_t a = remap[in[3 * size_t(f)]];
    const uint32_t b = remap[in[3 * size_t(f) + 1]];
    const uint32_t c = remap[in[3 * size_t(f) + 2]];
    if (a == b || b == c || a == c) {
      ++r.degenerate_faces;
      continue;
    }
    tri.insert(tri.end(), {a, b, c});
  }
  if (tri.empty())
    return Status::invalid_argument("clean_mesh: no face left of " + std::to_string(face_count) +
                                    " (" + std::to_string(r.degenerate_faces) +
                                    " degenerate after welding)");

  // 3. Match edges, which also finds duplicate faces; without them, match again.
  EdgeGroups groups;
  EdgeMatch match;
  {
    std::vector<uint8_t> duplicate;
    match_edges(tri, vertex_count, &groups, &duplicate, &match);
    r.duplicate_faces = match.duplicates;
    if (match.duplicates > 0) {
      size_t kept = 0;
      for (size_t f = 0; f < duplicate.size(); ++f) {
        if (duplicate[f]) continue;
        for (int k = 0; k < 3; ++k) tri[kept++] = tri[3 * f + k];
      }
      tri.resize(kept);
      match_edges(tri, vertex_count, &groups, nullptr, &match);
    }
  }
  // Inconsistent two-face edges: orient their components where possible.
  if (match.inconsistent > 0) {
    r.flipped_faces = orient_components(match.mate, &tri);
    if (r.flipped_faces > 0) match_edges(tri, vertex_count, &groups, nullptr, &match);
  }
  groups = EdgeGroups{};  // free before the fan walk
  const uint32_t corner_count = uint32_t(tri.size());

  // 4. Cut what is left: edges of 3+ faces are unpaired already; unpair same-direction ones.
  std::vector<uint32_t>& opp = match.mate;
  if (match.inconsistent > 0) {
    for (uint32_t h = 0; h < corner_count; ++h)
      if (opp[h] != kInvalidIndex && tri[h] == tri[opp[h]]) opp[h] = kInvalidIndex;
  }
  r.cut_edges = match.non_manifold + match.inconsistent;

  // 5. One vertex per fan. Corners in order, so a vertex's first fan is the one of its first
  // face, which keeps the vertex; each later fan gets a copy. Labels go into tri in place (the
  // walk reads only opp, and tri only at unvisited corners).
  std::vector<uint8_t> visited(corner_count, 0);
  std::vector<uint8_t> has_fan(vertex_count, 0);
  std::vector<uint32_t> copy_source;  // original vertex of each copy
  uint32_t used_vertices = 0;
  for (uint32_t start = 0; start < corner_count; ++start) {
    if (visited[start]) continue;
    const uint32_t v = tri[start];
    uint32_t label = v;
    if (has_fan[v]) {
      label = vertex_count + uint32_t(copy_source.size());
      copy_source.push_back(v);
    } else {
      has_fan[v] = 1;
      ++used_vertices;
    }
    walk_fan(opp.data(), start, visited.data(), [&tri, label](uint32_t c) { tri[c] = label; });
  }
  r.split_vertices = uint32_t(copy_source.size());
  r.unreferenced_vertices = vertex_count - r.welded_vertices - used_vertices;

  // 6. Compact: used vertices in order, then the copies.
  std::vector<uint32_t> new_index(size_t(vertex_count) + r.split_vertices, kInvalidIndex);
  Mesh out;
  out.positions.resize(3 * (size_t(used_vertices) + r.split_vertices));
  uint32_t next = 0;
  auto emit = [&](uint32_t v, uint32_t source) {
    std::memcpy(&out.positions[3 * size_t(next)], positions + 3 * size_t(source),
                3 * sizeof(float));
    new_index[v] = next++;
  };
  for (uint32_t v = 0; v < vertex_count; ++v)
    if (has_fan[v]) emit(v, v);
  for (uint32_t i = 0; i < r.split_vertices; ++i) emit(vertex_count + i, copy_source[i]);
  for (uint32_t& v : tri) v = new_index[v];
  out.indices = std::move(tri);
  r.output_vertices = out.vertex_count();
  r.output_faces = out.face_count();
  return out;
}

bool is_oriented_manifold(const uint32_t* indices, uint32_t face_count, uint32_t vertex_count) {
  if (uint64_t(face_count) * 3 > kMaxCorners) return false;
  if (face_count > 0 && indices == nullptr) return false;
  const uint32_t corner_count = 3 * face_count;

  // Indices in range, three distinct per face, every vertex used.
  std::vector<uint8_t> used(vertex_count, 0);
  for (uint32_t f = 0; f < face_count; ++f) {
    const uint32_t* t = indices + 3 * size_t(f);
    if (t[0] >= vertex_count || t[1] >= vertex_count || t[2] >= vertex_count) return false;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return false;
    used[t[0]] = used[t[1]] = used[t[2]] = 1;
  }
  if (std::find(used.begin(), used.end(), 0) != used.end()) return false;

  // Every edge: one face, or two in opposite directions that differ in their third vertex (two
  // faces with the same vertex set would share an edge and that vertex).
  std::vector<uint32_t> opp(corner_count, kInvalidIndex);
  {
    EdgeGroups groups;
    group_edges(indices, corner_count, vertex_count, &groups);
    const bool edges_ok =
        for_each_edge(groups, vertex_count, [&](const uint32_t* uses, uint32_t count) {
          if (count == 1) return true;
          if (count > 2 || indices[uses[0]] == indices[uses[1]]) return false;
          if (indices[prev_corner(uses[0])] == indices[prev_corner(uses[1])]) return false;
          opp[uses[0]] = uses[1];
          opp[uses[1]] = uses[0];
          return true;
        });
    if (!edges_ok) return false;
  }

  // Every vertex: the fan of its first corner holds all its corners.
  std::vector<uint8_t> visited(corner_count, 0);
  std::vector<uint8_t> has_fan(vertex_count, 0);
  for (uint32_t start = 0; start < corner_count; ++start) {
    if (visited[start]) continue;
    const uint32_t v = indices[start];
    if (has_fan[v]) return false;
    has_fan[v] = 1;
    walk_fan(opp.data(), start, visited.data(), [](uint32_t) {});
  }
  return true;
}

}  // namespace pm
