// engine/features/features.h — the release's per-person 235-d motion vector (docs/RELEASE_NETWORKS.md §1.2), its
// normalisation, decoding back to SMPL-X parameters, the object-side inputs of the motion and contact models
// (§1.3, §3), window padding/trimming with a validity mask, and the ONE place where contact hand slots are
// mapped to Halpe keypoints (docs/ARCHITECTURE.md §3).
//
// Layouts (F = 235, P = 2 persons, T frames, N surface samples):
//   person vector (F): engine/features/motion_layout.h (its constants are exported from here too).
//   contact points (T, P, 2, 3), validity (T, P, 2), normals (T, P, 2, 3); hands stored [left, right].
#pragma once
#include <cstdint>
#include <vector>

#include "engine/features/motion_layout.h"
#include "kernels/tensor.h"

namespace stacom::features {

// ---------------------------------------------------------------------------------------------------------
// Normalisation: xn = (x − mean) / std, elementwise over the last dimension (F). x: (…, F) contiguous.
void normalise(Tensor& x, const Tensor& mean, const Tensor& std);
void denormalise(Tensor& x, const Tensor& mean, const Tensor& std);

// ---------------------------------------------------------------------------------------------------------
// SMPL-X parameters of one person over frames, as the release's forward builds them (§1.5 end).
struct PersonParams {
  Tensor pose_axis_angle;  // (T, 24, 3) 6D → matrix → axis-angle (old pytorch3d rules, §5)
  Tensor rotations;        // (T, 24, 9) row-major rotation matrices from the 6D
  Tensor betas;            // (T, 10)
  Tensor transl;           // (T, 3)
  Tensor halpe;            // (T, 26, 3) the cached Halpe joints of the vector
};
// x: (T, F) DE-normalised vectors of one person → parameters.
PersonParams decode_person(const Tensor& x);
// The inverse (up to the 6D's Gram–Schmidt): rotations (T, 24, 9), betas (T, 10) or empty (zeros), transl (T, 3),
// halpe (T, 26, 3) or empty (zeros) → (T, F) de-normalised vectors.
Tensor encode_person(const Tensor& rotations, const Tensor& betas, const Tensor& transl, const Tensor& halpe);

// ---------------------------------------------------------------------------------------------------------
// Object features (§1.3, §5).
// obj_pose (T, 4, 4) → pose12 (T, 12) = [R row-major (9), translation (3)].
Tensor object_pose12(const Tensor& obj_pose);
// bps (D,) → (T, D): the shape-only BPS repeated for every frame.
Tensor tile_bps(const Tensor& bps, int64_t frames);
// The contact regressor's per-frame object points (§3 build_contact_condition): surface points (N, 3) and
// normals (N, 3) in the object frame, affordance scores (N,), obj_pose (T, 4, 4) → (T, N, 7) =
// [world xyz (M·[p;1]), object-frame normal (never rotated, as the release), score].
Tensor contact_object_points(const Tensor& obj_pose, const Tensor& surface_points, const Tensor& surface_normals,
                             const Tensor& affordance);

// The motion model's contact inputs: points (T, P, 2, 3), validity (T, P, 2) and normals (T, P, 2, 3), zeros as
// the release's demo passes. Frames whose window validity is 0 get validity 0 (no guidance pull there).
struct ContactInputs {
  Tensor points;   // (T, P, 2, 3) world
  Tensor valid;    // (T, P, 2) probabilities (soft, as the release) or thresholded
  Tensor normals;  // (T, P, 2, 3) zeros
};
// points (T, P, 2, 3), valid (T, P, 2); frame_valid (T,) may be empty (all valid); threshold < 0 keeps the
// probabilities (release), otherwise valid becomes (p > threshold).
ContactInputs make_contact_inputs(const Tensor& points, const Tensor& valid, const std::vector<uint8_t>& frame_valid,
                                  float threshold = -1.f);

// ---------------------------------------------------------------------------------------------------------
// Windows. The release pads a short trajectory to 128 frames with ALL-ZERO 4×4 matrices (not identity) and
// trims a long one to its FIRST 128 frames (demo.main, §3). `valid` marks real frames. The API is per window so
// that overlapping windows can chain later: `begin` is the first source frame of the window.
struct ObjectWindow {
  Tensor obj_pose;             // (L, 4, 4)
  std::vector<uint8_t> valid;  // (L,) 1 = real frame, 0 = padding
  int64_t begin = 0;           // first source frame
  int64_t source_frames = 0;   // frames of the whole input trajectory
  int64_t real_frames() const;
};
// poses: (T, 4, 4), frame_valid (T,) or empty. Frames [begin, begin + length) of the source; missing frames are
// zero matrices marked invalid. Throws std::invalid_argument for a negative begin or length < 1.
ObjectWindow object_window(const Tensor& poses, const std::vector<uint8_t>& frame_valid, int64_t begin = 0,
                           int64_t length = kWindowFrames);

// ---------------------------------------------------------------------------------------------------------
// Hand order: storage slot 0 is the LEFT hand, slot 1 the right (docs/ARCHITECTURE.md §3). The release's guidance pulls
// Halpe 10 (right wrist) to slot 0 (§7.10); `release_hand_order` reproduces that. This is the only mapping.
enum class HandOrder { Storage, Release };
// Halpe keypoint pulled towards storage slot `slot` (0 or 1).
int halpe_keypoint_for_slot(int slot, HandOrder order);

// The dims the release keeps in the contact gradient (§1.5): root 6D dims 0,1; all 6 dims of joints 3,6,9,12 and
// 13,14,16..23; transl x, y. (F,) of 0/1.
std::vector<uint8_t> contact_gradient_mask();

}  // namespace stacom::features
