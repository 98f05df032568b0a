// engine/pipeline/windows.h — a trajectory longer than one window, generated whole: overlapping 128-frame windows,
// each after the first sampled with its overlap held to the previous window's result (sampler.h HeldFrames), and
// the windows' frames joined into one motion (docs/ARCHITECTURE.md §5).
#pragma once

#include <cstdint>
#include <vector>

#include "engine/pipeline/stages.h"

namespace stacom::pipeline {

// Where the windows of a trajectory of `frames` > 128 frames start, for an overlap of at least `overlap` frames:
// n = ceil((frames − overlap) / (128 − overlap)) windows, the first at 0, the last ending at the last frame, the
// starts spread evenly between (floored), so every two neighbours share `overlap` frames or more.
struct WindowPlan {
  std::vector<int64_t> starts;
  int64_t length = 0;   // 128
  int64_t overlap = 0;  // asked for
  // The first frames of each shared stretch, held to the joined motion while the window is sampled (its context):
  // all but the last overlap − held, which are cross-faded from the previous window to this one.
  int64_t held = 0;
};
WindowPlan plan_windows(int64_t frames, int64_t overlap);

// The cross-fade's weights of the new window over `blend` frames: 0.5·(1 − cos(π·i/(blend + 1))), i = 1..blend,
// rising strictly inside (0, 1).
std::vector<float> blend_weights(int64_t blend);

// The whole generation of a long trajectory (Engine::generate when it has more than 128 frames): the request
// resolved, progress and log as Engine::generate reports them. Fills g (motion, meta, rotations, real_frames).
void generate_windows(const Models& models, const ObjectInput& object, const GenerateOptions& options,
                      const Request& request, const ProgressFn& progress, const LogFn& log, Generation& g);

}  // namespace stacom::pipeline
