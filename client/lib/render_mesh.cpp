#include "client/lib/render_mesh.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <string>

#include "common/corner_table.h"

namespace pm {

namespace {

// (p1 - p0) x (p2 - p0) on the grid: |coordinates| < 2^24, so each product is below 2^48 and
// each component below 2^49 in magnitude.
inline void face_cross(const int32_t* p0, const int32_t* p1, const int32_t* p2, int64_t* n) {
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

// Turns ids (distinct, all < prev) into sorted merged ranges, then appends [prev, cur) when the
// count grew. Few ids are sorted; many are set in a bitmap of prev bits and read back in order,
// which costs prev / 64 word reads instead of a sort. `bits` is scratch (left all zero).
void make_ranges(std::vector<uint32_t>& ids, uint32_t prev, uint32_t cur,
                 std::vector<uint64_t>& bits, std::vector<IndexRange>& out) {
  const size_t words = (size_t(prev) + 63) / 64;
  if (ids.size() * 16 < words) {
    std::sort(ids.begin(), ids.end());
    for (const uint32_t id : ids) push_run(out, id, id + 1);
  } else {
    if (bits.size() < words) bits.resize(words, 0);
    for (const uint32_t id : ids) bits[id >> 6] |= uint64_t(1) << (id & 63);
    for (size_t w = 0; w < words; ++w) {
      uint64_t word = bits[w];
      if (word == 0) continue;
      bits[w] = 0;
      // Each run of ones in the word is a range.
      while (word != 0) {
        const int start = __builtin_ctzll(word);
        const uint64_t shifted = word >> start;
        const int length = ~shifted == 0 ? 64 - start : __builtin_ctzll(~shifted);
        const uint32_t begin = uint32_t(w * 64) + uint32_t(start);
        push_run(out, begin, begin + uint32_t(length));
        word = length + start >= 64 ? 0 : word & ~(((uint64_t(1) << length) - 1) << start);
      }
    }
  }
  if (cur > prev) push_run(out, prev, cur);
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
  const int32_t hi = quantizer_.max_value();
  return p[0] >= 0 && p[0] <= hi && p[1] >= 0 && p[1] <= hi && p[2] >= 0 && p[2] <= hi;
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
    sums_.clear();
    vflags_.clear();
    fflags_.clear();
    dirty_vertices_.clear();
    dirty_faces_.clear();
    positions_.clear();
    normals_.clear();
    faces_.clear();
    render_vertices_ = render_faces_ = 0;
    return st;
  }
  const uint32_t nv = vertex_count(), nf = face_count();
  sums_.assign(size_t(nv) * 3, 0);
  vflags_.assign(nv, 0);
  fflags_.assign(nf, 0);
  const int32_t* p = lod_.positions().data();
  const uint32_t* ix = lod_.indices().data();
  int64_t n[3];
  for (uint32_t f = 0; f < nf; ++f) {
    face_cross(p + 3 * ix[3 * f], p + 3 * ix[3 * f + 1], p + 3 * ix[3 * f + 2], n);
    for (int k = 0; k < 3; ++k) add_face_normal(ix[3 * f + k], n);
  }
  // Everything is new to the renderer.
  dirty_vertices_.clear();
  dirty_faces_.clear();
  for (uint32_t v = 0; v < nv; ++v) mark_moved(v);
  for (uint32_t f = 0; f < nf; ++f) mark_face(f);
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
  sums_.reserve(size_t(vertices) * 3);
  vflags_.reserve(vertices);
  fflags_.reserve(faces);
}

[[gnu::always_inline]] inline void RenderMesh::mark_vertex(uint32_t v) {
  if (!(vflags_[v] & kDirty)) {
    vflags_[v] |= kDirty;
    dirty_vertices_.push_back(v);
  }
}

// A vertex whose position changed, too (else take_changes() only redoes its normal).
[[gnu::always_inline]] inline void RenderMesh::mark_moved(uint32_t v) {
  vflags_[v] |= kMoved;
  mark_vertex(v);
}

[[gnu::always_inline]] inline void RenderMesh::mark_face(uint32_t f) {
  if (!(fflags_[f] & kDirty)) {
    fflags_[f] |= kDirty;
    dirty_faces_.push_back(f);
  }
}

[[gnu::always_inline]] inline void RenderMesh::log_vertex(uint32_t v, const int32_t* position) {
  if (logging_) [[unlikely]] log_vertex_slow(v, position);
}

void RenderMesh::log_vertex_slow(uint32_t v, const int32_t* position) {
  if (v >= log_vertices_ || (vflags_[v] & kLogged)) return;
  vflags_[v] |= kLogged;
  log_.push_back({v, {position[0], position[1], position[2]}, normal_sum(v)});
}

// Unsigned, so that the sums wrap instead of overflowing; only their final value (a real sum of
// a vertex's face normals, far below 2^63) is read as signed.
inline void RenderMesh::add_face_normal(uint32_t v, const int64_t* n) {
  uint64_t* s = &sums_[3 * size_t(v)];
  s[0] += uint64_t(n[0]);
  s[1] += uint64_t(n[1]);
  s[2] += uint64_t(n[2]);
}

inline void RenderMesh::sub_face_normal(uint32_t v, const int64_t* n) {
  uint64_t* s = &sums_[3 * size_t(v)];
  s[0] -= uint64_t(n[0]);
  s[1] -= uint64_t(n[1]);
  s[2] -= uint64_t(n[2]);
}

Status RenderMesh::refine(const VertexSplit& s) {
  if (!on_grid(s.vs_position) || !on_grid(s.vt_position)) {
    return Status::corrupt("vsplit " + std::to_string(splits_applied()) + ": position off the " +
                           std::to_string(quantizer_.bits) + "-bit grid");
  }
  const uint32_t vs = s.vs;
  int32_t old_vs[3] = {0, 0, 0};
  if (vs < vertex_count()) std::memcpy(old_vs, &lod_.positions()[3 * size_t(vs)], sizeof old_vs);
  PM_RETURN_IF_ERROR(lod_.refine(s));

  const uint32_t vt = vertex_count() - 1, nf = face_count();
  // Slots of vertices and faces removed by coarsen() stay, so these only grow past the largest
  // mesh so far (push_back: cheaper than resize in this loop).
  if (vflags_.size() == vt) {
    vflags_.push_back(0);
    for (int k = 0; k < 3; ++k) sums_.push_back(0);
  } else {
    std::fill_n(&sums_[3 * size_t(vt)], 3, 0);
  }
  while (fflags_.size() < nf) fflags_.push_back(0);
  const int32_t* p = lod_.positions().data();
  const uint32_t* ix = lod_.indices().data();
  log_vertex(vs, old_vs);
  mark_moved(vs);
  mark_moved(vt);
  // Every face (vn, va, vb) that had vs changed: vs moved, and some of them now have vt. With
  // n(p) = (pa - p) x (pb - p), n(p1) - n(p0) = (p1 - p0) x (pa - pb): one cross product per
  // face gives the change for va and vb; the sums of vs and vt add up in registers.
  const int32_t* pt = p + 3 * size_t(vt);
  const int64_t ds[3] = {int64_t(s.vs_position[0]) - old_vs[0], int64_t(s.vs_position[1]) - old_vs[1],
                         int64_t(s.vs_position[2]) - old_vs[2]};
  const int64_t dt[3] = {int64_t(pt[0]) - old_vs[0], int64_t(pt[1]) - old_vs[1],
                         int64_t(pt[2]) - old_vs[2]};
  const bool vs_moved = ds[0] != 0 || ds[1] != 0 || ds[2] != 0;
  // The fan is in turn_next order, so face i's vb is face i-1's va: each neighbour is logged,
  // marked and updated once, with the changes of its two faces added up.
  int64_t acc_vs[3] = {0, 0, 0}, acc_vt[3] = {0, 0, 0}, n_old[3], n_new[3];
  int64_t d[3], d_prev[3] = {0, 0, 0}, both[3];
  const std::vector<uint32_t>& fan = lod_.last_fan();
  uint32_t va = kInvalidIndex;
  for (size_t i = 0; i < fan.size(); ++i) {
    const uint32_t c = fan[i];
    const uint32_t vb = ix[prev_corner(c)];
    va = ix[next_corner(c)];
    assert(i == 0 || vb == ix[next_corner(fan[i - 1])]);
    const int32_t* pa = p + 3 * size_t(va);
    const int32_t* pb = p + 3 * size_t(vb);
    if (i == 0) {
      log_vertex(vb, pb);
      mark_vertex(vb);
    }
    log_vertex(va, pa);
    mark_vertex(va);
    const int64_t e[3] = {int64_t(pa[0]) - pb[0], int64_t(pa[1]) - pb[1], int64_t(pa[2]) - pb[2]};
    if (ix[c] == vt) {
      face_cross(old_vs, pa, pb, n_old);
      cross(dt, e, d);
      for (int k = 0; k < 3; ++k) {
        acc_vs[k] -= n_old[k];
        acc_vt[k] += n_old[k] + d[k];
      }
      mark_face(c / 3);
    } else if (vs_moved) {
      cross(ds, e, d);
      for (int k = 0; k < 3; ++k) acc_vs[k] += d[k];
    } else {
      d[0] = d[1] = d[2] = 0;
    }
    for (int k = 0; k < 3; ++k) {
      both[k] = d_prev[k] + d[k];
      d_prev[k] = d[k];
    }
    add_face_normal(vb, both);
  }
  if (va != kInvalidIndex) add_face_normal(va, d_prev);  // the last face's va
  add_face_normal(vs, acc_vs);
  add_face_normal(vt, acc_vt);
  // The new faces, (vs, vt, vl) and/or (vt, vs, vr), at the end of the face array.
  for (uint32_t f = nf - s.face_count(); f < nf; ++f) {
    const uint32_t* t = ix + 3 * size_t(f);
    face_cross(p + 3 * size_t(t[0]), p + 3 * size_t(t[1]), p + 3 * size_t(t[2]), n_new);
    for (int k = 0; k < 3; ++k) {
      log_vertex(t[k], p + 3 * size_t(t[k]));  // a wing with no face in the fan of vs
      add_face_normal(t[k], n_new);
      mark_vertex(t[k]);
    }
    mark_face(f);
  }
  return Status::ok();
}

Status RenderMesh::refine(std::span<const VertexSplit> splits, size_t* applied) {
  // The fan walk and the neighbours' sums are cache misses: load them ahead. vs's corner slot,
  // position and sum kFar splits ahead, then its fan kNear splits ahead, a face per split
  // (common/fan_prefetch.h), with the positions, sums and flags of each face's vertices. That
  // walk costs about 90 ns a split, which pays only once the mesh is out of cache (A/B, min CPU
  // of 8 x 5 runs: knot-1m 489 against 855 ms, bunny 19.2 against 20.5, fandisk 2.65 against
  // 2.03); below kWalkFaces faces, only vs's first face and the wings are prefetched.
  constexpr size_t kFar = 16, kNear = 10, kWalkAhead = 4;
  constexpr uint32_t kWalkFaces = 32768;
  const size_t n = splits.size();
  auto prefetch_vertex = [this](uint32_t v) {
    prefetch_bytes(sums_.data() + 3 * size_t(v), 24);
    prefetch_bytes(lod_.positions().data() + 3 * size_t(v), 12);
    __builtin_prefetch(vflags_.data() + v);
  };
  prefetch_.clear();
  for (size_t k = 0; k < n && k < kNear; ++k) prefetch_.start(lod_, splits[k].vs);
  size_t k = 0;
  Status st;
  for (; k < n; ++k) {
    if (k + kFar < n && splits[k + kFar].vs < vertex_count()) {
      lod_.prefetch_vertex(splits[k + kFar].vs);
      prefetch_vertex(splits[k + kFar].vs);
    }
    if (face_count() >= kWalkFaces) {
      if (k + kNear < n) prefetch_.start(lod_, splits[k + kNear].vs);
      prefetch_.step(lod_, prefetch_vertex);
    } else if (k + kWalkAhead < n) {
      const VertexSplit& a = splits[k + kWalkAhead];
      lod_.prefetch_fan(a.vs);
      for (const uint32_t v : {a.vs, a.vl, a.vr}) {
        if (v < vertex_count()) prefetch_vertex(v);
      }
    }
    st = refine(splits[k]);
    if (!st.is_ok()) break;
  }
  if (applied != nullptr) *applied = k;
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
  std::memcpy(old_vs, &lod_.positions()[3 * size_t(vs)], sizeof old_vs);
  std::memcpy(old_vt, &lod_.positions()[3 * size_t(vt)], sizeof old_vt);
  uint32_t removed_corners[6];
  std::copy_n(&lod_.indices()[3 * size_t(nf_before - removed)], 3 * removed, removed_corners);
  PM_RETURN_IF_ERROR(lod_.coarsen(s));

  const uint32_t nf = face_count();
  const int32_t* p = lod_.positions().data();
  const uint32_t* ix = lod_.indices().data();
  // The faces of vt that stay went back to vs: mark them, then walk every face of vs.
  for (const uint32_t c : lod_.last_fan()) {
    if (c < 3 * nf) fflags_[c / 3] |= kMark;
  }
  log_vertex(vs, old_vs);
  log_vertex(vt, old_vt);
  lod_.corners_around(vs, fan_);
  int64_t n_old[3], n_new[3], d[3];
  for (const uint32_t c : fan_) {
    const uint32_t f = c / 3;
    const bool was_vt = fflags_[f] & kMark;
    const uint32_t va = ix[next_corner(c)], vb = ix[prev_corner(c)];
    log_vertex(va, p + 3 * size_t(va));
    log_vertex(vb, p + 3 * size_t(vb));
    face_cross(was_vt ? old_vt : old_vs, p + 3 * size_t(va), p + 3 * size_t(vb), n_old);
    face_cross(p + 3 * size_t(vs), p + 3 * size_t(va), p + 3 * size_t(vb), n_new);
    sub_face_normal(was_vt ? vt : vs, n_old);
    add_face_normal(vs, n_new);
    for (int k = 0; k < 3; ++k) d[k] = n_new[k] - n_old[k];
    add_face_normal(va, d);
    add_face_normal(vb, d);
    mark_vertex(va);
    mark_vertex(vb);
    if (was_vt) {
      fflags_[f] &= uint8_t(~kMark);
      mark_face(f);
    }
  }
  // The removed faces take their normal out of vs, vt and the wing.
  for (uint32_t r = 0; r < removed; ++r) {
    const uint32_t* t = removed_corners + 3 * r;
    const int32_t* q[3];
    for (int k = 0; k < 3; ++k) {
      q[k] = t[k] == vs ? old_vs : t[k] == vt ? old_vt : p + 3 * size_t(t[k]);
      log_vertex(t[k], q[k]);
    }
    face_cross(q[0], q[1], q[2], n_old);
    for (int k = 0; k < 3; ++k) {
      sub_face_normal(t[k], n_old);
      if (t[k] != vt) mark_vertex(t[k]);
    }
  }
  mark_moved(vs);
  assert(sums_[3 * size_t(vt)] == 0 && sums_[3 * size_t(vt) + 1] == 0 &&
         sums_[3 * size_t(vt) + 2] == 0);
  return Status::ok();
}

std::array<float, 3> RenderMesh::position_of(uint32_t v) const {
  const int32_t* g = &lod_.positions()[3 * size_t(v)];
  return {float(quantizer_.to_model(g[0], 0)), float(quantizer_.to_model(g[1], 1)),
          float(quantizer_.to_model(g[2], 2))};
}

std::array<float, 3> RenderMesh::normal_from_sum(const std::array<uint64_t, 3>& sum) {
  const double x = double(int64_t(sum[0])), y = double(int64_t(sum[1])),
               z = double(int64_t(sum[2]));
  const double len = std::sqrt(x * x + y * y + z * z);
  if (len == 0) return {0, 0, 0};
  return {float(x / len), float(y / len), float(z / len)};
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

  // Vertices: positions first, remembering which normals differ in dirty_vertices_' front.
  changed_.clear();
  size_t normal_changes = 0;
  const size_t dirty = dirty_vertices_.size();
  for (size_t i = 0; i < dirty; ++i) {
    // Dirty vertices are scattered: load the ones a few places ahead while this one is done.
    if (i + 8 < dirty && dirty_vertices_[i + 8] < nv) {
      const size_t a = 3 * size_t(dirty_vertices_[i + 8]);
      __builtin_prefetch(&sums_[a]);
      __builtin_prefetch(&lod_.positions()[a]);
      __builtin_prefetch(&positions_[a]);
      __builtin_prefetch(&normals_[a]);
    }
    const uint32_t v = dirty_vertices_[i];
    const bool moved = vflags_[v] & kMoved;
    vflags_[v] &= uint8_t(~(kDirty | kMoved));
    if (v >= nv) continue;
    // Most dirty vertices are neighbours of a split, whose positions did not change. (Every
    // vertex at or past pv was created or reset since, so is marked moved.)
    if (moved) {
      const std::array<float, 3> pos = position_of(v);
      float* pd = &positions_[3 * size_t(v)];
      if (v < pv && std::memcmp(pd, pos.data(), sizeof pos) != 0) changed_.push_back(v);
      std::memcpy(pd, pos.data(), sizeof pos);
    }
    const std::array<float, 3> nrm = normal_of(v);
    float* nd = &normals_[3 * size_t(v)];
    if (v < pv && std::memcmp(nd, nrm.data(), sizeof nrm) != 0) {
      dirty_vertices_[normal_changes++] = v;
    }
    std::memcpy(nd, nrm.data(), sizeof nrm);
  }
  make_ranges(changed_, pv, nv, bits_, out->positions);
  dirty_vertices_.resize(normal_changes);
  make_ranges(dirty_vertices_, pv, nv, bits_, out->normals);
  dirty_vertices_.clear();

  changed_.clear();
  const uint32_t* ix = lod_.indices().data();
  const size_t dirty_faces = dirty_faces_.size();
  for (size_t i = 0; i < dirty_faces; ++i) {
    if (i + 8 < dirty_faces && dirty_faces_[i + 8] < nf) {
      __builtin_prefetch(&faces_[3 * size_t(dirty_faces_[i + 8])]);
      __builtin_prefetch(&ix[3 * size_t(dirty_faces_[i + 8])]);
    }
    const uint32_t f = dirty_faces_[i];
    fflags_[f] &= uint8_t(~kDirty);
    if (f >= nf) continue;
    uint32_t* fd = &faces_[3 * size_t(f)];
    const uint32_t* fs = ix + 3 * size_t(f);
    if (f < pf) {
      const uint32_t diff = (fd[0] != fs[0]) + (fd[1] != fs[1]) + (fd[2] != fs[2]);
      if (diff) changed_.push_back(f);
      out->corners_changed += diff;
    }
    std::copy_n(fs, 3, fd);
  }
  dirty_faces_.clear();
  make_ranges(changed_, pf, nf, bits_, out->faces);
  render_vertices_ = nv;
  render_faces_ = nf;
}

void RenderMesh::begin_touch_log() {
  for (const VertexState& s : log_) vflags_[s.vertex] &= uint8_t(~kLogged);
  log_.clear();
  logging_ = true;
  log_vertices_ = vertex_count();
}

std::vector<VertexState> RenderMesh::end_touch_log() {
  for (const VertexState& s : log_) vflags_[s.vertex] &= uint8_t(~kLogged);
  logging_ = false;
  return std::move(log_);
}

}  // namespace pm
