#include "server/precompute/progress_bar.h"

#include <unistd.h>

#include <algorithm>

namespace pm {

ProgressBar::ProgressBar(std::FILE* out, bool enabled)
    : out_(out), active_(enabled && isatty(fileno(out)) == 1) {}

void ProgressBar::update(const char* stage, double fraction) {
  if (!active_) return;
  const int percent = int(std::clamp(fraction, 0.0, 1.0) * 100);
  if (percent == last_percent_ && last_stage_ == stage) return;
  last_percent_ = percent;
  last_stage_ = stage;
  constexpr int kWidth = 30;
  const int filled = percent * kWidth / 100;
  std::fprintf(out_, "\r[%.*s%.*s] %3d%% %-10s", filled, "##############################",
               kWidth - filled, "..............................", percent, stage);
  std::fflush(out_);
  drawn_ = true;
}

void ProgressBar::clear() {
  if (!drawn_) return;
  // Overwrite the bar with spaces, then go back to the start of the line.
  std::fprintf(out_, "\r%*s\r", 50, "");
  std::fflush(out_);
  drawn_ = false;
  last_percent_ = -1;
  last_stage_.clear();
}

}  // namespace pm
