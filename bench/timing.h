// Timing for the benchmark: a pausable stopwatch (wall and CPU time) and a median over a few
// runs. CPU time is of the whole process (all threads), and is the steadier of the two on a
// shared machine: it does not count the time other processes hold the cores.
#pragma once

#include <time.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace pm {

struct Elapsed {
  double wall = 0;  // seconds
  double cpu = 0;   // seconds of process CPU time
};

// Accumulates time between start() and stop(), so snapshot copies can be left out.
class Stopwatch {
 public:
  void start() {
    wall0_ = Clock::now();
    cpu0_ = cpu_now();
  }
  void stop() {
    total_.wall += std::chrono::duration<double>(Clock::now() - wall0_).count();
    total_.cpu += cpu_now() - cpu0_;
  }
  double seconds() const { return total_.wall; }
  Elapsed elapsed() const { return total_; }

 private:
  using Clock = std::chrono::steady_clock;
  static double cpu_now() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  }
  Clock::time_point wall0_;
  double cpu0_ = 0;
  Elapsed total_;
};

struct Timing {
  double median_seconds = 0;      // wall
  double median_cpu_seconds = 0;  // CPU (its own median, not the CPU time of the wall median)
  int runs = 0;
};

// Calls run(i) (which returns the Elapsed it measured) once, then again while it is cheap: up
// to max_runs in total if the first took under 0.5 s of wall time, up to 3 if under 5 s, else
// once. Returns the medians.
template <typename Run>
Timing time_median(Run&& run, int max_runs) {
  std::vector<double> wall, cpu;
  const Elapsed first = run(0);
  wall.push_back(first.wall);
  cpu.push_back(first.cpu);
  const int runs = std::max(1, first.wall < 0.5   ? max_runs
                               : first.wall < 5.0 ? std::min(3, max_runs)
                                                  : 1);
  for (int i = 1; i < runs; ++i) {
    const Elapsed e = run(i);
    wall.push_back(e.wall);
    cpu.push_back(e.cpu);
  }
  auto median = [](std::vector<double>& v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  return {median(wall), median(cpu), int(wall.size())};
}

}  // namespace pm
