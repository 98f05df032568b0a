// engine/sampling/velocity_vjp.h — the velocity network linearised at (x, t), for guidance whose losses are
// evaluated on the predicted clean sample x̂₁ = x + (1 − t)·f(x) (docs/ARCHITECTURE.md §6; tools/reference/release_models.py
// guidance_step with guidance_target="x1_hat"): the chain rule then needs u ↦ (∂f/∂x)ᵀ·u, a vector-Jacobian
// product through the network.
//
// The sampler's plain VelocityFn (sampler.h) stays the interface of release-mode guidance; this is its companion
// for GuidanceTarget::PredictedClean. Shapes: x, v, u and (∂f/∂x)ᵀ·u are all (S, T, 2, 235) normalised.
#pragma once
#include <functional>

#include "kernels/tape.h"
#include "kernels/tensor.h"

namespace stacom::sampling {

// v = f(x, t) and its pullback. pullback(u) returns (∂f/∂x)ᵀ·u at the linearisation point; it may be called
// several times (one call per guidance term evaluated at x̂₁).
struct VelocityLinearisation {
  Tensor v;
  std::function<Tensor(const Tensor& u)> pullback;
};
using VelocityVjpFn = std::function<VelocityLinearisation(const Tensor& x, float t)>;

// Records v = f(x, t) on a tape, x being a Var that needs a gradient, e.g.
//   [&](Tape& tape, Var x, float t) { return net.velocity_tape(tape, window, x, t); }
using TapeVelocityFn = std::function<Var(Tape& tape, Var x, float t)>;

// A VelocityVjpFn over a tape recording. The returned function owns one arena that every call reuses (reset at
// the start of each call: after the first sampling step no fresh memory is touched), so a linearisation is valid
// until the next call of the same function. Every pullback runs the backward of the one recorded forward (the
// tape's gradients zeroed between pullbacks: Tape::zero_grads), so a second seed costs a backward, not a forward too.
VelocityVjpFn tape_velocity_vjp(TapeVelocityFn record);

}  // namespace stacom::sampling
