// The PM builder's main loop: pop the cheapest edge, check it, collapse it; in independent
// rounds (Pajarola & Rossignac) when the options ask for them, and in sweeps that re-cost every
// edge left until one collapses nothing.
#include <algorithm>
#include <cmath>

#include "common/pm_builder_internal.h"

namespace pm::pm_builder {

namespace {

// Faces around a vertex beyond which its edges are not collapsed (see run()).
constexpr size_t kMaxValence = 1024;

}  // namespace

// All live edges at once: cheaper than inserting them one by one.
void Builder::recost_all() {
  std::vector<uint32_t> ids;
  std::vector<float> costs;
  reserve_huge(ids, 3 * size_t(live_faces_) / 2 + 16);
  reserve_huge(costs, ids.capacity());
  for (uint32_t c = 0; c < 3 * nf_; ++c) {
    if (corners_[c] == kInvalidIndex || canonical(c) != c) continue;
    forced_[c] = kFree;
    ids.push_back(c);
    costs.push_back(float(best_candidate(c).cost));
  }
  heap_.build(ids, costs);
}

// Ends a round of independent collapses: its locks lapse and the edges it put aside come back.
void Builder::end_round() {
  ++round_;
  round_collapses_ = 0;
  deferred_cost_ = INFINITY;
  // In batches, each in three passes (as in recost_around): fetch the edges' corners, then
  // their ends' quadrics, star sums and positions, then cost them all, then insert them.
  constexpr size_t kBatch = 32;
  for (size_t i0 = 0; i0 < deferred_.size(); i0 += kBatch) {
    const size_t i1 = std::min(deferred_.size(), i0 + kBatch);
    for (size_t i = i0; i < i1; ++i) {
      __builtin_prefetch(&corners_[deferred_[i]]);
      __builtin_prefetch(&opposite_[deferred_[i]]);
    }
    ring_edges_.clear();
    for (size_t i = i0; i < i1; ++i) {
      const uint32_t c = deferred_[i];
      if (corners_[c] == kInvalidIndex) continue;  // its face was collapsed since
      const uint32_t k = canonical(c);
      if (heap_.contains(k)) continue;  // re-costed since it was put aside
      ring_edges_.push_back(k);
      for (uint32_t v : {corners_[next_corner(k)], corners_[prev_corner(k)]}) {
        prefetch_vertex(v);
        if (!star_.empty()) {
          const char* t = reinterpret_cast<const char*>(&star_[v]);
          __builtin_prefetch(t);
          __builtin_prefetch(t + 64);
        }
      }
    }
    const size_t n = ring_edges_.size();
    ring_costs_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      forced_[ring_edges_[i]] = kFree;
      ring_costs_[i] = float(best_candidate(ring_edges_[i]).cost);
    }
    for (size_t i = 0; i < n; ++i) {
      // An edge listed twice goes in once (the heap's order does not depend on when).
      if (!heap_.contains(ring_edges_[i])) heap_.update(ring_edges_[i], ring_costs_[i]);
    }
  }
  deferred_.clear();
}

void Builder::run(BuildStats* stats) {
  const double total = double(nf_);
  double next_report = 0.01;
  const bool rounds = opt_.independent_rounds;
  if (rounds) {
    reserve_huge(locked_, nv_);
    locked_.assign(nv_, 0);
    reserve_huge(vs_round_, nv_);
    vs_round_.assign(nv_, 0);
  }
  for (;;) {
    uint32_t sweep_collapses = 0;
    while (live_faces_ > opt_.base_faces) {
      if (heap_.empty()) {
        if (deferred_.empty()) break;
        end_round();
        continue;
      }
      const uint32_t c = heap_.top();
      // The next top is most likely one of this one's children (positions 1 .. 8 of the 8-ary
      // heap): start fetching their faces.
      for (uint32_t pos = 1; pos < 9 && pos < heap_.size(); ++pos) {
        const uint32_t next = heap_.id_at(pos);
        __builtin_prefetch(&corners_[next]);
        __builtin_prefetch(&opposite_[next]);
      }
      const uint32_t a = corners_[next_corner(c)], b = corners_[prev_corner(c)];
      // In a round, an edge next to a collapse of the same round waits for the next round.
      if (rounds && (locked_[a] == round_ || locked_[b] == round_)) {
        // Only a cost that predates the round's own collapses may end it. The edges at a vs of
        // this round were re-costed after its collapse, and with a heavy memoryless term they
        // often come out cheap: counted here, they ended the rounds of a regular mesh after a
        // few hundred collapses (knot-1m: 409 rounds instead of 95, vs 9.2 bits a split
        // instead of 4.6). They are the next round's first candidates either way.
        if (vs_round_[a] != round_ && vs_round_[b] != round_) {
          deferred_cost_ = std::min(deferred_cost_, heap_.top_cost());
        }
        heap_.remove(c);
        deferred_.push_back(c);
        continue;
      }
      if (rounds && !deferred_.empty() && heap_.top_cost() > opt_.round_cost_ratio * deferred_cost_) {
        end_round();
        continue;
      }
      // The plan is recomputed rather than stored: it is deterministic and cheap, and storing
      // it per corner would cost 16 bytes a corner of memory traffic. The two fans are walked
      // side by side, as the edge is seldom in the cache.
      const uint32_t ends[2] = {a, b};
      gather_fans(ends, 2, ring_fans_, kMaxValence);
      // An end of very high valence waits until the collapses around it bring it down (or for
      // the next sweep): else each pop of one of its edges, legal or not, walks its whole fan,
      // and a fan of 20000 faces took minutes.
      if (ring_fans_[0].size() > kMaxValence || ring_fans_[1].size() > kMaxValence) {
        heap_.remove(c);
        if (stats) {
          ++stats->rejected_link;
          ++stats->rejected_valence;
        }
        continue;
      }
      // What the legality checks, the collapse and the re-costing will read of the ring,
      // fetched while the plan is computed: positions, quadrics and star sums, and the heap
      // slots and plan pins of the fan faces' corners (a line per face), since the edges at
      // vs after the collapse are edges of these faces. Also the ring's link stamps and the
      // wings' first corners, where is_legal starts its walks round them.
      const uint32_t o = opposite_[c];
      const uint32_t wings[2] = {corners_[c], o != kInvalidIndex ? corners_[o] : corners_[c]};
      for (uint32_t w : wings) __builtin_prefetch(&vertex_corner_[w]);
      for (int e = 0; e < 2; ++e) {
        for (uint32_t k : ring_fans_[e]) {
          heap_.prefetch_position(k - k % 3);
          __builtin_prefetch(&forced_[k]);
          const uint32_t y = corners_[next_corner(k)];
          __builtin_prefetch(&stamp_[y]);
          prefetch_vertex(y);
          if (!star_.empty()) {
            const char* t = reinterpret_cast<const char*>(&star_[y]);
            __builtin_prefetch(t);
            __builtin_prefetch(t + 64);
          }
        }
      }
      // The children's faces have arrived during the fan walks: fetch what their pop reads
      // next, their ends' locks and first corners (where their fan walks start).
      for (uint32_t pos = 1; pos < 9 && pos < heap_.size(); ++pos) {
        const uint32_t next = heap_.id_at(pos);
        for (uint32_t v : {corners_[next_corner(next)], corners_[prev_corner(next)]}) {
          if (rounds) __builtin_prefetch(&locked_[v]);
          __builtin_prefetch(&vertex_corner_[v]);
        }
      }
      // The wings' first faces (their corners have arrived).
      for (uint32_t w : wings) {
        const uint32_t k = vertex_corner_[w];
        __builtin_prefetch(&opposite_[k - k % 3]);
      }
      const Candidate plan = best_candidate(c, true);
      std::swap(fan_a_, ring_fans_[plan.keep_a ? 0 : 1]);
      std::swap(fan_b_, ring_fans_[plan.keep_a ? 1 : 0]);
      if (is_legal(c, plan.keep_a, plan.target, stats, true)) {
        const uint32_t vs = plan.keep_a ? a : b;
        collapse(c, plan.keep_a, plan.target, plan.cost <= plan.rounding ? 0 : plan.cost);
        ++sweep_collapses;
        if (rounds) {
          // collapse() left the fan of vs in fan_a_: lock vs and its ring for this round.
          locked_[vs] = round_;
          vs_round_[vs] = round_;
          for (uint32_t k : fan_a_) {
            locked_[corners_[next_corner(k)]] = round_;
            locked_[corners_[prev_corner(k)]] = round_;
          }
          const double live = double(nv_ - collapses_.size());
          if (++round_collapses_ >= std::max(1.0, opt_.round_fraction * live)) end_round();
        }
        if (opt_.progress && 1.0 - live_faces_ / total >= next_report) {
          opt_.progress(1.0 - live_faces_ / total);
          next_report += 0.01;
        }
        continue;
      }
      // Illegal as planned: in full mode retry at an endpoint, which the next pop collapses if
      // it is still the cheapest; otherwise drop the edge until a change next to it re-costs it.
      heap_.remove(c);
      if (opt_.mode == CollapseMode::kFull && forced_[c] == kFree) {
        double best = -1;
        uint8_t best_pin = kFree;
        for (uint8_t pin : {kKeepA, kKeepB}) {
          forced_[c] = pin;
          const Candidate alt = best_candidate(c);
          if (alt.target == plan.target) continue;
          if ((best < 0 || alt.cost < best) && is_legal(c, alt.keep_a, alt.target, nullptr)) {
            best = alt.cost;
            best_pin = pin;
          }
        }
        forced_[c] = best_pin;
        if (best >= 0) heap_.update(c, float(best));
      }
    }
    if (stats) stats->collapses += sweep_collapses;
    if (rounds) end_round();
    if (sweep_collapses == 0 || live_faces_ <= opt_.base_faces) break;
    recost_all();
    if (heap_.empty()) break;
  }
  if (opt_.progress) opt_.progress(1.0);
}

void Builder::gather_fans(const uint32_t* vertices, uint32_t n,
                          std::vector<std::vector<uint32_t>>& fans, size_t limit) {
  if (fans.size() < n) fans.resize(n);
  walks_.clear();
  for (uint32_t i = 0; i < n; ++i) {
    fans[i].clear();
    const uint32_t c0 = vertex_corner_[vertices[i]];
    walks_.push_back({i, c0, c0, false});
  }
  // Each walk goes as fan_of does: forward (turn_next) until back at its first corner or at a
  // border, then backward (turn_prev) from its first corner to the other border.
  while (!walks_.empty()) {
    for (size_t j = 0; j < walks_.size();) {
      Walk& w = walks_[j];
      fans[w.fan].push_back(w.at);
      __builtin_prefetch(&corners_[w.at]);
      uint32_t next;
      if (w.backward) {
        next = turn_prev(opposite_.data(), w.at);
      } else {
        next = turn_next(opposite_.data(), w.at);
        if (next == w.first) {
          next = kInvalidIndex;
        } else if (next == kInvalidIndex) {
          w.backward = true;
          next = turn_prev(opposite_.data(), w.first);
        }
      }
      if (next == kInvalidIndex || fans[w.fan].size() > limit) {
        w = walks_.back();
        walks_.pop_back();
        continue;
      }
      w.at = next;
      ++j;
    }
  }
}

}  // namespace pm::pm_builder
