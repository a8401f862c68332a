// Time-driven geomorphs: "refine to LOD j and morph over T ms". A MorphClock turns a clock
// value into the geomorph's alpha; StreamingMesh::refine_and_morph() builds the pair.
#pragma once

#include "client/lib/geomorph.h"

namespace pm {

enum class MorphRamp {
  kLinear,      // alpha = t
  kSmoothstep,  // alpha = 3t^2 - 2t^3: starts and ends at rest
};

class MorphClock {
 public:
  MorphClock() = default;  // finished at once
  MorphClock(double start_ms, double duration_ms, MorphRamp ramp = MorphRamp::kSmoothstep)
      : start_ms_(start_ms), duration_ms_(duration_ms), ramp_(ramp) {}

  // 0 up to the start, 1 from start + duration on (also when duration <= 0), the ramp between.
  float alpha(double now_ms) const {
    if (!(duration_ms_ > 0) || now_ms >= start_ms_ + duration_ms_) return 1.0f;
    if (now_ms <= start_ms_) return 0.0f;
    const double t = (now_ms - start_ms_) / duration_ms_;
    return float(ramp_ == MorphRamp::kLinear ? t : t * t * (3 - 2 * t));
  }
  bool finished(double now_ms) const { return alpha(now_ms) >= 1.0f; }
  double end_ms() const { return start_ms_ + (duration_ms_ > 0 ? duration_ms_ : 0); }

 private:
  double start_ms_ = 0;
  double duration_ms_ = 0;
  MorphRamp ramp_ = MorphRamp::kSmoothstep;
};

// A geomorph and its clock. Each frame: evaluate(now, positions, normals) writes the moving
// vertices into the renderer's copy of LOD j's buffers and returns the alpha it used; once
// finished(now), the buffers hold LOD j exactly and the morph can be dropped.
struct TimedGeomorph {
  Geomorph morph;
  MorphClock clock;

  float evaluate(double now_ms, float* positions, float* normals) const {
    const float alpha = clock.alpha(now_ms);
    morph.evaluate(alpha, positions, normals);
    return alpha;
  }
  bool finished(double now_ms) const { return clock.finished(now_ms); }
};

}  // namespace pm
