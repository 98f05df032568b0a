// engine/models/velocity_profile.h — where the time of one fused velocity forward goes
// (VelocityTransformer::run, velocity_fused_forward.cpp): compile with -DSTACOM_PROFILE_VELOCITY and every
// call prints the wall time of each named stage (summed over the blocks) to stderr. Off by default: then
// mark() is an empty inline function and the profile costs nothing.
#pragma once

#ifdef STACOM_PROFILE_VELOCITY
#include <chrono>
#include <cstdio>
#include <ctime>
#endif

namespace stacom::models {

#ifdef STACOM_PROFILE_VELOCITY
class StageProfile {
 public:
  StageProfile() : last_wall_(wall_now()), last_cpu_(cpu_now()) {}
  StageProfile(const StageProfile&) = delete;
  StageProfile& operator=(const StageProfile&) = delete;
  // Charges the time since the previous mark to `stage` (a string literal).
  void mark(const char* stage) {
    const double wall = wall_now(), cpu = cpu_now();
    int i = 0;
    while (i < count_ && names_[i] != stage) ++i;
    if (i == kMaxStages) return;
    if (i == count_) names_[count_++] = stage;
    wall_[i] += wall - last_wall_;
    cpu_[i] += cpu - last_cpu_;
    last_wall_ = wall;
    last_cpu_ = cpu;
  }
  // Wall time, and the CPU time of the calling thread (less disturbed by other processes on a
  // shared machine; equal to the work done when the stage runs on one thread).
  ~StageProfile() {
    double wall = 0, cpu = 0;
    for (int i = 0; i < count_; ++i) wall += wall_[i], cpu += cpu_[i];
    std::fprintf(stderr, "velocity run: wall %.2f ms, calling thread's cpu %.2f ms\n", wall * 1e3, cpu * 1e3);
    for (int i = 0; i < count_; ++i)
      std::fprintf(stderr, "  %-12s wall %8.2f ms  cpu %8.2f ms %5.1f %%\n", names_[i], wall_[i] * 1e3, cpu_[i] * 1e3,
                   100 * cpu_[i] / cpu);
  }

 private:
  static constexpr int kMaxStages = 32;
  static double wall_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
  static double cpu_now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  }
  double last_wall_, last_cpu_;
  const char* names_[kMaxStages] = {};
  double wall_[kMaxStages] = {}, cpu_[kMaxStages] = {};
  int count_ = 0;
};
#else
struct StageProfile {
  void mark(const char*) {}
};
#endif

}  // namespace stacom::models
