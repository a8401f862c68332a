// The placement prediction of VSPL encodings 3, 4 and 6 (PROTOCOL.md 3.6.6): where vs(after) lies,
// given vs's position p before the split, the edge vector D = vt - vs(after) and the ring of
// vs. pmstream's builder places the merged vertex of a collapse mostly by the quadric of the
// faces around the edge as they are just before it (the memoryless term, volume kept), and a
// decoder knows those faces once it knows vs(after): the ring, vt = vs(after) + D, and which
// faces go to vt. So it looks for the vs(after) whose faces put their quadric optimum at p, by
// three fixed-point steps from the midpoint guess p - D / 2. On bunny that leaves about 11 bits
// a split for vs(after), where the segment point and offset of encoding 2 take about 20.
//
// The arithmetic is binary64 in a fixed order (and compiled without contracting a * b + c into
// fused multiply-adds), so that the encoder, this decoder and any decoder written from
// PROTOCOL.md compute bit-identical predictions.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace pm {

// Fans with more neighbours are not predicted (bounds the work of a record).
inline constexpr uint32_t kMaxPlacementFan = 256;

// The prediction of vs(after) for a split of vertex vs at grid position p whose fan is closed,
// with canonical neighbours nb (section 3.6.4, positions read from `positions`, 3 per vertex)
// and wings at fan positions il != ir, and edge vector d. False when it is not used: a fan
// outside [3, kMaxPlacementFan], a quadric too flat to place a vertex (the builder's choice
// there comes from what the decoder does not know), arithmetic that does not stay finite, or
// a prediction off the grid [0, max_value] (a coarse fan of three faces can put it far away).
bool predict_placement(const int32_t* p, const std::array<int64_t, 3>& d,
                       const int32_t* positions, const std::vector<uint32_t>& nb, uint32_t il,
                       uint32_t ir, int32_t max_value, std::array<int64_t, 3>* out);

// One split's question to predict_placements(): the arguments of predict_placement().
struct PlacementQuery {
  const int32_t* p = nullptr;
  std::array<int64_t, 3> d{};
  const std::vector<uint32_t>* nb = nullptr;
  uint32_t il = 0, ir = 0;
};

// Up to kPlacementLanes predictions at once: ok[i] and out[i] are what predict_placement()
// returns for queries[i], bit for bit. The splits' chains of dependent floating-point
// operations run side by side in the lanes of one vector each (AVX2 where the CPU has it),
// so a decoder that knows several splits' questions at once (VSPL encoding 6) waits on one
// chain instead of one per split. Every lane does the scalar operations in the scalar order.
inline constexpr uint32_t kPlacementLanes = 4;
void predict_placements(const PlacementQuery* queries, uint32_t count, const int32_t* positions,
                        int32_t max_value, bool* ok, std::array<int64_t, 3>* out);

}  // namespace pm
