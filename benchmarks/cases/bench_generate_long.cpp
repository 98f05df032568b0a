// benchmarks/cases/bench_generate_long.cpp — a whole generation (Engine::generate, the embedded default models, the
// synthetic body, 30 Euler steps) of a box carried along a trajectory of T frames, generated as overlapping
// 128-frame windows (engine/pipeline/windows.h, overlap 32):
//   generate_long_128, generate_long_512, generate_long_2048.
// The time should grow linearly in T (the number of windows: 1, 5, 21) and the peak resident set stay flat (one
// window's working set; the output arrays grow by 0.1 MB per 100 frames). No peer: the release trims to 128 frames.
#include <memory>
#include <string>

#include "benchmarks/harness.h"
#include "engine/pipeline/default_scene.h"
#include "engine/stacom.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

bench::Case long_case(int64_t frames) {
  bench::Case c;
  c.name = "generate_long_" + std::to_string(frames);
  c.description = "Engine::generate, default models, 30 steps, a " + std::to_string(frames) +
                  "-frame carry (overlapping 128-frame windows)";
  c.max_reps = frames >= 2048 ? 3 : 5;
  c.setup = [frames](const Context&) {
    struct State {
      Engine engine = Engine::load({});
      ObjectInput object = default_object();
    };
    auto s = std::make_shared<State>();
    s->object.poses = pipeline::lift_and_carry_trajectory({}, frames);
    s->object.frame_valid.assign(size_t(frames), 1);
    return Work([s] {
      const Generation g = s->engine.generate(s->object, GenerateOptions{});
      do_not_optimise(g.motion.joints.data());
    });
  };
  return c;
}

}  // namespace

STACOM_BENCH_CASES(generate_long) { return {long_case(128), long_case(512), long_case(2048)}; }
