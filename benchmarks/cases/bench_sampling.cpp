// benchmarks/cases/bench_sampling.cpp — the guided flow sampler at full size (T = 128 frames, 2 persons, the
// full-size velocity network with test weights, the synthetic body's joints-only Halpe path for the contact
// guidance):
//   sampling_guidance_step_128   one step at k = 10: network velocity + masked contact gradient + smoothness;
//   sampling_guided_30_128       the complete 30-step guided run (identity stage hook).
// No torch peer yet (benchmarks/peers/torch_sampling.py is not written).
#include <memory>

#include "benchmarks/harness.h"
#include "engine/body/synthetic_body.h"
#include "engine/models/model_zoo.h"
#include "engine/sampling/sampler.h"
#include "kernels/arena.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

constexpr int64_t kFrames = 128;

struct SamplingState {
  models::VelocityTransformer net = models::make_test_velocity(models::VelocityConfig::full(), 1);
  Tensor mean = Tensor::zeros({235}), std = Tensor::full({235}, 1.f);
  Tensor pose{Shape{kFrames, 4, 4}};         // pose: (T, 4, 4)
  Tensor bps = Tensor::full({1024}, 0.3f);   // bps: (1024,)
  Tensor points{Shape{kFrames, 2, 2, 3}};    // points: (T, 2, 2, 3)
  Tensor valid = Tensor::full({kFrames, 2, 2}, 0.8f);  // valid: (T, 2, 2)
  Tensor x0 = sampling::make_noise(1, 1, kFrames);     // x0: (1, T, 2, 235)
  models::VelocityTransformer::Window window;
  Arena scratch;
  sampling::VelocityFn velocity;
  sampling::GuidanceContext ctx;
  SamplingState() {
    for (int64_t t = 0; t < kFrames; ++t) {
      for (int k = 0; k < 4; ++k) pose.at(t, k, k) = 1.f;
      pose.at(t, 0, 3) = 0.01f * float(t);
      pose.at(t, 1, 3) = 0.9f;
      for (int a = 0; a < 2; ++a)
        for (int h = 0; h < 2; ++h) points.at(t, a, h, 0) = (h ? 0.2f : -0.2f) + 0.01f * float(t);
    }
    window = net.condition(pose, bps, points, valid);
    velocity = [this](const Tensor& x, float t, Tensor& v) { net.velocity(window, x, t, v, scratch); };
    ctx = {&body::default_body_model(), &body::default_halpe_plan(), &mean, &std, &points, &valid, {}};
  }
};

}  // namespace

STACOM_BENCH_CASE(sampling_guidance_step_128) {
  Case c;
  c.name = "sampling_guidance_step_128";
  c.description = "one guided step (k = 10): full-size velocity net + contact (joints-only body) + smoothness, T 128";
  c.setup = [](const Context&) {
    auto st = std::make_shared<SamplingState>();
    return Work([st] {
      const Tensor v = sampling::guided_velocity(st->velocity, st->x0, 10, st->ctx, sampling::SamplerOptions());
      do_not_optimise(v.data());
    });
  };
  return c;
}

STACOM_BENCH_CASE(sampling_guided_30_128) {
  Case c;
  c.name = "sampling_guided_30_128";
  c.description = "the full 30-step guided run (full-size net, contact + smoothness guidance), T 128, 2 persons";
  c.setup = [](const Context&) {
    auto st = std::make_shared<SamplingState>();
    return Work([st] {
      const sampling::SampleResult r = sampling::guided_sample(st->velocity, st->x0, st->ctx, sampling::SamplerOptions());
      do_not_optimise(r.out.data());
    });
  };
  return c;
}
