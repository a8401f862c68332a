// Canonical fans and the split prediction of the coded vsplit encoding (PROTOCOL.md 3.6.4, 3.6.6).
#include "proto/vsplit_coding.h"

#include <algorithm>
#include <climits>
#include <cstdlib>

#include "common/corner_table.h"

namespace pm {

bool canonical_fan(const LodMesh& mesh, uint32_t v, std::vector<uint32_t>& corners,
                   std::vector<uint32_t>& neighbours) {
  mesh.fan_corners(v, corners);  // a closed fan is rotated below, so any start will do
  neighbours.clear();
  if (corners.empty()) return false;
  // Face i of the fan is (v, a_i, b_i) with a_i = b_{i+1}: the b's, then the last a if open.
  const uint32_t* table = mesh.table();
  for (uint32_t c : corners) neighbours.push_back(LodMesh::vertex_at(table, prev_corner(c)));
  const uint32_t last_a = LodMesh::vertex_at(table, next_corner(corners.back()));
  const bool closed = last_a == neighbours.front();
  if (!closed) {
    neighbours.push_back(last_a);
    return false;
  }
  // A closed fan has no start: begin at its smallest neighbour, so the order does not depend
  // on which corner the mesh happens to store for v.
  const auto smallest = std::min_element(neighbours.begin(), neighbours.end());
  std::rotate(neighbours.begin(), smallest, neighbours.end());
  return true;
}

namespace {
// The frame from the summed fan normal n (PROTOCOL.md 3.6.6): its dominant axis, n scaled down
// to kFrameNormalBits bits, the two other axes.
LocalFrame frame_from_normal(const std::array<int64_t, 3>& n) {
  LocalFrame f;
  uint64_t largest = 0;
  for (int a = 0; a < 3; ++a) {
    const uint64_t m = uint64_t(n[a] < 0 ? -n[a] : n[a]);
    if (m > largest) {
      largest = m;
      f.axis = a;
    }
  }
  if (largest == 0) return LocalFrame{};
  // Keep kFrameNormalBits bits: the products with residuals then stay far inside 64 bits.
  const int shift = std::max(0, bit_length(largest) - kFrameNormalBits);
  for (int a = 0; a < 3; ++a) f.normal[size_t(a)] = n[a] >> shift;
  f.t1 = f.axis == 0 ? 1 : 0;
  f.t2 = f.axis == 2 ? 1 : 2;
  return f;
}
}  // namespace

SplitPrediction predict_split_and_frame(const LodMesh& mesh, uint32_t vs,
                                        const std::vector<uint32_t>& nb, uint32_t il,
                                        uint32_t ir, bool closed, LocalFrame* frame) {
  const int32_t* pos = mesh.positions().data();
  const uint32_t k = uint32_t(nb.size());
  const uint32_t* ring = nb.data();
  SplitPrediction p;
  const bool want_frame = frame != nullptr && k >= 2 && k <= kMaxFrameFan;
  if (frame != nullptr) *frame = LocalFrame{};
  // Beyond this fan size the products below could overflow 64 bits: predict nothing there.
  if (k > kMaxPredictedFan) return p;
  // One pass over the ring, relative to vs: d_i = nb[i] - vs. Its sum (the ring's sum is
  // that plus k vs), the spread sum |d_i| of the scale context and, for the frame, the fan
  // normal sum (nb[i + 1] - vs) x (nb[i] - vs) of fan_frame(). Integer sums: the same values in
  // any order.
  const int64_t cx = pos[3 * size_t(vs)], cy = pos[3 * size_t(vs) + 1], cz = pos[3 * size_t(vs) + 2];
  int64_t sx = 0, sy = 0, sz = 0, spread = 0;
  int64_t nx = 0, ny = 0, nz = 0;
  int64_t bx = 0, by = 0, bz = 0;  // d_{i-1}
  for (uint32_t i = 0; i < k; ++i) {
    const int32_t* q = &pos[3 * size_t(ring[i])];
    const int64_t ax = q[0] - cx, ay = q[1] - cy, az = q[2] - cz;
    sx += ax;
    sy += ay;
    sz += az;
    spread += (ax < 0 ? -ax : ax) + (ay < 0 ? -ay : ay) + (az < 0 ? -az : az);
    if (want_frame && i > 0) {
      // Face i - 1 is (vs, nb[i], nb[i - 1]).
      nx += ay * bz - az * by;
      ny += az * bx - ax * bz;
      nz += ax * by - ay * bx;
    }
    bx = ax;
    by = ay;
    bz = az;
  }
  if (want_frame) {
    if (closed) {  // the face (vs, nb[0], nb[k - 1])
      const int32_t* q = &pos[3 * size_t(ring[0])];
      const int64_t ax = q[0] - cx, ay = q[1] - cy, az = q[2] - cz;
      nx += ay * bz - az * by;
      ny += az * bx - ax * bz;
      nz += ax * by - ay * bx;
    }
    *frame = frame_from_normal({nx, ny, nz});
  }
  // The ring vt will have (T) and the one vs keeps (A), both without vs and vt themselves;
  // with both wings they share nb[il] and nb[ir] and cover the ring: sum A = sum - sum T + both.
  std::array<int64_t, 3> sum_t{}, sum_a{};
  int64_t count_t = 0, count_a = 0;
  const std::array<int64_t, 3> sum{sx + int64_t(k) * cx, sy + int64_t(k) * cy, sz + int64_t(k) * cz};
  auto add = [&](std::array<int64_t, 3>& acc, uint32_t v) {
    for (int a = 0; a < 3; ++a) acc[size_t(a)] += pos[3 * size_t(v) + a];
  };
  if (il != kInvalidIndex && ir != kInvalidIndex) {
    // (i + 1) mod k without a division: this runs for every split the decoder reads.
    for (uint32_t i = il;; i = i + 1 == k ? 0 : i + 1) {
      add(sum_t, ring[i]);
      ++count_t;
      if (i == ir) break;
    }
    std::array<int64_t, 3> ends{};
    add(ends, ring[il]);
    add(ends, ring[ir]);
    for (int a = 0; a < 3; ++a) sum_a[size_t(a)] = sum[size_t(a)] - sum_t[size_t(a)] + ends[size_t(a)];
    count_a = int64_t(k) - count_t + 2;
  } else {
    add(sum_t, ring[il != kInvalidIndex ? il : ir]);
    count_t = 1;
    sum_a = sum;
    count_a = k;
  }
  // Each of vt and vs at the centroid of its ring plus the other one (an umbrella operator):
  //   (kT + 1) T - A = sumT,  (kA + 1) A - T = sumA,  det = (kT + 1)(kA + 1) - 1.
  // With k <= 4096 and coordinates < 2^24 every product stays below 2^50.
  const int64_t det = (count_t + 1) * (count_a + 1) - 1;
  for (int a = 0; a < 3; ++a) {
    p.edge[size_t(a)] = (count_a * sum_t[size_t(a)] - count_t * sum_a[size_t(a)]) / det;
  }
  // Scale context: the ring's mean distance to vs per coordinate, as a bit length (the size
  // of the residuals follows the local edge length).
  const int64_t largest = spread / (3 * int64_t(k));
  p.scale = std::min(bit_length(uint64_t(largest)), kScaleContexts - 1);
  return p;
}

SplitPrediction predict_split(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                              uint32_t il, uint32_t ir) {
  return predict_split_and_frame(mesh, vs, nb, il, ir, false, nullptr);
}

void wing_start_order(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                      uint32_t gap, uint32_t* order) {
  const int32_t* pos = mesh.positions().data();
  const int32_t* c = &pos[3 * size_t(vs)];
  const uint32_t n = uint32_t(nb.size()) - gap;
  // |nb[i] - vs|^2 < 3 * 2^48 on a grid of at most 24 bits: a pair's sum fits 64 bits.
  auto squared = [&](uint32_t i) {
    const int32_t* q = &pos[3 * size_t(nb[i])];
    int64_t s = 0;
    for (int a = 0; a < 3; ++a) s += (int64_t(q[a]) - c[a]) * (int64_t(q[a]) - c[a]);
    return s;
  };
  int64_t key[kMaxTreeSize];
  for (uint32_t a = 0; a < n; ++a) {
    key[a] = squared(a) + squared(a + gap);
    order[a] = a;
  }
  // Insertion sort of at most 32 starts by (key, a): stable, so ties keep a's order.
  for (uint32_t i = 1; i < n; ++i) {
    const uint32_t a = order[i];
    uint32_t j = i;
    for (; j > 0 && key[order[j - 1]] > key[a]; --j) order[j] = order[j - 1];
    order[j] = a;
  }
}

uint32_t wing_start_at(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                       uint32_t gap, uint32_t rank) {
  const int32_t* pos = mesh.positions().data();
  const int32_t* c = &pos[3 * size_t(vs)];
  const uint32_t k = uint32_t(nb.size()), n = k - gap;
  int64_t squared[2 * kMaxTreeSize];  // n + gap = k entries; n <= 32 and gap < k
  int64_t key[kMaxTreeSize];
  if (k > 2 * kMaxTreeSize) {  // (a gap of more than 32: the keys from wing_start_order)
    uint32_t order[kMaxTreeSize];
    wing_start_order(mesh, vs, nb, gap, order);
    return order[rank];
  }
  for (uint32_t i = 0; i < k; ++i) {
    const int32_t* q = &pos[3 * size_t(nb[i])];
    int64_t s = 0;
    for (int a = 0; a < 3; ++a) s += (int64_t(q[a]) - c[a]) * (int64_t(q[a]) - c[a]);
    squared[i] = s;
  }
  // (key, a) as one integer, key * 32 + a: keys are below 6 * 2^48 and a below 32, so the
  // order of these is the stable order by key, and no two are equal.
  for (uint32_t a = 0; a < n; ++a) key[a] = (squared[a] + squared[a + gap]) * 32 + a;
  for (uint32_t a = 0; a < n; ++a) {
    uint32_t before = 0;
    for (uint32_t b = 0; b < n; ++b) before += uint32_t(key[b] < key[a]);
    if (before == rank) return a;
  }
  return 0;  // (unreachable: the ranks are a permutation of 0 .. n - 1)
}

uint32_t nearest_segment_point(const int32_t* before, const std::array<int32_t, 3>& a,
                               const std::array<int32_t, 3>& b) {
  int64_t best = INT64_MAX;
  uint32_t best_j = 0;
  for (int j = 0; j <= kSegmentSteps; ++j) {
    int64_t dist = 0;
    for (int k = 0; k < 3; ++k) dist += std::abs(int64_t(before[k]) - segment_point(a[k], b[k], j));
    if (dist < best) {
      best = dist;
      best_j = uint32_t(j);
    }
  }
  return best_j;
}

void count_faces(const std::vector<uint32_t>& indices, uint32_t vertex_count,
                 std::vector<uint32_t>& counts) {
  counts.assign(vertex_count, 0);
  for (uint32_t v : indices) {
    if (v < vertex_count) ++counts[v];
  }
}

void update_face_counts(const LodMesh& mesh, const VertexSplit& s, std::vector<uint32_t>& counts) {
  const uint32_t vt = mesh.vertex_count() - 1;
  if (counts.size() <= vt) counts.resize(size_t(vt) + 1, 0);
  uint32_t moved = 0;
  for (uint32_t c : mesh.last_fan()) moved += mesh.corner_vertex(c) == vt;
  const uint32_t added = uint32_t(s.vl != kInvalidIndex) + uint32_t(s.vr != kInvalidIndex);
  counts[s.vs] = uint32_t(mesh.last_fan().size()) - moved + added;
  counts[vt] = moved + added;
  if (s.vl != kInvalidIndex) ++counts[s.vl];
  if (s.vr != kInvalidIndex) ++counts[s.vr];
}

LocalFrame fan_frame(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                     bool closed) {
  LocalFrame f;
  const size_t k = nb.size();
  if (k < 2 || k > kMaxFrameFan) return f;
  const std::vector<int32_t>& pos = mesh.positions();
  const int32_t* c = &pos[3 * size_t(vs)];
  // Face i of the fan is (vs, nb[i + 1], nb[i]): its normal is (nb[i + 1] - vs) x (nb[i] - vs).
  // |coordinate differences| < 2^24, so each product is below 2^49 and the sum below 2^57.
  std::array<int64_t, 3> n{};
  const size_t faces = closed ? k : k - 1;
  for (size_t i = 0; i < faces; ++i) {
    const int32_t* a = &pos[3 * size_t(nb[i + 1 < k ? i + 1 : 0])];
    const int32_t* b = &pos[3 * size_t(nb[i])];
    const int64_t ax = a[0] - c[0], ay = a[1] - c[1], az = a[2] - c[2];
    const int64_t bx = b[0] - c[0], by = b[1] - c[1], bz = b[2] - c[2];
    n[0] += ay * bz - az * by;
    n[1] += az * bx - ax * bz;
    n[2] += ax * by - ay * bx;
  }
  return frame_from_normal(n);
}

}  // namespace pm
