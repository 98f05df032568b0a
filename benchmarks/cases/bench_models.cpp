// benchmarks/cases/bench_models.cpp — `velocity_forward`: one full-size velocity-network evaluation
// (release sizes 512 / 8 heads / 8 blocks / 1024, T = 128, 2 persons, 1 sample) through the fused
// inference path, random test weights from the test models (seed 1), the window conditioned once in setup;
// peer "torch": the same forward in torch eager (benchmarks/peers/torch_velocity.py).
#include <memory>
#include <string>

#include "benchmarks/harness.h"
#include "benchmarks/python_peer.h"
#include "engine/models/test_models.h"
#include "engine/models/velocity_transformer.h"
#include "kernels/arena.h"
#include "kernels/tensor.h"

namespace {

using namespace stacom;
using namespace stacom::bench;

constexpr int64_t kFrames = 128;

// Deterministic synthetic inputs (values in a plausible range; the timing does not depend on them).
Tensor filled(const Shape& s, float scale, uint32_t salt) {
  Tensor t(s);
  uint32_t state = 0x9E3779B9u ^ salt;
  for (int64_t i = 0; i < t.numel(); ++i) {
    state = state * 1664525u + 1013904223u;
    t.data()[i] = scale * (float(state >> 8) * (1.f / 16777216.f) * 2.f - 1.f);
  }
  return t;
}

constexpr float kFlowTime = 0.4f;

// The window and state of the case; the torch peer gets the same numbers through inputs.npz.
struct VelocityInputs {
  Tensor pose{Shape{kFrames, 4, 4}};                                // pose: (T, 4, 4)
  Tensor bps = filled({1024}, 0.5f, 5);                             // bps: (1024,)
  Tensor points = filled({kFrames, 2, 2, 3}, 1.f, 7);               // points: (T, 2, 2, 3)
  Tensor valid = filled({kFrames, 2, 2}, 0.5f, 9);                  // valid: (T, 2, 2)
  Tensor x = filled({1, kFrames, 2, models::kFeatureDim}, 1.f, 3);  // x: (1, T, 2, 235)
  VelocityInputs() {                                                // identity rotation, moving translation
    for (int64_t t = 0; t < kFrames; ++t) {
      for (int k = 0; k < 4; ++k) pose.at(t, k, k) = 1.f;
      pose.at(t, 0, 3) = 0.01f * float(t);
    }
  }
};

struct VelocityBench {
  models::VelocityTransformer net = models::make_test_velocity(models::VelocityConfig::full(), 1);
  VelocityInputs in;
  models::VelocityTransformer::Window window = net.condition(in.pose, in.bps, in.points, in.valid);
  Tensor out;
  Arena arena;
};

void write_velocity_inputs(const std::string& dir) {
  const VelocityInputs in;
  const Tensor t = Tensor::full({1}, kFlowTime);
  write_peer_inputs(dir, {{"obj_pose", &in.pose},
                          {"obj_bps", &in.bps},
                          {"contact_points", &in.points},
                          {"contact_valid", &in.valid},
                          {"x", &in.x},
                          {"t", &t}});
}

}  // namespace

STACOM_BENCH_CASE(velocity_forward) {
  Case c;
  c.name = "velocity_forward";
  c.description = "velocity network forward, full size (512/8/8/1024), T = 128, 2 persons, 1 sample";
  // The network's nominal work as the reference computes it (docs/ARCHITECTURE.md §10: 31.85 GFLOP, including the ≈24 %
  // we compute once for both persons), so gflops reads as "reference FLOP per second".
  c.flops = 31.85e9;
  c.setup = [](const Context&) {
    auto b = std::make_shared<VelocityBench>();
    return Work([b] {
      b->net.velocity(b->window, b->in.x, kFlowTime, b->out, b->arena);
      do_not_optimise(b->out.data());
    });
  };
  // torch eager on the same weights (seed 1) and inputs, no_grad (benchmarks/peers/torch_velocity.py).
  c.peers.push_back(python_peer({"torch", "peers/torch_velocity.py", {}, write_velocity_inputs}));
  return c;
}
