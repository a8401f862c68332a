// Time-driven geomorphs: "refine to LOD j and morph over T ms", and the way back, "morph down
// to LOD i over T ms, then coarsen". A MorphClock turns a clock value into the geomorph's
// alpha; StreamingMesh::refine_and_morph() / coarsen_and_morph() build the pair.
#pragma once

#include <cstddef>

#include "client/lib/geomorph.h"

namespace pm {

enum class MorphRamp {
  kLinear,      // alpha = t
  kSmoothstep,  // alpha = 3t^2 - 2t^3: starts and ends at rest
};

class MorphClock {
 public:
  MorphClock() = default;  // finished at once
  // `backwards`: alpha runs from 1 down to 0 (a morph toward the coarser LOD).
  MorphClock(double start_ms, double duration_ms, MorphRamp ramp = MorphRamp::kSmoothstep,
             bool backwards = false)
      : start_ms_(start_ms), duration_ms_(duration_ms), ramp_(ramp), backwards_(backwards) {}

  // Forwards: 0 up to the start, 1 from start + duration on (also when duration <= 0), the
  // ramp between. Backwards: 1 minus that.
  float alpha(double now_ms) const {
    const float a = progress(now_ms);
    return backwards_ ? 1.0f - a : a;
  }
  bool finished(double now_ms) const { return progress(now_ms) >= 1.0f; }
  bool backwards() const { return backwards_; }
  double end_ms() const { return start_ms_ + (duration_ms_ > 0 ? duration_ms_ : 0); }

 private:
  float progress(double now_ms) const {
    if (!(duration_ms_ > 0) || now_ms >= start_ms_ + duration_ms_) return 1.0f;
    if (now_ms <= start_ms_) return 0.0f;
    const double t = (now_ms - start_ms_) / duration_ms_;
    return float(ramp_ == MorphRamp::kLinear ? t : t * t * (3 - 2 * t));
  }

  double start_ms_ = 0;
  double duration_ms_ = 0;
  MorphRamp ramp_ = MorphRamp::kSmoothstep;
  bool backwards_ = false;
};

// A geomorph and its clock. Each frame: evaluate(now, positions, normals) writes the moving
// vertices into the renderer's copy of LOD j's buffers and returns the alpha it used. Once
// finished(now): refining, the buffers hold LOD j exactly and the morph can be dropped;
// coarsening, they look exactly like LOD i, and the mesh goes there with
// StreamingMesh::go_to_lod(final_lod).
struct TimedGeomorph {
  Geomorph morph;
  MorphClock clock;
  size_t final_lod = 0;  // the LOD the mesh is to be at once finished (j, or i coarsening)

  float evaluate(double now_ms, float* positions, float* normals) const {
    const float alpha = clock.alpha(now_ms);
    morph.evaluate(alpha, positions, normals);
    return alpha;
  }
  bool finished(double now_ms) const { return clock.finished(now_ms); }
};

}  // namespace pm
