#include "client/lib/render_mesh.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <string>

#include "common/corner_table.h"
#include "common/huge_pages.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pm {

namespace {

// (p1 - p0) x (p2 - p0) on the grid: |coordinates| < 2^24, so each product is below 2^48 and
// each component below 2^49 in magnitude.
[[gnu::always_inline]] inline void face_cross(const int32_t* p0, const int32_t* p1,
                                              const int32_t* p2, int64_t* n) {
  const int64_t ax = int64_t(p1[0]) - p0[0], ay = int64_t(p1[1]) - p0[1],
                az = int64_t(p1[2]) - p0[2];
  const int64_t bx = int64_t(p2[0]) - p0[0], by = int64_t(p2[1]) - p0[1],
                bz = int64_t(p2[2]) - p0[2];
  n[0] = ay * bz - az * by;
  n[1] = az * bx - ax * bz;
  n[2] = ax * by - ay * bx;
}

inline void cross(const int64_t* a, const int64_t* b, int64_t* n) {
  n[0] = a[1] * b[2] - a[2] * b[1];
  n[1] = a[2] * b[0] - a[0] * b[2];
  n[2] = a[0] * b[1] - a[1] * b[0];
}

void push_run(std::vector<IndexRange>& out, uint32_t begin, uint32_t end) {
  if (!out.empty() && out.back().end == begin) {
    out.back().end = end;
  } else {
    out.push_back({begin, end});
  }
}

// Sorts ids (distinct, all < limit) in place. Few ids are sorted; many are set in a bitmap of
// limit bits and read back in order, which costs limit / 64 word reads instead of a sort.
// `bits` is scratch (left all zero).
void sort_ids(uint32_t* ids, size_t count, uint32_t limit, std::vector<uint64_t>& bits) {
  const size_t words = (size_t(limit) + 63) / 64;
  if (count * 16 < words) {
    std::sort(ids, ids + count);
    return;
  }
  if (bits.size() < words) bits.resize(words, 0);
  for (size_t i = 0; i < count; ++i) bits[ids[i] >> 6] |= uint64_t(1) << (ids[i] & 63);
  uint32_t* out = ids;
  for (size_t w = 0; w < words; ++w) {
    uint64_t word = bits[w];
    if (word == 0) continue;
    bits[w] = 0;
    for (; word != 0; word &= word - 1) *out++ = uint32_t(w * 64) + uint32_t(__builtin_ctzll(word));
  }
  assert(out == ids + count);
}

// Calls fn(id) for each of ids[0, count) in increasing order, as sort_ids() then a loop over
// ids would, but hands the bitmap's ids straight to fn instead of writing them back first.
// `ids` may be reordered; `bits` is scratch (left all zero).
template <class Fn>
[[gnu::always_inline]] inline void for_each_sorted(uint32_t* ids, size_t count, uint32_t limit,
                                                   std::vector<uint64_t>& bits, Fn&& fn) {
  const size_t words = (size_t(limit) + 63) / 64;
  if (count * 16 < words) {
    std::sort(ids, ids + count);
    for (size_t i = 0; i < count; ++i) fn(ids[i]);
    return;
  }
  if (bits.size() < words) bits.resize(words, 0);
  uint64_t* b = bits.data();
  for (size_t i = 0; i < count; ++i) b[ids[i] >> 6] |= uint64_t(1) << (ids[i] & 63);
  for (size_t w = 0; w < words; ++w) {
    uint64_t word = b[w];
    if (word == 0) continue;
    b[w] = 0;
    for (; word != 0; word &= word - 1) fn(uint32_t(w * 64) + uint32_t(__builtin_ctzll(word)));
  }
}

// Appends ids, given in increasing order, to `out` as merged ranges (then the caller adds
// [prev, cur) with push_run): the current run is kept here, not read back from `out`.
class RangeWriter {
 public:
  explicit RangeWriter(std::vector<IndexRange>& out) : out_(out) {}
  void add(uint32_t id) {
    if (id != end_) {
      flush();
      begin_ = id;
    }
    end_ = id + 1;
  }
  void flush() {
    if (end_ > begin_) out_.push_back({begin_, end_});  // (ids increase: never adjacent)
    begin_ = end_;
  }

 private:
  std::vector<IndexRange>& out_;
  uint32_t begin_ = 0, end_ = 0;  // [begin_, end_) not written yet
};

// From this many faces on, the mesh is taken to be out of cache (at 32768 faces the vertex slots
// alone fill a 1 MB L2): refine(span) walks the fans ahead (see refine(span)). History: 32768, then
// 131072 when the prefetching walk cost bunny (70k faces) more than it saved, then 32768 again once
// fan walks took one load a step (next(opposite) stored, lod_mesh.h) and refine_one prefetched the
// ring: A/B on bunny, client_refine 12 % faster at 32768 than at 131072 (10 of 12 rounds), 4 %
// slower at 16384 (11 of 12). 16384 since FanPrefetcher::step takes one load and no branch on c % 3
// a face: bunny faster in 4 of 5 rounds; 8192 made fandisk (13k faces) slower in 4 of 4.
constexpr uint32_t kWalkFaces = 16384;
// From this many faces on, take_changes() prefetches the dirty vertices and faces. 131072
// until the two-pass vertex loop; then 32768: bunny faster in 4 of 4 rounds (16384: no
// difference).
constexpr uint32_t kTakePrefetchFaces = 32768;

// Room for `more` ids after the first `count` of `list` (whose size is its room, not its
// count), growing it geometrically: the refine loop then writes ids without a check each.
[[gnu::always_inline]] inline uint32_t* room(std::vector<uint32_t>& list, size_t count,
                                             size_t more) {
  if (list.size() < count + more) [[unlikely]] {
    list.resize(std::max(2 * list.size(), count + more));
  }
  return list.data() + count;
}

// Resizes v to at least `need` elements (new ones zero), by up to 1024 at a time within its
// capacity, so that a vector growing by one or two elements a split is not resized every split.
template <class T>
void grow(std::vector<T>& v, size_t need) {
  v.resize(std::max(need, std::min(v.capacity(), v.size() + 1024)));
}

// normalize(sum) into out[0..2] (0 for a zero sum): x / len, y / len, z / len in double, each
// rounded to float, with len = sqrt(x * x + y * y + z * z); the same bits as those scalar
// expressions (IEEE division and square root are correctly rounded lane by lane; the sum of
// squares is the same expression, so the compiler treats it alike), with x and y in one packed
// division: take_changes() normalizes every dirty vertex, and the divider's throughput is what
// three scalar divisions and a square root wait for.
[[gnu::always_inline]] inline void normalize_sum(const uint64_t* sum, float* out) {
  const double x = double(int64_t(sum[0])), y = double(int64_t(sum[1])),
               z = double(int64_t(sum[2]));
#if defined(__SSE2__)
  const __m128d xy = _mm_set_pd(y, x);
  const double len2 = x * x + y * y + z * z;
  // (len2 >= 0: no NaN, so sqrtpd is std::sqrt without its errno branch.)
  const __m128d len = _mm_sqrt_pd(_mm_set1_pd(len2));
  if (_mm_cvtsd_f64(len) == 0) {
    out[0] = out[1] = out[2] = 0;
    return;
  }
  const __m128 fxy = _mm_cvtpd_ps(_mm_div_pd(xy, len));
  const __m128 fz = _mm_cvtpd_ps(_mm_div_sd(_mm_set_sd(z), len));
  _mm_storel_pi(reinterpret_cast<__m64*>(out), fxy);
  out[2] = _mm_cvtss_f32(fz);
#else
  const double len = std::sqrt(x * x + y * y + z * z);
  if (len == 0) {
    out[0] = out[1] = out[2] = 0;
    return;
  }
  out[0] = float(x / len);
  out[1] = float(y / len);
  out[2] = float(z / len);
#endif
}

}  // namespace

void ChangeSet::clear() {
  vertex_count = face_count = previous_vertex_count = previous_face_count = 0;
  positions.clear();
  normals.clear();
  faces.clear();
  corners_changed = 0;
}

uint32_t range_total(const std::vector<IndexRange>& ranges) {
  uint32_t n = 0;
  for (const IndexRange& r : ranges) n += r.size();
  return n;
}

bool RenderMesh::on_grid(const Int3& p) const {
  // 0 <= p[k] <= hi, as one unsigned comparison each.
  const uint32_t hi = uint32_t(quantizer_.max_value());
  return uint32_t(p[0]) <= hi && uint32_t(p[1]) <= hi && uint32_t(p[2]) <= hi;
}

Status RenderMesh::reset(const QuantizedMesh& base, const Quantizer& quantizer) {
  if (quantizer.bits < kMinQuantBits || quantizer.bits > kMaxQuantBits) {
    return Status::invalid_argument("render mesh: quantization bits " +
                                    std::to_string(quantizer.bits) + " outside [" +
                                    std::to_string(kMinQuantBits) + ", " +
                                    std::to_string(kMaxQuantBits) + "]");
  }
  quantizer_ = quantizer;
  for (size_t i = 0; i + 2 < base.positions.size(); i += 3) {
    const Int3 p{base.positions[i], base.positions[i + 1], base.positions[i + 2]};
    if (!on_grid(p)) {
      return Status::corrupt("base vertex " + std::to_string(i / 3) + " is off the " +
                             std::to_string(quantizer.bits) + "-bit grid");
    }
  }
  if (Status st = lod_.reset(base); !st.is_ok()) {
    // Leave an empty mesh rather than a half-built one.
    (void)lod_.reset(QuantizedMesh{});
    slots_.clear();
    fflags_.clear();
    dirty_vertex_count_ = dirty_face_count_ = 0;
    positions_.clear();
    normals_.clear();
    faces_.clear();
    render_vertices_ = render_faces_ = 0;
    return st;
  }
  const uint32_t nv = vertex_count(), nf = face_count();
  // All new to the renderer: kDirty (unlisted) until the first take_changes(), as refine() makes
  // the vertices and faces it creates.
  VertexSlot fresh{};
  fresh.flags = kDirty;
  slots_.assign(nv, fresh);
  fflags_.assign(nf, kDirty);
  const int32_t* p = lod_.positions().data();
  for (uint32_t v = 0; v < nv; ++v) std::memcpy(slots_[v].position, p + 3 * size_t(v), 12);
  int64_t n[3];
  for (uint32_t f = 0; f < nf; ++f) {
    const uint32_t a = lod_.corner_vertex(3 * f), b = lod_.corner_vertex(3 * f + 1),
                   c = lod_.corner_vertex(3 * f + 2);
    face_cross(p + 3 * size_t(a), p + 3 * size_t(b), p + 3 * size_t(c), n);
    add_face_normal(a, n);
    add_face_normal(b, n);
    add_face_normal(c, n);
  }
  // Everything is new to the renderer (render_vertices_ = render_faces_ = 0 below): the next
  // take_changes() copies it all without marks.
  dirty_vertex_count_ = dirty_face_count_ = 0;
  logging_ = false;
  log_.clear();
  positions_.clear();
  normals_.clear();
  faces_.clear();
  render_vertices_ = render_faces_ = 0;
  return Status::ok();
}

void RenderMesh::reserve(uint32_t vertices, uint32_t faces) {
  lod_.reserve(vertices, faces);
  reserve_huge(slots_, vertices);
  reserve_huge(fflags_, faces);
  reserve_huge(positions_, size_t(vertices) * 3);
  reserve_huge(normals_, size_t(vertices) * 3);
  reserve_huge(faces_, size_t(faces) * 3);
}

[[gnu::always_inline]] inline void RenderMesh::mark_vertex(uint32_t v) {
  if (!(vflags(v) & kDirty)) {
    vflags(v) |= kDirty;
    room(dirty_vertices_, dirty_vertex_count_, 1)[0] = v;
    ++dirty_vertex_count_;
  }
}

// A vertex whose position changed, too (else take_changes() only redoes its normal).
[[gnu::always_inline]] inline void RenderMesh::mark_moved(uint32_t v) {
  vflags(v) |= kMoved;
  mark_vertex(v);
}

[[gnu::always_inline]] inline void RenderMesh::mark_face(uint32_t f) {
  if (!(fflags_[f] & kDirty)) {
    fflags_[f] |= kDirty;
    room(dirty_faces_, dirty_face_count_, 1)[0] = f;
    ++dirty_face_count_;
  }
}

[[gnu::always_inline]] inline void RenderMesh::log_vertex(uint32_t v, const int32_t* position) {
  if (logging_) [[unlikely]] log_vertex_slow(v, position);
}

void RenderMesh::log_vertex_slow(uint32_t v, const int32_t* position) {
  if (v >= log_vertices_ || (vflags(v) & kLogged)) return;
  vflags(v) |= kLogged;
  log_.push_back({v, {position[0], position[1], position[2]}, normal_sum(v)});
}

// Unsigned, so that the sums wrap instead of overflowing; only their final value (a real sum of
// a vertex's face normals, far below 2^63) is read as signed.
inline void RenderMesh::add_face_normal(uint32_t v, const int64_t* n) {
  uint64_t* s = slots_[v].sum;
  s[0] += uint64_t(n[0]);
  s[1] += uint64_t(n[1]);
  s[2] += uint64_t(n[2]);
}

inline void RenderMesh::sub_face_normal(uint32_t v, const int64_t* n) {
  uint64_t* s = slots_[v].sum;
  s[0] -= uint64_t(n[0]);
  s[1] -= uint64_t(n[1]);
  s[2] -= uint64_t(n[2]);
}

// Before a split changes anything: logs, in the order of first touch, the state of every
// vertex the split changes (vs, the ring of vs, the wings; vt is never logged: it is past
// log_vertices_, or was logged by the coarsen that removed it).
void RenderMesh::log_split(const VertexSplit& s, const int32_t* old_vs) {
  log_vertex(s.vs, old_vs);
  const uint32_t* ring = lod_.fan_ring();
  const size_t n = lod_.last_fan().size();
  // From where the walk began (the ring of a closed fan is a cycle: ring[n] = ring[0]), so that
  // the log's order does not depend on where the walk put it.
  const size_t start = lod_.last_fan_start();
  for (size_t t = 0; t <= n; ++t) {
    const size_t i = start + t <= n ? start + t : start + t - n;
    log_vertex(ring[i], slots_[ring[i]].position);
  }
  for (const uint32_t w : {s.vl, s.vr}) {
    if (w != kInvalidIndex) log_vertex(w, slots_[w].position);
  }
}

// Not vectorized: GCC moves the sums and cross products through the stack as 16-byte pairs of
// values just stored as 8-byte halves, and such a load waits for both stores (no forwarding).
[[gnu::optimize("no-tree-vectorize")]] inline bool RenderMesh::refine_one(const VertexSplit& s,
                                                                         Status* error) {
  if (!on_grid(s.vs_position) || !on_grid(s.vt_position)) [[unlikely]] {
    *error = Status::corrupt("vsplit " + std::to_string(splits_applied()) + ": position off the " +
                             std::to_string(quantizer_.bits) + "-bit grid");
    return false;
  }
  LodMesh::SplitPlan plan;
  if (!lod_.plan_refine(s, &plan, error)) [[unlikely]] return false;
  // Checked: from here on the split applies. The fan of vs and its ring, from the walk.
  const uint32_t vs = s.vs;
  const uint32_t* fan = lod_.last_fan().data();
  const uint32_t n = uint32_t(lod_.last_fan().size());
  const uint32_t* ring = lod_.fan_ring();
  // The ring's slots are read below, after the commit: request them now. The first 8 ring
  // entries whatever n is (no loop exit to mispredict): fan_ring() has room for 8, and an entry
  // past the ring is a vertex id of an earlier fan (lod_mesh.h), so still a slot.
  for (int i = 0; i < 8; ++i) __builtin_prefetch(slots_.data() + ring[i]);
  int32_t old_vs[3];
  std::memcpy(old_vs, slots_[vs].position, sizeof old_vs);  // = lod_.positions() of vs
  if (logging_) [[unlikely]] log_split(s, old_vs);
  // The run's corners get vt in the loop below over the moved faces.
  lod_.commit_refine_except_run(s, plan);

  const uint32_t vt = vertex_count() - 1, nf = face_count();
  // Slots of vertices and faces removed by coarsen() stay, so these only grow past the largest
  // mesh so far (push_back: cheaper than resize in this loop).
  if (slots_.size() == vt) {
    slots_.push_back(VertexSlot{});
  } else {
    std::fill_n(slots_[vt].sum, 3, 0);
  }
  std::memcpy(slots_[vt].position, s.vt_position.data(), 12);
  std::memcpy(slots_[vs].position, s.vs_position.data(), 12);
  if (fflags_.size() < nf) [[unlikely]] grow(fflags_, nf);
  // Room for every vertex (vs, vt, the ring, the wings) and face (the run, the new ones) this
  // split can mark, so that marking needs no check.
  VertexSlot* slots = slots_.data();
  uint8_t* fflags = fflags_.data();
  uint32_t* const table = lod_.table_of_run();  // (after commit: its push_back reallocates)
  // (One more than can be listed: a mark writes its id before it knows whether to keep it.)
  uint32_t* dv = room(dirty_vertices_, dirty_vertex_count_, size_t(n) + 6);
  uint32_t* df = room(dirty_faces_, dirty_face_count_, size_t(plan.moved) + 3);
  // Vertices and faces at or past the counts of the last take_changes() are all new to the
  // renderer, which copies them whole: they are created with kDirty set and never listed (most
  // of the ring of a split in a batch was created in that batch), so a mark only tests the flag.
  // Without a branch: whether an id is already dirty is close to random, and a mispredicted
  // branch costs more than the store.
  static_assert(kDirty == 1);
  auto mark = [slots, &dv](uint32_t v) {
    const uint64_t flags = slots[v].flags;
    *dv = v;
    dv += ~flags & kDirty;
    slots[v].flags = flags | kDirty;
  };
  auto mark_f = [fflags, &df](uint32_t f) {
    const uint8_t flags = fflags[f];
    *df = f;
    df += ~flags & kDirty;
    fflags[f] = uint8_t(flags | kDirty);
  };
  auto add = [slots](uint32_t v, const int64_t* d) {
    uint64_t* sum = slots[v].sum;
    sum[0] += uint64_t(d[0]);
    sum[1] += uint64_t(d[1]);
    sum[2] += uint64_t(d[2]);
  };
  // Positions from the slots (the same values as lod_.positions()): with the sums, one line.
  auto pos = [slots](uint32_t v) { return slots[v].position; };
  slots[vs].flags |= kMoved;
  mark(vs);
  if (vt < render_vertices_) {  // (after a coarsen)
    slots[vt].flags |= kMoved;
    mark(vt);
  } else {
    slots[vt].flags |= kDirty;
  }
  // Every face (vn, va, vb) that had vs changed: vs moved, and some of them now have vt. With
  // e = pa - pb, n(p) = (pa - p) x (pb - p) = pa x pb + p x e, so a face whose vn goes from
  // p0 to p1 changes by (p1 - p0) x e. The faces go in runs of one kind (moved to vt, or kept
  // by vs), each in fan order: fan face i is (vs, ring[i + 1], ring[i]), so a ring vertex inside
  // a run, in faces i - 1 and i, changes by delta x (e(i - 1) + e(i)) = delta x (p(ring[i + 1])
  // - p(ring[i - 1])), one cross product, and one at an end of a run by that of its end face
  // (the next run adds the other). The e of a run add up to p(last) - p(first), so the sums of
  // vs and vt take one cross product per run (and pa x pb per moved face). The sums are exact
  // integers (wrapping uint64_t, as in add_face_normal()), so the grouping does not matter.
  const int64_t o[3] = {old_vs[0], old_vs[1], old_vs[2]};
  const int64_t pt[3] = {s.vt_position[0], s.vt_position[1], s.vt_position[2]};
  const int64_t ds[3] = {int64_t(s.vs_position[0]) - o[0], int64_t(s.vs_position[1]) - o[1],
                         int64_t(s.vs_position[2]) - o[2]};
  const int64_t dt[3] = {pt[0] - o[0], pt[1] - o[1], pt[2] - o[2]};
  const bool vs_moved = ds[0] != 0 || ds[1] != 0 || ds[2] != 0;
  uint64_t acc_vs[3] = {0, 0, 0}, acc_vt[3] = {0, 0, 0};
  // Faces [i0, i1) of the fan, moved to vt (to_vt) or kept by vs (which moved by ds): ring
  // vertices i0 .. i1.
  auto run = [&](uint32_t i0, uint32_t i1, bool to_vt) __attribute__((always_inline)) {
    if (i0 >= i1) return;
    const int64_t* delta = to_vt ? dt : ds;
    // delta x (pn - pp) into the sum of v.
    auto add_cross = [&](uint32_t v, const int32_t* pn, const int32_t* pp) {
      const int64_t e[3] = {int64_t(pn[0]) - pp[0], int64_t(pn[1]) - pp[1],
                            int64_t(pn[2]) - pp[2]};
      int64_t d[3];
      cross(delta, e, d);
      add(v, d);
    };
    const int32_t* const p_first = pos(ring[i0]);
    const int32_t* pp = p_first;  // p(ring[i - 1]), or p(ring[i0]) at the first
    const int32_t* pc = p_first;  // p(ring[i])
    uint64_t papb[3] = {0, 0, 0};
    for (uint32_t i = i0; i < i1; ++i) {
      const uint32_t v = ring[i];
      const int32_t* pn = pos(ring[i + 1]);
      mark(v);
      add_cross(v, pn, pp);
      if (to_vt) {
        // Face i: pa x pb.
        const int64_t a[3] = {pn[0], pn[1], pn[2]}, b3[3] = {pc[0], pc[1], pc[2]};
        int64_t x[3];
        cross(a, b3, x);
        for (int k = 0; k < 3; ++k) papb[k] += uint64_t(x[k]);
        const uint32_t c = fan[i];
        table[2 * size_t(c)] = vt;  // (the rest of commit_refine)
        mark_f(c / 3);
      }
      pp = pc;
      pc = pn;
    }
    mark(ring[i1]);
    add_cross(ring[i1], pc, pp);  // the last face's va: only that face
    const int64_t sum_e[3] = {int64_t(pc[0]) - p_first[0], int64_t(pc[1]) - p_first[1],
                              int64_t(pc[2]) - p_first[2]};
    int64_t x[3];
    if (to_vt) {
      cross(o, sum_e, x);
      for (int k = 0; k < 3; ++k) acc_vs[k] -= papb[k] + uint64_t(x[k]);
      cross(pt, sum_e, x);
      for (int k = 0; k < 3; ++k) acc_vt[k] += papb[k] + uint64_t(x[k]);
    } else {
      cross(ds, sum_e, x);
      for (int k = 0; k < 3; ++k) acc_vs[k] += uint64_t(x[k]);
    }
  };
  // Fan positions [lo, hi) and [0, hi - n) moved to vt. Faces kept by a vs that did not move
  // do not change.
  const uint32_t lo = plan.first, hi = plan.first + plan.moved;
  if (hi <= n) {
    run(lo, hi, true);
    if (vs_moved) {
      run(0, lo, false);
      run(hi, n, false);
    }
  } else {
    run(lo, n, true);
    run(0, hi - n, true);
    if (vs_moved) run(hi - n, lo, false);
  }
  // The new faces at the end of the face array, fl = (vs, vt, vl) and/or fr = (vt, vs, vr):
  // with u = pt - ps, n(fl) = u x (pl - ps) and n(fr) = (ps - pt) x (pr - pt) = u x (ps - pr),
  // each added to its wing, and both to vs and vt. (A wing may have no face in the fan of vs.)
  const int32_t* ps = pos(vs);
  const int64_t u[3] = {pt[0] - ps[0], pt[1] - ps[1], pt[2] - ps[2]};
  uint32_t f_new = nf - s.face_count();
  auto new_face = [&](uint32_t wing, const int32_t* p, const int32_t* q) {
    const int64_t e[3] = {int64_t(p[0]) - q[0], int64_t(p[1]) - q[1], int64_t(p[2]) - q[2]};
    int64_t x[3];
    cross(u, e, x);
    add(wing, x);
    mark(wing);
    for (int k = 0; k < 3; ++k) {
      acc_vs[k] += uint64_t(x[k]);
      acc_vt[k] += uint64_t(x[k]);
    }
    if (f_new < render_faces_) {
      mark_f(f_new);
    } else {
      fflags[f_new] |= kDirty;
    }
    ++f_new;
  };
  if (s.vl != kInvalidIndex) new_face(s.vl, pos(s.vl), ps);
  if (s.vr != kInvalidIndex) new_face(s.vr, ps, pos(s.vr));
  for (int k = 0; k < 3; ++k) {
    slots[vs].sum[k] += acc_vs[k];
    slots[vt].sum[k] += acc_vt[k];
  }
  dirty_vertex_count_ = size_t(dv - dirty_vertices_.data());
  dirty_face_count_ = size_t(df - dirty_faces_.data());
  return true;
}

Status RenderMesh::refine(const VertexSplit& s) {
  Status error;
  if (!refine_one(s, &error)) return error;
  return Status::ok();
}

Status RenderMesh::refine(std::span<const VertexSplit> splits, size_t* applied) {
  // The fan walk and the neighbours' sums are cache misses: load them ahead. vs's corner slot,
  // position and vertex slot and the wings' corner slots kFar splits ahead, then its fan kNear
  // splits ahead, a face per split (common/fan_prefetch.h), with the vertex slot (sum, flags,
  // position: one line) of each face's vertices and the face's flags. That walk costs about
  // 90 ns a split, which pays only once the mesh is out of cache (A/B, min CPU of 8 x 5 runs:
  // knot-1m 489 against 855 ms, bunny 19.2 against 20.5, fandisk 2.65 against 2.03); below
  // kWalkFaces faces, only vs's first face and the wings are prefetched.
  constexpr size_t kFar = 16, kNear = 10, kWalkAhead = 4;
  const size_t n = splits.size();
  auto prefetch_vertex = [this](uint32_t v) {
    __builtin_prefetch(slots_.data() + v);  // sum, flags and position: one line
  };
  prefetch_.clear();
  for (size_t k = 0; k < n && k < kNear; ++k) prefetch_.start(lod_, splits[k].vs);
  size_t k = 0;
  Status st;
  for (; k < n; ++k) {
    const uint32_t nv = vertex_count();
    if (k + kFar < n && splits[k + kFar].vs < nv) {
      lod_.prefetch_vertex(splits[k + kFar].vs);
      prefetch_vertex(splits[k + kFar].vs);
      lod_.prefetch_corner_slot(splits[k + kFar].vl);
      lod_.prefetch_corner_slot(splits[k + kFar].vr);
    }
    const bool walk_ahead = face_count() >= kWalkFaces;
    lod_.set_fans_prefetched(walk_ahead);
    if (walk_ahead) {
      if (k + kNear < n) {
        const uint32_t v = splits[k + kNear].vs;
        prefetch_.start(lod_, v);
        if (v < nv && lod_.vertex_corner(v) < lod_.corner_count()) {
          __builtin_prefetch(fflags_.data() + lod_.vertex_corner(v) / 3);
        }
      }
      // (The face flags too: on knot-1m, marking the run's faces waited for them.)
      prefetch_.step(lod_, prefetch_vertex,
                     [this](uint32_t f) { __builtin_prefetch(fflags_.data() + f); });
    } else if (k + kWalkAhead < n) {
      const VertexSplit& a = splits[k + kWalkAhead];
      lod_.prefetch_fan(a.vs);
      for (const uint32_t v : {a.vs, a.vl, a.vr}) {
        if (v < nv) prefetch_vertex(v);
      }
    }
    if (!refine_one(splits[k], &st)) break;
  }
  lod_.set_fans_prefetched(false);  // (for refine(split))
  if (applied != nullptr) *applied = k;
  return st;
}

Status RenderMesh::coarsen(std::span<const VertexSplit> splits, size_t* undone) {
  // As refine(span): coarsen() waits on the fans of vt (LodMesh::coarsen gives its corners back
  // to vs) and of vs (the normal sums of its ring), on the ring's vertex slots and on the fan
  // faces' flags, all scattered. The d-th split undone from now is splits[n - 1 - d], whose vt
  // is then the last vertex but d: its slot and corner are fetched kFar splits ahead, and the
  // two fans walked kNear ahead (two walks a split, within FanPrefetcher::kMaxWalks).
  constexpr size_t kFar = 16, kNear = 6;
  const size_t n = splits.size();
  auto prefetch_vertex = [this](uint32_t v) { __builtin_prefetch(slots_.data() + v); };
  auto prefetch_flags = [this](uint32_t f) { __builtin_prefetch(fflags_.data() + f); };
  auto split_at = [&](size_t d) -> const VertexSplit& { return splits[n - 1 - d]; };
  // vt of the split undone d-th from now, or kInvalidIndex past the base.
  auto vt_at = [this](size_t d) {
    const uint32_t nv = vertex_count();
    return d < splits_applied() && d < nv ? nv - 1 - uint32_t(d) : kInvalidIndex;
  };
  prefetch_.clear();
  const bool walk = face_count() >= kWalkFaces;
  if (walk) {
    for (size_t d = 0; d < n && d < kNear; ++d) {
      prefetch_.start(lod_, vt_at(d));
      prefetch_.start(lod_, split_at(d).vs);
    }
  }
  size_t done = 0;
  Status st;
  for (; done < n; ++done) {
    const uint32_t nv = vertex_count();
    if (done + kFar < n) {
      const VertexSplit& a = split_at(done + kFar);
      for (const uint32_t v : {a.vs, vt_at(kFar)}) {
        if (v < nv) {
          lod_.prefetch_vertex(v);
          prefetch_vertex(v);
        }
      }
    }
    if (walk) {
      if (done + kNear < n) {
        prefetch_.start(lod_, vt_at(kNear));
        prefetch_.start(lod_, split_at(done + kNear).vs);
      }
      prefetch_.step(lod_, prefetch_vertex, prefetch_flags);
    } else if (done + 4 < n) {
      const VertexSplit& a = split_at(done + 4);
      lod_.prefetch_fan(a.vs);
      lod_.prefetch_fan(vt_at(4));
      if (a.vs < nv) prefetch_vertex(a.vs);
    }
    st = coarsen(split_at(done));
    if (!st.is_ok()) break;
  }
  if (undone != nullptr) *undone = done;
  return st;
}

Status RenderMesh::coarsen(const VertexSplit& s) {
  const uint32_t nv = vertex_count(), nf_before = face_count();
  const uint32_t removed = s.face_count();
  if (splits_applied() == 0 || s.vs >= nv || removed == 0 || removed > nf_before) {
    return lod_.coarsen(s);  // refused there, with its message
  }
  const uint32_t vs = s.vs, vt = nv - 1;
  int32_t old_vs[3], old_vt[3];
  std::memcpy(old_vs, slots_[vs].position, sizeof old_vs);
  std::memcpy(old_vt, slots_[vt].position, sizeof old_vt);
  uint32_t removed_corners[6];
  for (uint32_t k = 0; k < 3 * removed; ++k) {
    removed_corners[k] = lod_.corner_vertex(3 * (nf_before - removed) + k);
  }
  PM_RETURN_IF_ERROR(lod_.coarsen(s));
  std::memcpy(slots_[vs].position, &lod_.positions()[3 * size_t(vs)], 12);

  const uint32_t nf = face_count();
  // Positions from the slots, as in refine().
  const VertexSlot* slots = slots_.data();
  auto pos = [slots](uint32_t v) { return slots[v].position; };
  const uint32_t* table = lod_.table();
  // The faces of vt that stay went back to vs: mark them, then walk every face of vs.
  for (const uint32_t c : lod_.last_fan()) {
    if (c < 3 * nf) fflags_[c / 3] |= kMark;
  }
  log_vertex(vs, old_vs);
  log_vertex(vt, old_vt);
  lod_.corners_around(vs, fan_);
  // Each face (vs, va, vb) of the new fan had vs or vt at its first corner, which moves to the
  // position of vs: with e = pa - pb, face_cross(p, pa, pb) = pa x pb + p x e, so the face's
  // normal changes by (p(vs) - p(before)) x e, one cross product, added to va and vb. vs ends
  // with the faces of both stars but the two removed, vt with none, so
  //   sum(vs) = sum(vs) + sum(vt) - 2 n(removed faces) + the changes of the fan's faces,
  // exactly (the sums are wrapping integers, see add_face_normal()).
  const int32_t* const p_vs = pos(vs);
  const int64_t from_vs[3] = {int64_t(p_vs[0]) - old_vs[0], int64_t(p_vs[1]) - old_vs[1],
                              int64_t(p_vs[2]) - old_vs[2]};
  const int64_t from_vt[3] = {int64_t(p_vs[0]) - old_vt[0], int64_t(p_vs[1]) - old_vt[1],
                              int64_t(p_vs[2]) - old_vt[2]};
  uint64_t acc[3] = {0, 0, 0};  // wrapping, as the sums (a fan may be thousands of faces)
  int64_t d[3], n_old[3];
  for (const uint32_t c : fan_) {
    const uint32_t f = c / 3;
    const bool was_vt = fflags_[f] & kMark;
    const uint32_t va = LodMesh::vertex_at(table, next_corner(c)),
                   vb = LodMesh::vertex_at(table, prev_corner(c));
    const int32_t *pa = pos(va), *pb = pos(vb);
    log_vertex(va, pa);
    log_vertex(vb, pb);
    const int64_t e[3] = {int64_t(pa[0]) - pb[0], int64_t(pa[1]) - pb[1],
                          int64_t(pa[2]) - pb[2]};
    cross(was_vt ? from_vt : from_vs, e, d);
    add_face_normal(va, d);
    add_face_normal(vb, d);
    for (int k = 0; k < 3; ++k) acc[k] += uint64_t(d[k]);
    mark_vertex(va);
    mark_vertex(vb);
    if (was_vt) {
      fflags_[f] &= uint8_t(~kMark);
      mark_face(f);
    }
  }
  // The removed faces take their normal out of their wing, and twice out of vs (in acc).
  for (uint32_t r = 0; r < removed; ++r) {
    const uint32_t* t = removed_corners + 3 * r;
    const int32_t* q[3];
    for (int k = 0; k < 3; ++k) {
      q[k] = t[k] == vs ? old_vs : t[k] == vt ? old_vt : pos(t[k]);
      log_vertex(t[k], q[k]);
    }
    face_cross(q[0], q[1], q[2], n_old);
    for (int k = 0; k < 3; ++k) acc[k] -= 2 * uint64_t(n_old[k]);
    for (int k = 0; k < 3; ++k) {
      if (t[k] != vs && t[k] != vt) {
        sub_face_normal(t[k], n_old);
        mark_vertex(t[k]);
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    slots_[vs].sum[k] += slots_[vt].sum[k] + acc[k];
    slots_[vt].sum[k] = 0;
  }
  mark_moved(vs);
  return Status::ok();
}

std::array<float, 3> RenderMesh::position_of(uint32_t v) const {
  const int32_t* g = slots_[v].position;
  return {float(quantizer_.to_model(g[0], 0)), float(quantizer_.to_model(g[1], 1)),
          float(quantizer_.to_model(g[2], 2))};
}

std::array<float, 3> RenderMesh::normal_from_sum(const std::array<uint64_t, 3>& sum) {
  std::array<float, 3> out;
  normalize_sum(sum.data(), out.data());
  return out;
}

std::array<float, 3> RenderMesh::normal_of(uint32_t v) const {
  return normal_from_sum(normal_sum(v));
}

ChangeSet RenderMesh::take_changes() {
  ChangeSet out;
  take_changes(&out);
  return out;
}

void RenderMesh::take_changes(ChangeSet* out) {
  out->clear();
  const uint32_t nv = vertex_count(), nf = face_count();
  const uint32_t pv = render_vertices_, pf = render_faces_;
  out->vertex_count = nv;
  out->face_count = nf;
  out->previous_vertex_count = pv;
  out->previous_face_count = pf;
  positions_.resize(size_t(nv) * 3);
  normals_.resize(size_t(nv) * 3);
  faces_.resize(size_t(nf) * 3);

  // Vertices, listed as they are found to differ.
  // In index order: the dirty vertices are scattered over arrays of up to tens of MB, and an
  // increasing walk shares pages and lines between neighbours (and lists the changes sorted).
  const size_t dirty = dirty_vertex_count_;
  const bool prefetch = nf >= kTakePrefetchFaces;  // else the mesh is in cache
  // At most one range per listed id, plus the new elements': reserved once, so that a fresh
  // ChangeSet does not reallocate its way up (its growth was about 2 % of the instructions of
  // client_refine on bunny).
  out->positions.reserve(dirty + 1);
  out->normals.reserve(dirty + 1);
  out->faces.reserve(dirty_face_count_ + 1);
  RangeWriter positions(out->positions), normals(out->normals);
  // Local pointers: the flag and buffer stores would otherwise make GCC reload every vector's
  // data pointer (and out's fields) after each one.
  VertexSlot* const slots = slots_.data();
  float* const pbuf = positions_.data();
  float* const nbuf = normals_.data();
  const Quantizer q = quantizer_;
  auto to_float = [&q](const int32_t* g, float* out) {
    out[0] = float(q.to_model(g[0], 0));
    out[1] = float(q.to_model(g[1], 1));
    out[2] = float(q.to_model(g[2], 2));
  };
  const uint32_t listed_v = std::min(nv, pv);  // vertices at or past pv are all copied below
  // Two passes: every dirty vertex's normal, then the positions of the moved ones (vs of each
  // split: about one dirty vertex in five), whose ids the first pass writes over the ids it
  // has read. A branch on kMoved inside one pass was mispredicted about as often as it was
  // taken, and each miss refetched the loads of the slots after it.
  uint32_t* const moved = dirty_vertices_.data();
  size_t moved_count = 0;
  static_assert(kMoved == 8);
  auto do_vertex = [&](uint32_t v) __attribute__((always_inline)) {
    const uint64_t flags = slots[v].flags;
    slots[v].flags = flags & ~uint64_t(kDirty | kMoved);
    if (v >= listed_v) return;
    moved[moved_count] = v;  // (index <= that of the id being read: already read)
    moved_count += (flags >> 3) & 1;
    float nrm[3];
    normalize_sum(slots[v].sum, nrm);
    float* nd = nbuf + 3 * size_t(v);
    if (std::memcmp(nd, nrm, sizeof nrm) != 0) normals.add(v);
    std::memcpy(nd, nrm, sizeof nrm);
  };
  if (prefetch) {
    sort_ids(dirty_vertices_.data(), dirty, uint32_t(slots_.size()), bits_);
    const uint32_t* ids = dirty_vertices_.data();
    for (size_t i = 0; i < dirty; ++i) {
      // Dirty vertices are scattered: load the ones a few places ahead while this one is done.
      if (i + 8 < dirty) {
        // (The slot of a removed vertex too: its flags are cleared.)
        __builtin_prefetch(slots + ids[i + 8]);
        if (ids[i + 8] < nv) __builtin_prefetch(nbuf + 3 * size_t(ids[i + 8]));
      }
      do_vertex(ids[i]);
    }
  } else {
    for_each_sorted(dirty_vertices_.data(), dirty, uint32_t(slots_.size()), bits_, do_vertex);
  }
  for (size_t i = 0; i < moved_count; ++i) {
    if (prefetch && i + 8 < moved_count) {
      __builtin_prefetch(slots + moved[i + 8]);
      __builtin_prefetch(pbuf + 3 * size_t(moved[i + 8]));
    }
    const uint32_t v = moved[i];
    float pos[3];
    to_float(slots[v].position, pos);
    float* pd = pbuf + 3 * size_t(v);
    if (std::memcmp(pd, pos, sizeof pos) != 0) positions.add(v);
    std::memcpy(pd, pos, sizeof pos);
  }
  // The vertices new to the renderer, in order (refine() creates them with kDirty set and
  // lists none of them).
  for (uint32_t v = pv; v < nv; ++v) {
    slots[v].flags &= ~uint64_t(kDirty | kMoved);
    to_float(slots[v].position, pbuf + 3 * size_t(v));
    normalize_sum(slots[v].sum, nbuf + 3 * size_t(v));
  }
  positions.flush();
  normals.flush();
  if (nv > pv) {
    push_run(out->positions, pv, nv);
    push_run(out->normals, pv, nv);
  }
  dirty_vertex_count_ = 0;

  const size_t dirty_faces = dirty_face_count_;
  RangeWriter faces(out->faces);
  const uint32_t* const table = lod_.table();
  uint32_t* const fbuf = faces_.data();
  uint8_t* const ff = fflags_.data();
  const uint32_t listed_f = std::min(nf, pf);  // faces at or past pf are all copied below
  uint32_t corners_changed = 0;
  auto do_face = [&](uint32_t f) __attribute__((always_inline)) {
    ff[f] &= uint8_t(~kDirty);
    if (f >= listed_f) return;
    uint32_t* fd = fbuf + 3 * size_t(f);
    const uint32_t* fs = table + 6 * size_t(f);  // (vertex, opposite) pairs
    const uint32_t a = fs[0], b = fs[2], c = fs[4];
    const uint32_t diff = (fd[0] != a) + (fd[1] != b) + (fd[2] != c);
    if (diff) faces.add(f);
    corners_changed += diff;
    fd[0] = a;  // (std::copy_n of 3 is a call to memmove)
    fd[1] = b;
    fd[2] = c;
  };
  if (prefetch) {
    sort_ids(dirty_faces_.data(), dirty_faces, uint32_t(fflags_.size()), bits_);
    const uint32_t* ids = dirty_faces_.data();
    for (size_t i = 0; i < dirty_faces; ++i) {
      if (i + 8 < dirty_faces && ids[i + 8] < nf) {
        __builtin_prefetch(fbuf + 3 * size_t(ids[i + 8]));
        __builtin_prefetch(table + 6 * size_t(ids[i + 8]));
      }
      do_face(ids[i]);
    }
  } else {
    for_each_sorted(dirty_faces_.data(), dirty_faces, uint32_t(fflags_.size()), bits_, do_face);
  }
  out->corners_changed = corners_changed;
  if (nf > pf) {
    for (size_t c = 3 * size_t(pf); c < 3 * size_t(nf); ++c) fbuf[c] = table[2 * c];
    for (uint32_t f = pf; f < nf; ++f) ff[f] &= uint8_t(~kDirty);
  }
  dirty_face_count_ = 0;
  faces.flush();
  if (nf > pf) push_run(out->faces, pf, nf);
  render_vertices_ = nv;
  render_faces_ = nf;
}

void RenderMesh::begin_touch_log() {
  for (const VertexState& s : log_) vflags(s.vertex) &= ~uint64_t(kLogged);
  log_.clear();
  logging_ = true;
  log_vertices_ = vertex_count();
}

std::vector<VertexState> RenderMesh::end_touch_log() {
  for (const VertexState& s : log_) vflags(s.vertex) &= ~uint64_t(kLogged);
  logging_ = false;
  return std::move(log_);
}

}  // namespace pm
