// A one-line progress bar for a terminal: "[#######.............]  35% build".
#pragma once

#include <cstdio>
#include <string>

namespace pm {

class ProgressBar {
 public:
  // Draws on `out` only if it is a terminal (isatty) and `enabled`; otherwise every call is a
  // no-op, so logs and pipes never see carriage returns.
  ProgressBar(std::FILE* out, bool enabled);
  ~ProgressBar() { clear(); }
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // Redraws when the stage or the whole percentage changes (cheap to call often).
  void update(const char* stage, double fraction);
  // Erases the bar (before printing anything else on the terminal).
  void clear();

 private:
  std::FILE* out_;
  bool active_;
  bool drawn_ = false;
  int last_percent_ = -1;
  std::string last_stage_;
};

}  // namespace pm
