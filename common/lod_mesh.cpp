// Vertex split and edge collapse on a corner table (Hoppe, "Progressive Meshes", 1996).
//
// Which faces around vs go to vt in a split (vs, vl, vr): in turn_next order around vs,
//   - from the face whose previous vertex is vl, (vs, x, vl), up to and including the face whose
//     next vertex is vr, (vs, vr, y); when the walk reaches the border of an open fan it goes on
//     from the fan start (then vt, not vs, owns that border);
//   - if vl is absent or no face (vs, x, vl) exists (edge vt-vl will be a border), the run starts
//     at the fan start; if vr is absent or no face (vs, vr, y) exists, it ends at the fan end;
//   - but if neither face exists, no face moves: vt has only the new faces.
#include "common/lod_mesh.h"

#include <algorithm>
#include <cassert>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "common/corner_table.h"
#include "common/huge_pages.h"

namespace pm {

namespace {
std::string idx(uint32_t v) { return v == kInvalidIndex ? "none" : std::to_string(v); }

// next_corner(c) without a branch. Fan walks step from p = prev(c) of one fan corner c to the
// next one's, p' = on(p) (lod_mesh.h), and take the corner itself, next(p), off the
// chain of loads; GCC 12 compiles a plain c % 3 == 2 ? c - 2 : c + 1 there into a branch on
// c % 3, mispredicted a third of the time.
[[gnu::always_inline]] inline uint32_t next_of(uint32_t c) {
  // m = c * 3^-1 mod 2^32 is in [2^32 / 3, 2^33 / 3) exactly for c % 3 == 2. (The empty asm
  // hides m from the optimizer, which keeps the select a cmov.)
  uint32_t m = c * 0xAAAAAAABu;
  asm("" : "+r"(m));
  return m - 0x55555556u <= 0x55555554u ? c - 2 : c + 1;
}

// collect_fan (corner_table.h) in one walk: the same corners in the same order for an open fan
// (from its start), and for a closed fan the same cycle starting at c. The walk is a chain of
// dependent loads, which is what refine() waits for; collect_fan walks a closed fan twice.
// `out` is replaced. At most `limit` corners are visited.
bool collect_fan_once(const uint32_t* table, uint32_t c, std::vector<uint32_t>& out,
                      uint32_t limit) {
  out.clear();
  const uint32_t pc0 = prev_corner(c);
  uint32_t pc = pc0;  // prev of the current corner: cur = turn_next(cur) is pc = on(pc)
  for (uint32_t i = 0; i < limit; ++i) {
    out.push_back(next_of(pc));
    pc = LodMesh::on_at(table, pc);
    if (pc == kInvalidIndex) break;
    if (pc == pc0) return true;
  }
  // Open (or over the limit): the corners before c go in front, in turn_next order.
  const size_t after = out.size();
  for (uint32_t cur = LodMesh::turn_prev(table, c);
       cur != kInvalidIndex && out.size() < limit;
       cur = LodMesh::turn_prev(table, cur)) {
    out.push_back(cur);
  }
  if (out.size() > after) {
    std::reverse(out.begin() + std::ptrdiff_t(after), out.end());
    std::rotate(out.begin(), out.begin() + std::ptrdiff_t(after), out.end());
  }
  return false;
}

// collect_fan_once() walking both ways from c at once: two chains of dependent loads in flight,
// each about half as long. The same corners in turn_next order: an open fan from its start, a
// closed fan as a cycle that starts at the backward walk's end (not at c). Fans of more than
// kBack faces behind c, or over `limit`, are left to collect_fan_once().
bool collect_fan_two_way(const uint32_t* table, uint32_t c, std::vector<uint32_t>& out,
                         uint32_t limit) {
  constexpr uint32_t kBack = 32;
  uint32_t back[kBack];  // the backward walk, nearest to c first
  uint32_t nb = 0;
  out.clear();
  out.push_back(c);
  uint32_t pf = prev_corner(c);  // prev of the last forward corner: the next is next(on[pf])
  uint32_t last_f = c, last_b = c;
  bool forward = true, backward = true, closed = false;
  while (forward || backward) {
    if (out.size() + nb >= limit) [[unlikely]] return collect_fan_once(table, c, out, limit);
    if (forward) {
      const uint32_t p = LodMesh::on_at(table, pf);
      if (p == kInvalidIndex) {
        forward = false;  // a border: the fan is open
      } else {
        const uint32_t cur = next_of(p);
        if (cur == last_b) {
          closed = true;
          break;
        }
        out.push_back(cur);
        pf = p;
        last_f = cur;
      }
    }
    if (backward) {
      const uint32_t b = LodMesh::on_at(table, next_of(last_b));  // turn_prev(last_b)
      if (b == kInvalidIndex) {
        backward = false;
      } else {
        if (b == last_f) {
          closed = true;
          break;
        }
        if (nb == kBack) [[unlikely]] return collect_fan_once(table, c, out, limit);
        back[nb++] = b;
        last_b = b;
      }
    }
  }
  if (nb > 0) {
    out.insert(out.begin(), nb, 0);
    for (uint32_t k = 0; k < nb; ++k) out[nb - 1 - k] = back[k];
  }
  return closed;
}
}  // namespace

void LodMesh::link(uint32_t a, uint32_t b) {
  // (table_[2c + 1] is next(opposite(c)).)
  if (a != kInvalidIndex) {
    table_[2 * size_t(a) + 1] = b != kInvalidIndex ? next_corner(b) : kInvalidIndex;
  }
  if (b != kInvalidIndex) {
    table_[2 * size_t(b) + 1] = a != kInvalidIndex ? next_corner(a) : kInvalidIndex;
  }
}

std::vector<uint32_t> LodMesh::indices() const {
  std::vector<uint32_t> out(corner_count());
  for (uint32_t c = 0; c < out.size(); ++c) out[c] = table_[2 * size_t(c)];
  return out;
}

QuantizedMesh LodMesh::take_mesh() {
  const size_t nc = corner_count();
  for (size_t c = 0; c < nc; ++c) table_[c] = table_[2 * c];  // (2c >= c: read before written)
  table_.resize(nc);
  QuantizedMesh out{std::move(positions_), std::move(table_)};
  *this = LodMesh();
  return out;
}

std::vector<uint32_t> LodMesh::opposite_nexts() const {
  std::vector<uint32_t> out(corner_count());
  for (uint32_t c = 0; c < out.size(); ++c) out[c] = table_[2 * size_t(c) + 1];
  return out;
}

Status LodMesh::reset(const QuantizedMesh& base) {
  const uint32_t nv = base.vertex_count(), nf = base.face_count();
  if (base.positions.size() != size_t(nv) * 3 || base.indices.size() != size_t(nf) * 3) {
    return Status::invalid_argument("base mesh arrays are not multiples of 3");
  }
  for (uint32_t c = 0; c < 3 * nf; ++c) {
    if (base.indices[c] >= nv) {
      return Status::corrupt("base face " + std::to_string(c / 3) + " uses vertex " +
                             std::to_string(base.indices[c]) + " >= vertex count " +
                             std::to_string(nv));
    }
    if (base.indices[c] == base.indices[next_corner(c)]) {
      return Status::corrupt("base face " + std::to_string(c / 3) + " repeats a vertex");
    }
  }
  last_fan_in_scratch_ = false;
  last_fan_size_ = 0;
  fan_base_ = fan_start_ = 0;
  // (fan_ring() promises vertex ids of this mesh past the ring too: of earlier fans, or 0.)
  grow_fan(64);
  std::fill(fan_ring_.begin(), fan_ring_.end(), 0);
  positions_ = base.positions;
  table_.clear();
  base_vertices_ = nv;
  vs_before_.clear();
  // Sized with positions_ before any return: vertex_count() is vertex_corner_.size().
  vertex_corner_.assign(nv, kInvalidIndex);
  // Plain opposites until the checks are done, then stored as next(opposite), interleaved.
  std::vector<uint32_t> opposite;
  if (!build_opposites(base.indices, nv, opposite)) {
    return Status::corrupt("base mesh is not an oriented manifold (an edge has too many faces)");
  }
  const std::vector<uint32_t>& ix = base.indices;
  for (uint32_t c = 0; c < 3 * nf; ++c) vertex_corner_[ix[c]] = c;
  // Each vertex must own exactly one fan: the fan from its corner covers all its corners.
  std::vector<uint32_t> count(nv, 0);
  for (uint32_t c = 0; c < 3 * nf; ++c) ++count[ix[c]];
  for (uint32_t v = 0; v < nv; ++v) {
    if (vertex_corner_[v] == kInvalidIndex) {
      return Status::corrupt("base vertex " + std::to_string(v) + " is used by no face");
    }
    scratch_.clear();
    collect_fan(opposite.data(), vertex_corner_[v], scratch_, count[v] + 1);
    if (scratch_.size() != count[v]) {
      return Status::corrupt("base vertex " + std::to_string(v) + " is non-manifold (" +
                             std::to_string(count[v]) + " faces in more than one fan)");
    }
  }
  table_.resize(6 * size_t(nf));
  for (uint32_t c = 0; c < 3 * nf; ++c) {
    table_[2 * size_t(c)] = ix[c];
    const uint32_t o = opposite[c];
    table_[2 * size_t(c) + 1] = o != kInvalidIndex ? next_corner(o) : kInvalidIndex;
  }
  return Status::ok();
}

Status LodMesh::refused(const VertexSplit& s, const std::string& why) const {
  return Status::corrupt("vsplit " + std::to_string(splits_applied()) + " (vs " + idx(s.vs) +
                         ", vl " + idx(s.vl) + ", vr " + idx(s.vr) + "): " + why);
}

const char* LodMesh::check_indices(const VertexSplit& s) const {
  const uint32_t nv = vertex_count();
  const uint32_t vs = s.vs, vl = s.vl, vr = s.vr;
  // Every test below at once, for the common case (vl == vr also covers both absent).
  if (vs < nv && (vl < nv || vl == kInvalidIndex) && (vr < nv || vr == kInvalidIndex) &&
      vl != vr && vl != vs && vr != vs && nv != kInvalidIndex - 1 &&
      corner_count() <= size_t(UINT32_MAX) - 6) [[likely]] {
    return nullptr;
  }
  if (vs >= nv) return "vs is not a vertex of the current mesh";
  if (vl != kInvalidIndex && vl >= nv) return "vl is not a vertex of the current mesh";
  if (vr != kInvalidIndex && vr >= nv) return "vr is not a vertex of the current mesh";
  if (vl == kInvalidIndex && vr == kInvalidIndex) return "both wings are absent";
  if (vl == vr || vl == vs || vr == vs) return "repeated vertex";
  if (nv == kInvalidIndex - 1 || corner_count() > size_t(UINT32_MAX) - 6) {
    return "mesh too large";
  }
  return nullptr;
}

void LodMesh::grow_fan(size_t n) {
  const size_t room = std::max<size_t>(2 * n + 2, 64);
  if (fan_.size() < room) fan_.resize(room);
  if (fan_ring_.size() < room + 4) fan_ring_.resize(room + 4);  // (plan_fan reads 4 at a time)
}

namespace {
// prev_corner(c) without a branch, as next_of().
[[gnu::always_inline]] inline uint32_t prev_of(uint32_t c) {
  // m = c * 3^-1 mod 2^32 is at most (2^32 - 1) / 3 exactly for c % 3 == 0.
  uint32_t m = c * 0xAAAAAAABu;
  asm("" : "+r"(m));
  return m <= 0x55555555u ? c + 2 : c - 1;
}
}  // namespace

// The fan of vs from its corner c into last_fan() and its ring into fan_ring(), in two walks at
// once from c, one forward (turn_next) and one backward (turn_prev): each is a chain of
// dependent loads (a load of the table a face, an L2 hit or a miss), and two chains in
// flight take half as long as one round the whole fan. The forward walk writes fan_[kHalf + i],
// the backward one fan_[kHalf - j], so the fan ends up in one piece, in turn_next order: for an
// open fan from its start, as collect_fan_once() gives it; for a closed fan the same cycle
// starting at its backward end (last_fan_start() is where c is). Each face's b,
// ring[i] = vertex(prev(fan[i])), is read as the walks reach it. Fans of kHalf faces or more
// each way, and every fan after set_fans_prefetched(true), are walked by walk_fan_one_way(). Sets
// last_fan(); returns true for a closed fan.
bool LodMesh::walk_fan(uint32_t c) {
  if (fans_prefetched_) return walk_fan_one_way(c);
  if (fan_.size() < 2 * kHalf + 2) [[unlikely]] grow_fan(2 * kHalf);
  const uint32_t* t = table_.data();
  uint32_t* fan = fan_.data() + kHalf;  // fan[-j, i)
  uint32_t* ring = fan_ring_.data() + kHalf;
  uint32_t pf = prev_corner(c);  // prev of the last forward corner: the next is on(pf)
  fan[0] = c;
  ring[0] = vertex_at(t, pf);
  uint32_t i = 1, j = 0;
  uint32_t last_f = c, last_b = c;
  bool forward = true, backward = true, closed = false;
  for (;;) {
    if (forward) {
      const uint32_t p = on_at(t, pf);
      if (p == kInvalidIndex) {
        forward = false;  // a border: the fan is open
      } else {
        const uint32_t cur = next_of(p);
        if (cur == last_b) {
          closed = true;
          break;
        }
        fan[i] = cur;
        ring[i] = vertex_at(t, p);
        ++i;
        pf = p;
        last_f = cur;
      }
    }
    if (backward) {
      const uint32_t b = on_at(t, next_of(last_b));  // turn_prev(last_b)
      if (b == kInvalidIndex) {
        backward = false;
      } else {
        if (b == last_f) {
          closed = true;
          break;
        }
        ++j;
        fan[-int32_t(j)] = b;
        ring[-int32_t(j)] = vertex_at(t, prev_of(b));
        last_b = b;
      }
    }
    if (!(forward | backward)) break;
    if (i >= kHalf - 1 || j >= kHalf - 1) [[unlikely]] return walk_fan_one_way(c);
  }
  fan_base_ = kHalf - j;
  last_fan_in_scratch_ = false;
  last_fan_size_ = i + j;
  // The ring's last entry, ring[n]: its first again for a closed fan, else the far vertex of
  // the last face.
  ring[i] = closed ? ring[-int32_t(j)] : vertex_at(t, next_corner(fan[i - 1]));
  fan_start_ = closed ? j : 0;
  return closed;
}

// The fan of vs from its corner c, as collect_fan_once() walks it (same corners, same order),
// into fan_, and its ring into fan_ring_ (fan_ring() order), in one walk: face i's b,
// ring[i] = vertex(prev(fan[i])), is read at the corner whose opposite the walk reads next.
// Sets last_fan(); returns true for a closed fan.
bool LodMesh::walk_fan_one_way(uint32_t c) {
  if (fan_.size() < 64) [[unlikely]] grow_fan(64);
  fan_base_ = 0;
  fan_start_ = 0;
  const uint32_t* t = table_.data();
  const size_t limit = size_t(face_count()) + 1;  // as collect_fan_once: a bound, never reached
  uint32_t* fan = fan_.data();
  uint32_t* ring = fan_ring_.data();
  size_t stop = std::min(fan_.size() - 1, limit);
  size_t i = 0;
  // The walk carries pc = prev(corner): the chain of loads is pc = on(pc), one load a face.
  const uint32_t pc0 = prev_corner(c);
  uint32_t pc = pc0;
  for (;;) {
    fan[i] = next_of(pc);
    ring[i] = vertex_at(t, pc);
    ++i;
    pc = on_at(t, pc);
    if (pc == kInvalidIndex) break;  // open: walk back from c below
    if (pc == pc0) {
      ring[i] = ring[0];
      last_fan_in_scratch_ = false;
      last_fan_size_ = i;
      return true;
    }
    if (i == stop) [[unlikely]] {
      if (i == limit) break;
      grow_fan(i);
      fan = fan_.data();
      ring = fan_ring_.data();
      stop = std::min(fan_.size() - 1, limit);
    }
  }
  // Open (or over the limit): the corners before c go in front, in turn_next order; then the
  // ring of the whole fan.
  const size_t after = i;
  for (uint32_t cur = turn_prev(t, c); cur != kInvalidIndex && i < limit;
       cur = turn_prev(t, cur)) {
    if (i + 1 >= fan_.size()) {
      grow_fan(i + 1);
      fan = fan_.data();
    }
    fan[i++] = cur;
  }
  if (i > after) {
    std::reverse(fan + after, fan + i);
    std::rotate(fan, fan + after, fan + i);
  }
  last_fan_in_scratch_ = false;
  last_fan_size_ = i;
  ring_from_fan(i, false);
  return false;
}

// fan_ring_ from the fan last_fan() (n > 0 corners, in fan_ from fan_base_ = 0, or scratch_).
void LodMesh::ring_from_fan(size_t n, bool closed) {
  if (fan_ring_.size() < n + 4) fan_ring_.resize(n + 4);
  const uint32_t* fan = last_fan_data();
  const uint32_t* t = table_.data();
  uint32_t* ring = fan_ring_.data();
  assert(fan_base_ == 0);
  for (size_t i = 0; i < n; ++i) ring[i] = vertex_at(t, prev_corner(fan[i]));
  ring[n] = closed ? ring[0] : vertex_at(t, next_corner(fan[n - 1]));
}

bool LodMesh::plan_refine(const VertexSplit& s, SplitPlan* plan, Status* error) {
  const char* why = check_indices(s);
  if (why == nullptr) [[likely]] {
    // The fan of vs, in turn_next order, and its ring.
    const bool closed = walk_fan(vertex_corner_[s.vs]);
    why = plan_fan(s, closed, plan);
    if (why == nullptr) [[likely]] return true;
  }
  *error = refused(s, why);
  return false;
}

Status LodMesh::refine(const VertexSplit& s) {
  // plan_refine() then commit_refine(), without the Status in between.
  const char* why = check_indices(s);
  if (why == nullptr) [[likely]] {
    const bool closed = walk_fan(vertex_corner_[s.vs]);
    SplitPlan plan;
    why = plan_fan(s, closed, &plan);
    if (why == nullptr) [[likely]] {
      commit_refine(s, plan);
      return Status::ok();
    }
  }
  return refused(s, why);
}

Status LodMesh::refine(const VertexSplit& s, const std::vector<uint32_t>& fan_of_vs) {
  if (const char* why = check_indices(s)) return refused(s, why);
  assert([&] {  // the same cycle (a closed fan may start anywhere)
    std::vector<uint32_t> walked;
    corners_around(s.vs, walked);
    if (walked.size() != fan_of_vs.size() || walked.empty()) return walked == fan_of_vs;
    const auto at = std::find(walked.begin(), walked.end(), fan_of_vs.front());
    if (at == walked.end()) return false;
    std::rotate(walked.begin(), at, walked.end());
    return walked == fan_of_vs;
  }());
  if (fan_of_vs.empty()) return refine(s);
  const size_t n = fan_of_vs.size();
  if (fan_.size() < n + 1) grow_fan(n);
  std::copy(fan_of_vs.begin(), fan_of_vs.end(), fan_.begin());
  last_fan_in_scratch_ = false;
  last_fan_size_ = n;
  fan_base_ = 0;
  // Where vs's stored corner is (a closed fan from fan_corners() starts elsewhere).
  fan_start_ = size_t(std::find(fan_of_vs.begin(), fan_of_vs.end(), vertex_corner_[s.vs]) -
                      fan_of_vs.begin());
  if (fan_start_ == n) fan_start_ = 0;
  // Closed: the face after the last one is the first (one load, of a face just read).
  const bool closed = turn_next(table_.data(), fan_of_vs.back()) == fan_of_vs.front();
  ring_from_fan(n, closed);
  SplitPlan plan;
  if (const char* why = plan_fan(s, closed, &plan)) return refused(s, why);
  commit_refine(s, plan);
  return Status::ok();
}

// The checks on the fan, with last_fan() = the fan of vs (corners_around order, not empty),
// fan_ring_ its ring and the indices checked; fills the plan.
const char* LodMesh::plan_fan(const VertexSplit& s, bool closed, SplitPlan* plan) {
  const uint32_t vl = s.vl, vr = s.vr;
  // The faces next to the wings.
  const uint32_t* fan = last_fan_data();
  const size_t n = last_fan_size_;
  assert(n > 0);
  // Fan face i is (vs, a, b) with a = ring[i + 1], b = ring[i].
  const uint32_t* ring = fan_ring();
  // The last face i with b == vl (i_prev_l), a == vl (i_next_l), a == vr, b == vr.
  size_t i_prev_l = n, i_next_l = n, i_next_r = n, i_prev_r = n;
#if defined(__SSE2__)
  if (n < 63) [[likely]] {
    // Bit j of ml / mr: ring[j] == vl / vr, j in [0, n] (ring has room for 4 past n); then
    // b == vl at face i is bit i < n, a == vl at face i bit i + 1.
    const __m128i sl = _mm_set1_epi32(int32_t(vl)), sr = _mm_set1_epi32(int32_t(vr));
    uint64_t ml = 0, mr = 0;
    for (size_t j = 0; j <= n; j += 4) {
      const __m128i r = _mm_loadu_si128(reinterpret_cast<const __m128i*>(ring + j));
      ml |= uint64_t(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(r, sl)))) << j;
      mr |= uint64_t(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(r, sr)))) << j;
    }
    const uint64_t faces = (uint64_t(1) << n) - 1;
    auto last = [n](uint64_t m) { return m != 0 ? size_t(63 - __builtin_clzll(m)) : n; };
    i_prev_l = last(ml & faces);
    i_next_l = last((ml >> 1) & faces);
    i_next_r = last((mr >> 1) & faces);
    i_prev_r = last(mr & faces);
  } else
#endif
  {
    for (size_t i = 0; i < n; ++i) {
      const uint32_t b = ring[i], a = ring[i + 1];
      if (b == vl) i_prev_l = i;
      if (a == vl) i_next_l = i;
      if (a == vr) i_next_r = i;
      if (b == vr) i_prev_r = i;
    }
  }
  if (vl != kInvalidIndex && i_prev_l == n && i_next_l == n) return "vl is not next to vs";
  if (vr != kInvalidIndex && i_prev_r == n && i_next_r == n) return "vr is not next to vs";
  if ((vl == kInvalidIndex || vr == kInvalidIndex) && closed) {
    return "a split with one wing needs vs on a border";
  }

  // The run of fan positions [first, first + t_count) (wrapping) that moves to vt. Its first
  // face is glued to the new face fl across vt-vl, its last to fr across vr-vt; a wing with no
  // such face means that edge is a border and the run reaches the fan's end instead.
  const bool glued_l = vl != kInvalidIndex && i_prev_l != n;
  const bool glued_r = vr != kInvalidIndex && i_next_r != n;
  size_t first = 0, t_count = 0;
  if (glued_l || glued_r) {
    if ((!glued_l || !glued_r) && closed) return "wings do not bound a run of faces";
    first = glued_l ? i_prev_l : 0;
    const size_t last = glued_r ? i_next_r : n - 1;
    t_count = last >= first ? last - first + 1 : last + n - first + 1;
  }
  plan->first = uint32_t(first);
  plan->moved = uint32_t(t_count);
  // The fan's corners are distinct, so the run holds corner fan[p] iff it holds position p.
  const bool has_left = vl != kInvalidIndex && i_next_l != n;
  const bool has_right = vr != kInvalidIndex && i_prev_r != n;
  if ((has_left && plan->moves(uint32_t(i_next_l), uint32_t(n))) ||
      (has_right && plan->moves(uint32_t(i_prev_r), uint32_t(n)))) {
    return "the run of faces crosses a wing";
  }
  const size_t last_at = first + t_count - 1 < n ? first + t_count - 1 : first + t_count - 1 - n;
  plan->t_first = glued_l ? fan[first] : kInvalidIndex;
  plan->t_last = glued_r ? fan[last_at] : kInvalidIndex;
  plan->s_left = has_left ? fan[i_next_l] : kInvalidIndex;
  plan->s_right = has_right ? fan[i_prev_r] : kInvalidIndex;
  return nullptr;
}

// The split itself, after plan_fan() (last_fan() = the fan of vs).
void LodMesh::commit_refine(const VertexSplit& s, const SplitPlan& plan) {
  const uint32_t vt = vertex_count();
  const uint32_t* fan = last_fan_data();
  const size_t n = last_fan_size_;
  // The run, [first, first + moved) wrapping: at most two pieces.
  uint32_t* t = table_.data();
  const size_t first = plan.first, end = first + plan.moved;
  const size_t end1 = end < n ? end : n;
  for (size_t p = first; p < end1; ++p) t[2 * size_t(fan[p])] = vt;
  for (size_t p = 0; p + n < end; ++p) t[2 * size_t(fan[p])] = vt;
  commit_refine_except_run(s, plan);
}

void LodMesh::commit_refine_except_run(const VertexSplit& s, const SplitPlan& plan) {
  const uint32_t nv = vertex_count();
  const uint32_t vs = s.vs, vl = s.vl, vr = s.vr;
  const uint32_t vt = nv;
  const uint32_t t_first = plan.t_first, t_last = plan.t_last;
  const uint32_t s_left = plan.s_left, s_right = plan.s_right;
  // push_back, not range insert: this runs millions of times a second.
  for (int a = 0; a < 3; ++a) positions_.push_back(s.vt_position[a]);
  if (coarsenable_) {
    vs_before_.push_back({positions_[3 * vs], positions_[3 * vs + 1], positions_[3 * vs + 2]});
  }
  int32_t* pvs = positions_.data() + 3 * size_t(vs);  // (std::copy of 3 is a call to memmove)
  pvs[0] = s.vs_position[0];
  pvs[1] = s.vs_position[1];
  pvs[2] = s.vs_position[2];

  // fl = (vs, vt, vl): edge vt-vl meets the first moved face, edge vl-vs the face left of it.
  // fr = (vt, vs, vr): edge vs-vr meets the face right of the run, edge vr-vt the last moved.
  // The corners across (kInvalidIndex on a border) are distinct: they are in distinct faces,
  // or in the one face (vs, vl, vr) for s_left = s_right.
  const uint32_t none = kInvalidIndex;
  const uint32_t l0 = t_first != none ? next_corner(t_first) : none;
  const uint32_t l1 = s_left != none ? prev_corner(s_left) : none;
  const uint32_t r0 = s_right != none ? next_corner(s_right) : none;
  const uint32_t r1 = t_last != none ? prev_corner(t_last) : none;
  const uint32_t nc = corner_count();
  const uint32_t fl = vl != none ? nc : none;
  const uint32_t fr = vr != none ? nc + (vl != none ? 3 : 0) : none;
  // Stored as next(opposite) (lod_mesh.h): next(l0) = prev(t_first), next(l1) = s_left,
  // next(r0) = prev(s_right), next(r1) = t_last, next(fl + 2) = fl, next(fr + 2) = fr.
  // A new face f = (a, b, w) whose first two corners face x0 and x1 (their next(opposite)
  // entries on0, on1) and whose corner at wing w faces the other new face (next(opposite) =
  // on2); x0 and x1 then face f's corners 0 and 1, whose next corners are f + 1 and f + 2.
  auto add_face = [this](uint32_t f, uint32_t a, uint32_t b, uint32_t w, uint32_t on0,
                               uint32_t on1, uint32_t on2, uint32_t x0, uint32_t x1) {
    for (const uint32_t e : {a, on0, b, on1, w, on2}) table_.push_back(e);
    if (x0 != kInvalidIndex) table_[2 * size_t(x0) + 1] = f + 1;
    if (x1 != kInvalidIndex) table_[2 * size_t(x1) + 1] = f + 2;
    vertex_corner_[w] = f + 2;
  };
  if (fl != none) {
    add_face(fl, vs, vt, vl, t_first != none ? prev_corner(t_first) : none, s_left, fr, l0, l1);
  }
  if (fr != none) {
    add_face(fr, vt, vs, vr, s_right != none ? prev_corner(s_right) : none, t_last, fl, r0, r1);
  }
  vertex_corner_.push_back(fl != kInvalidIndex ? fl + 1 : fr + 0);
  vertex_corner_[vs] = fl != kInvalidIndex ? fl + 0 : fr + 1;
}

Status LodMesh::coarsen(const VertexSplit& s) {
  if (!coarsenable_) return Status::invalid_argument("coarsen: this mesh keeps no coarsening log");
  if (splits_applied() == 0) return Status::invalid_argument("coarsen: already at the base mesh");
  const uint32_t vt = vertex_count() - 1;
  const uint32_t faces = s.face_count();
  if (faces == 0 || faces > face_count()) return Status::invalid_argument("coarsen: bad record");
  const uint32_t nc = corner_count();
  const uint32_t first_corner = nc - 3 * faces;
  const uint32_t vs = corner_vertex(first_corner + (s.vl != kInvalidIndex ? 0 : 1));
  if (vs != s.vs) return Status::invalid_argument("coarsen: record is not the last split");

  // Every corner of vt outside the removed faces goes back to vs.
  // (Which corner vs keeps below depends on the order; nothing else does, and corners_around()
  // only promises an order up to rotation for a closed fan, so one walk is enough.)
  std::vector<uint32_t>& fan = scratch_;
  collect_fan_once(table_.data(), vertex_corner_[vt], fan, face_count() + 1);
  last_fan_in_scratch_ = true;
  last_fan_size_ = fan.size();
  fan_start_ = 0;
  for (uint32_t c : fan) {
    if (c < first_corner) table_[2 * size_t(c)] = vs;
  }
  // Close the gaps: the faces on the two sides of each removed face become neighbours.
  uint32_t keep_vs = kInvalidIndex, keep_l = kInvalidIndex, keep_r = kInvalidIndex;
  for (uint32_t f = first_corner; f < nc; f += 3) {
    const bool is_left = corner_vertex(f + 1) == vt;  // (vs, vt, vl) versus (vt, vs, vr)
    const uint32_t across_wing_vt = opposite(is_left ? f + 0 : f + 1);  // edge vt-wing
    const uint32_t across_wing_vs = opposite(is_left ? f + 1 : f + 0);  // edge wing-vs
    link(across_wing_vt, across_wing_vs);
    const uint32_t wing = corner_vertex(f + 2);
    // A corner that survives for the wing and for vs: in a face across one of the two edges.
    for (uint32_t o : {across_wing_vs, across_wing_vt}) {
      if (o == kInvalidIndex) continue;
      const uint32_t a = next_corner(o), b = prev_corner(o);
      for (uint32_t c : {a, b}) {
        if (corner_vertex(c) == wing) (is_left ? keep_l : keep_r) = c;
        if (corner_vertex(c) == vs) keep_vs = c;
      }
    }
  }
  table_.resize(2 * size_t(first_corner));
  // A wing with no other face, or vs with only the removed faces, was created by the split.
  if (keep_vs == kInvalidIndex) {
    for (uint32_t c : fan) {
      if (c < first_corner) keep_vs = c;
    }
  }
  if (s.vl != kInvalidIndex && keep_l != kInvalidIndex) vertex_corner_[s.vl] = keep_l;
  if (s.vr != kInvalidIndex && keep_r != kInvalidIndex) vertex_corner_[s.vr] = keep_r;
  if (keep_vs != kInvalidIndex) vertex_corner_[vs] = keep_vs;
  vertex_corner_.pop_back();
  positions_.resize(positions_.size() - 3);
  const Int3 p = vs_before_.back();
  vs_before_.pop_back();
  std::copy(p.begin(), p.end(), positions_.begin() + 3 * vs);
  return Status::ok();
}

void LodMesh::reserve(uint32_t vertices, uint32_t faces) {
  // Huge pages for the arrays the fan walks read at random (common/huge_pages.h).
  reserve_huge(positions_, size_t(vertices) * 3);
  reserve_huge(vertex_corner_, vertices);
  if (coarsenable_) reserve_huge(vs_before_, vertices > base_vertices_ ? vertices - base_vertices_ : 0);
  reserve_huge(table_, size_t(faces) * 6);
}

void LodMesh::fan_corners(uint32_t v, std::vector<uint32_t>& out) const {
  out.clear();
  if (v < vertex_count()) {
    collect_fan_two_way(table_.data(), vertex_corner_[v], out, face_count() + 1);
  }
}

void LodMesh::corners_around(uint32_t v, std::vector<uint32_t>& out) const {
  out.clear();
  if (v < vertex_count()) {
    collect_fan_once(table_.data(), vertex_corner_[v], out, face_count() + 1);
  }
}

Status LodMesh::validate() const {
  const uint32_t nv = vertex_count(), nc = corner_count();
  if (table_.size() % 6 != 0 || positions_.size() != size_t(nv) * 3) {
    return Status::internal("sizes");
  }
  std::vector<uint32_t> count(nv, 0);
  for (uint32_t c = 0; c < nc; ++c) {
    const uint32_t v = corner_vertex(c);
    if (v >= nv) return Status::internal("corner " + std::to_string(c) + " has a bad vertex");
    ++count[v];
    if (opposite_next(c) == kInvalidIndex) continue;
    if (opposite_next(c) >= nc) {
      return Status::internal("opposite out of range at " + std::to_string(c));
    }
    const uint32_t o = opposite(c);
    if (opposite(o) != c) return Status::internal("opposite not symmetric at " + std::to_string(c));
    if (corner_vertex(next_corner(c)) != corner_vertex(prev_corner(o)) ||
        corner_vertex(prev_corner(c)) != corner_vertex(next_corner(o))) {
      return Status::internal("opposite corners do not share an edge at " + std::to_string(c));
    }
  }
  std::vector<uint32_t> opp(nc), fan;  // plain opposites, for collect_fan
  for (uint32_t c = 0; c < nc; ++c) opp[c] = opposite(c);
  for (uint32_t v = 0; v < nv; ++v) {
    const uint32_t c = vertex_corner_[v];
    if (c >= nc || corner_vertex(c) != v) {
      return Status::internal("vertex " + std::to_string(v) + " has a bad corner");
    }
    fan.clear();
    collect_fan(opp.data(), c, fan, nc + 1);
    if (fan.size() != count[v]) {
      return Status::internal("vertex " + std::to_string(v) + " is non-manifold: fan " +
                              std::to_string(fan.size()) + " of " + std::to_string(count[v]));
    }
    for (uint32_t f : fan) {
      if (corner_vertex(f) != v) {
        return Status::internal("fan of " + std::to_string(v) + " is broken");
      }
    }
  }
  return Status::ok();
}

Result<QuantizedMesh> extract_lod(const ProgressiveMesh& pm, size_t n) {
  LodMesh mesh;
  PM_RETURN_IF_ERROR(mesh.reset(pm.base));
  n = std::min(n, pm.vsplits.size());
  for (size_t i = 0; i < n; ++i) PM_RETURN_IF_ERROR(mesh.refine(pm.vsplits[i]));
  return mesh.to_mesh();
}

}  // namespace pm
