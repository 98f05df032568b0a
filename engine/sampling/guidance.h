// engine/sampling/guidance.h — the release's guidance losses and their gradients w.r.t. the current normalised
// state x_k (docs/RELEASE_NETWORKS.md §1.5; PyTorch reference tools/reference/release_models.py contact_loss,
// smooth_loss, contact_gradient_mask).
//
// Both losses are per sample and summed over samples, so sample i's gradient is its own (docs/ARCHITECTURE.md §3: guidance
// normalised per sample, not over the batch as the release does; with one sample the two agree).
//
// Shapes: x, grad (S, T, P, F) with P = 2, F = 235; contact points (T, P, 2, 3); validity (T, P, 2) soft weights.
#pragma once
#include <cstdint>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/features/features.h"
#include "kernels/tensor.h"

namespace stacom::sampling {

// ---------------------------------------------------------------------------------------------------------
// Smoothness (`_compute_temporal_smooth_loss_for_sampling`): per sample
//   L = Σ_{t,a} mask_t (‖x_{t+1,a}[P] − x_{t,a}[P]‖² + ‖x_{t+1,a}[Q] − x_{t,a}[Q]‖²) / Σ mask,
// P = dims 0:144, Q = dims 154:235, mask_t = valid_t ∧ valid_{t+1} (frame_valid empty = all frames).
// Returns Σ_samples L and ADDS dL/dx into grad (may be null). Naive reference, templated for double checks.
template <class T>
T smooth_loss_grad(const T* x, int64_t samples, int64_t frames, const std::vector<uint8_t>& frame_valid, T* grad);

// ---------------------------------------------------------------------------------------------------------
// The wrist part of the contact loss for given Halpe keypoints kp (S, T, P, 26, 3) (per sample s):
//   n_{t,a} = Σ_h w_h ‖kp[halpe(h)] − c_h‖² / max(Σ_h w_h, 1e-6),  active = Σ_h w_h > 0,
//   L_s = Σ n·active / max(#active, 1).
// Returns Σ_s L_s and ADDS dL/dkp into dkp (may be null). Hand slot h maps to a Halpe index through
// features::halpe_keypoint_for_slot (the one place of the mapping).
template <class T>
T wrist_contact_loss_grad(const T* kp, int64_t samples, int64_t frames, const T* contact_points, const T* contact_valid,
                          features::HandOrder order, T* dkp);

// ---------------------------------------------------------------------------------------------------------
// The full contact loss at normalised x: pose = de-normalised 6D → matrix → axis-angle → batch_rodrigues (the
// release's chain, §1.5), betas = the raw NORMALISED values (§7.11), transl de-normalised, Halpe keypoints from
// the body model's joints-only sparse path (same gradient as regressing all skinned vertices). SMPL joints
// 22/23 are dropped (§6). Returns Σ_s L_s; grad (S, T, P, F) receives dL/dx (overwritten, UNMASKED), or stays
// untouched and the return is 0 when no validity is > 0 (the release's "loss is None").
struct ContactTarget {
  const Tensor* points = nullptr;  // (T, P, 2, 3) world
  const Tensor* valid = nullptr;   // (T, P, 2) soft weights
  features::HandOrder hand_order = features::HandOrder::Storage;
};
bool any_contact(const ContactTarget& target);
float contact_loss_grad(const body::BodyModel& model, const body::KeypointPlan& halpe, const Tensor& x,
                        const Tensor& mean, const Tensor& std, const ContactTarget& target, Tensor& grad);

// grad (…, F) ⊙ features::contact_gradient_mask(), in place.
void apply_contact_mask(Tensor& grad);

}  // namespace stacom::sampling
