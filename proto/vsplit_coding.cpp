// Canonical fans and the split prediction of the coded vsplit encoding (PROTOCOL.md 3.6.4, 3.6.6).
#include "proto/vsplit_coding.h"

#include <algorithm>

#include "common/corner_table.h"

namespace pm {

bool canonical_fan(const LodMesh& mesh, uint32_t v, std::vector<uint32_t>& corners,
                   std::vector<uint32_t>& neighbours) {
  mesh.corners_around(v, corners);
  neighbours.clear();
  const std::vector<uint32_t>& idx = mesh.indices();
  if (corners.empty()) return false;
  // Face i of the fan is (v, a_i, b_i) with a_i = b_{i+1}: the b's, then the last a if open.
  for (uint32_t c : corners) neighbours.push_back(idx[prev_corner(c)]);
  const uint32_t last_a = idx[next_corner(corners.back())];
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

SplitPrediction predict_split(const LodMesh& mesh, uint32_t vs, const std::vector<uint32_t>& nb,
                              uint32_t il, uint32_t ir) {
  const std::vector<int32_t>& pos = mesh.positions();
  const uint32_t k = uint32_t(nb.size());
  SplitPrediction p;
  // Beyond this fan size the products below could overflow 64 bits: predict nothing there.
  if (k > kMaxPredictedFan) return p;
  // The ring vt will have (T) and the one vs keeps (A), both without vs and vt themselves.
  std::array<int64_t, 3> sum_t{}, sum_a{};
  int64_t count_t = 0, count_a = 0;
  auto add = [&](std::array<int64_t, 3>& sum, uint32_t v) {
    for (int a = 0; a < 3; ++a) sum[a] += pos[3 * size_t(v) + a];
  };
  if (il != kInvalidIndex && ir != kInvalidIndex) {
    for (uint32_t i = il;; i = (i + 1) % k) {
      add(sum_t, nb[i]);
      ++count_t;
      if (i == ir) break;
    }
    for (uint32_t i = ir;; i = (i + 1) % k) {
      add(sum_a, nb[i]);
      ++count_a;
      if (i == il) break;
    }
  } else {
    add(sum_t, nb[il != kInvalidIndex ? il : ir]);
    count_t = 1;
    for (uint32_t v : nb) add(sum_a, v);
    count_a = k;
  }
  // Each of vt and vs at the centroid of its ring plus the other one (an umbrella operator):
  //   (kT + 1) T - A = sumT,  (kA + 1) A - T = sumA,  det = (kT + 1)(kA + 1) - 1.
  // With k <= 4096 and coordinates < 2^24 every product stays below 2^50.
  const int64_t det = (count_t + 1) * (count_a + 1) - 1;
  int64_t largest = 0;
  for (int a = 0; a < 3; ++a) {
    p.edge[a] = (count_a * sum_t[a] - count_t * sum_a[a]) / det;
  }
  // Scale context: the ring's mean distance to vs per coordinate, as a bit length (the size
  // of the residuals follows the local edge length).
  int64_t spread = 0;
  const int32_t* c = &pos[3 * size_t(vs)];
  for (uint32_t v : nb) {
    for (int a = 0; a < 3; ++a) {
      const int64_t d = int64_t(pos[3 * size_t(v) + a]) - c[a];
      spread += d < 0 ? -d : d;
    }
  }
  largest = spread / (3 * int64_t(k));
  p.scale = std::min(bit_length(uint64_t(largest)), kScaleContexts - 1);
  return p;
}

}  // namespace pm
