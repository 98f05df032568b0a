// engine/features/motion_layout.h — the layout of the release's per-person 235-d motion vector
// (docs/RELEASE_NETWORKS.md §1.2) and of the motion state, the one place these numbers are defined.
//
//   person vector (F = 235): [0:144] 24 SMPL joints × 6D (first two ROWS of R, joint 0 = global orientation),
//                            [144:154] betas, [154:157] transl (world), [157:235] 26 Halpe joints × xyz (world).
//   motion state x: (S, T, P, F) with P = 2 persons, T = 128 frames per window.
// Constants only (no includes), so that every layer can use them.
#pragma once

namespace stacom::features {

inline constexpr int kPersons = 2;                // people in a motion state (the release's only case)
inline constexpr int kPoseJoints = 24;            // SMPL joints in the 6D block
inline constexpr int kPoseDim = kPoseJoints * 6;  // 144
inline constexpr int kBetasBegin = kPoseDim;      // 144
inline constexpr int kNumBetas = 10;
inline constexpr int kTranslBegin = kBetasBegin + kNumBetas;  // 154
inline constexpr int kTranslDim = 3;
inline constexpr int kHalpeBegin = kTranslBegin + kTranslDim;  // 157
inline constexpr int kHalpeKeypoints = 26;
inline constexpr int kHalpeDim = kHalpeKeypoints * 3;        // 78
inline constexpr int kFeatureDim = kHalpeBegin + kHalpeDim;  // 235
static_assert(kFeatureDim == 235, "the release's person vector has 235 features");

inline constexpr int kBodyJointsUsed = 22;   // the release drops SMPL joints 22/23 when calling SMPL-X (§6)
inline constexpr int kWindowFrames = 128;    // the release's window (demo.main pads/trims to 128, §3)
inline constexpr int kHalpeLeftWrist = 9;    // Halpe-26 LWrist (§6)
inline constexpr int kHalpeRightWrist = 10;  // Halpe-26 RWrist

}  // namespace stacom::features
