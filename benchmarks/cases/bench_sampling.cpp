// benchmarks/cases/bench_sampling.cpp — the guided flow sampler at full size (T = 128 frames, 2 persons, the
// full-size velocity network with test weights, the synthetic body's joints-only Halpe path for the contact
// guidance):
//   sampling_guidance_step_128   one step at k = 10: network velocity + masked contact gradient + smoothness;
//   sampling_guided_30_128       the complete 30-step guided run (identity stage hook);
//   sampling_guidance_step_x1hat_128  one step at k = 10 with the losses on x̂₁ = x + (1 − t)·f(x), the gradients
//                                pulled back through the network on the tape (GuidanceTarget::PredictedClean).
// Peers (benchmarks/peers/torch_sampling.py, torch eager on the same inputs, weights and body, written to a
// temporary folder): "torch" runs the same algorithm (joints-only skinning of the vertices the Halpe regressor
// needs), "torch_full_mesh" the release's (every vertex skinned at every step).
#include <memory>
#include <string>

#include "benchmarks/harness.h"
#include "benchmarks/python_peer.h"
#include "engine/body/synthetic_body.h"
#include "engine/models/test_models.h"
#include "engine/sampling/sampler.h"
#include "kernels/arena.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

constexpr int64_t kFrames = 128;
constexpr int kGuidanceStep = 10;  // the step of sampling_guidance_step_128 (smoothness weight 400·10/30 > 0)

// The window, statistics and initial noise both sides use.
struct SamplingInputs {
  Tensor mean = Tensor::zeros({235}), std = Tensor::full({235}, 1.f);  // (235,) global_mean / global_std
  Tensor pose{Shape{kFrames, 4, 4}};                   // pose: (T, 4, 4) identity rotation, moving translation
  Tensor bps = Tensor::full({1024}, 0.3f);             // bps: (1024,)
  Tensor points{Shape{kFrames, 2, 2, 3}};              // points: (T, 2, 2, 3) contact targets, world
  Tensor valid = Tensor::full({kFrames, 2, 2}, 0.8f);  // valid: (T, 2, 2)
  Tensor x0 = sampling::make_noise(1, 1, kFrames);     // x0: (1, T, 2, 235) normalised
  SamplingInputs() {
    for (int64_t t = 0; t < kFrames; ++t) {
      for (int k = 0; k < 4; ++k) pose.at(t, k, k) = 1.f;
      pose.at(t, 0, 3) = 0.01f * float(t);
      pose.at(t, 1, 3) = 0.9f;
      for (int a = 0; a < 2; ++a)
        for (int h = 0; h < 2; ++h) points.at(t, a, h, 0) = (h ? 0.2f : -0.2f) + 0.01f * float(t);
    }
  }
};

struct SamplingState {
  models::VelocityTransformer net = models::make_test_velocity(models::VelocityConfig::full(), 1);
  SamplingInputs in;
  models::VelocityTransformer::Window window;
  Arena scratch;
  sampling::VelocityFn velocity;
  sampling::GuidanceContext ctx;
  SamplingState() {
    window = net.condition(in.pose, in.bps, in.points, in.valid);
    velocity = [this](const Tensor& x, float t, Tensor& v) { net.velocity(window, x, t, v, scratch); };
    ctx = {&body::default_body_model(), &body::default_halpe_plan(), &in.mean, &in.std, &in.points, &in.valid, {}};
  }
};

// inputs.npz (the SamplingInputs, k, K) and the synthetic body as an SMPL-X .npz with its dense Halpe regressor.
void write_sampling_inputs(const std::string& dir) {
  const SamplingInputs in;
  const Tensor k = Tensor::full({1}, float(kGuidanceStep));
  const Tensor steps = Tensor::full({1}, float(sampling::SamplerOptions().steps));
  write_peer_inputs(dir, {{"global_mean", &in.mean},
                          {"global_std", &in.std},
                          {"obj_pose", &in.pose},
                          {"obj_bps", &in.bps},
                          {"contact_points", &in.points},
                          {"contact_valid", &in.valid},
                          {"x0", &in.x0},
                          {"k", &k},
                          {"steps", &steps}});
  body::write_synthetic_body(dir + "/synthetic_smplx.npz", dir + "/synthetic_halpe.npy");
}

// The two torch peers of one sampling case ("step" or "run").
std::vector<Peer> torch_sampling_peers(const std::string& mode) {
  return {
      python_peer({"torch", "peers/torch_sampling.py", {"--mode", mode, "--body", "joints"}, write_sampling_inputs}),
      python_peer(
          {"torch_full_mesh", "peers/torch_sampling.py", {"--mode", mode, "--body", "mesh"}, write_sampling_inputs})};
}

}  // namespace

STACOM_BENCH_CASE(sampling_guidance_step_128) {
  Case c;
  c.name = "sampling_guidance_step_128";
  c.description = "one guided step (k = 10): full-size velocity net + contact (joints-only body) + smoothness, T 128";
  c.setup = [](const Context&) {
    auto st = std::make_shared<SamplingState>();
    return Work([st] {
      const Tensor v =
          sampling::guided_velocity(st->velocity, st->in.x0, kGuidanceStep, st->ctx, sampling::SamplerOptions());
      do_not_optimise(v.data());
    });
  };
  c.peers = torch_sampling_peers("step");
  return c;
}

STACOM_BENCH_CASE(sampling_guided_30_128) {
  Case c;
  c.name = "sampling_guided_30_128";
  c.description = "the full 30-step guided run (full-size net, contact + smoothness guidance), T 128, 2 persons";
  c.setup = [](const Context&) {
    auto st = std::make_shared<SamplingState>();
    return Work([st] {
      const sampling::SampleResult r =
          sampling::guided_sample(st->velocity, st->in.x0, st->ctx, sampling::SamplerOptions());
      do_not_optimise(r.out.data());
    });
  };
  c.peers = torch_sampling_peers("run");
  c.max_reps = 3;  // ~5-60 s a repetition (ours, torch, torch_full_mesh): 3 keeps a full run in minutes
  return c;
}

STACOM_BENCH_CASE(sampling_guidance_step_x1hat_128) {
  Case c;
  c.name = "sampling_guidance_step_x1hat_128";
  c.description =
      "one x1_hat-guided step (k = 10): full-size net on the tape, contact + smoothness at x + (1 - t) f(x), each "
      "gradient pulled back through the net, T 128 (no torch peer yet)";
  c.setup = [](const Context&) {
    auto st = std::make_shared<SamplingState>();
    // A raw pointer: the state owns the function, a shared_ptr here would keep the state alive forever.
    SamplingState* raw = st.get();
    st->ctx.velocity_vjp = sampling::tape_velocity_vjp(
        [raw](Tape& tape, Var x, float t) { return raw->net.velocity_tape(tape, raw->window, x, t); });
    sampling::SamplerOptions options;
    options.guidance_target = sampling::GuidanceTarget::PredictedClean;
    return Work([st, options] {
      const Tensor v = sampling::guided_velocity(st->velocity, st->in.x0, kGuidanceStep, st->ctx, options);
      do_not_optimise(v.data());
    });
  };
  return c;
}
