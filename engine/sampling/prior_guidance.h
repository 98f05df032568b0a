// engine/sampling/prior_guidance.h — the paper's discriminator prior on the sampler state (η ∇ log D, docs/ARCHITECTURE.md §5;
// not in the release). PyTorch reference: tools/reference/release_models.py prior_log_d.
//
// For a normalised state x (S, T, P = 2, 235), per sample s with frame weights v_t (frame_valid, all 1 when
// empty) and F_s = max(Σ_t v_t, 1):
//   real = x·std + mean                                         (de-normalised)
//   R_{t,a} = rotation_6d_to_matrix(real 6D of SMPL joints 1..21)   (21 row-major 3×3 matrices)
//   L_s = Σ_{t,a} v_t·log D_body(R_{t,a}) / (2·F_s)                 (mean over valid frames and both persons)
//       + Σ_t v_t·log D_inter([R_{t,0}, β_{t,0}, τ_{t,0} | R_{t,1}, β_{t,1}, τ_{t,1}]) / F_s
// with β the de-normalised betas (dims 144..153) and τ the de-normalised transl (154..156). Either
// discriminator may be absent (its term is dropped). The value returned is Σ_s L_s, so sample s's gradient is
// ∂L_s/∂x_s alone (docs/ARCHITECTURE.md §3: per sample, summed over samples); guidance RAISES it (v += η·∂L/∂x).
#pragma once
#include <cstdint>
#include <vector>

#include "engine/models/discriminators.h"
#include "kernels/tensor.h"

namespace stacom::sampling {

struct PriorDiscriminators {
  const models::AMPDiscriminator* body = nullptr;
  const models::InteractionAMPDiscriminator* interaction = nullptr;
  bool any() const { return body != nullptr || interaction != nullptr; }
};

// The fused float path. x (S, T, 2, 235) normalised; mean, std (235,); frame_valid (T,) or empty.
// Returns Σ_s L_s; grad, when not null, is resized to x's shape and receives ∂(Σ_s L_s)/∂x (overwritten; dims the
// prior does not read — the root, joints 22/23, the Halpe keypoints — are 0). per_sample (S), when not null,
// receives each L_s.
float prior_log_d_grad(const PriorDiscriminators& discs, const Tensor& x, const Tensor& mean, const Tensor& std,
                       const std::vector<uint8_t>& frame_valid, Tensor* grad, std::vector<float>* per_sample = nullptr);

// The same on raw arrays in T (float or double) through the discriminators' naive references: the
// gradient checks' reference. x, grad: (samples, frames, 2, 235); grad overwritten when not null.
template <class T>
T prior_log_d_grad_ref(const PriorDiscriminators& discs, const T* x, int64_t samples, int64_t frames,
                       const Tensor& mean, const Tensor& std, const std::vector<uint8_t>& frame_valid, T* grad);

}  // namespace stacom::sampling
