// engine/features/affordance_heuristic.h — the per-point affordance used when neither an affordance file nor an
// affordance network gives one: a documented geometric heuristic, never a silent uniform score.
#pragma once

#include "kernels/tensor.h"

namespace stacom::features {

// The affordance heuristic: a score in [0.05, 1] per surface point, high where two people grip a carried
// object — on side faces (normal horizontal) near the top — and low on the bottom and the top faces:
//   up  = the world up (0, 1, 0) seen in the object frame at the first valid pose (R₀ᵀ·ŷ; ŷ when none),
//   h   = (p·up − min) / (max − min) over the samples (0 when they are all at one height),
//   side = 1 − |n·up|,
//   score = 0.05 + 0.95 · side · smoothstep(0.4, 1.0, h).
// points, normals: (N, 3) object frame; obj_pose (T, 4, 4) with zero matrices for padding → (N,).
Tensor heuristic_affordance(const Tensor& points, const Tensor& normals, const Tensor& obj_pose);

}  // namespace stacom::features
