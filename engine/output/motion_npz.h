// engine/output/motion_npz.h — motion.npz, the generated motion as arrays (docs/ARCHITECTURE.md §5b): SMPL-X
// parameters stacked as samples × persons × frames, the joints, frame validity, the object's poses, the
// hand contacts in [left, right] order and a JSON metadata record. Written by `stacom generate`, read by
// `stacom eval` (also for ground truth in the same layout) and by anyone with NumPy (np.load).
//
// Keys and shapes (S samples, P = 2 persons, T frames; float32 unless said):
//   global_orient (S,P,T,3)   body_pose (S,P,T,21,3) axis-angle   betas (S,P,10)   transl (S,P,T,3)
//   joints (S,P,T,55,3)       valid (T,) uint8 0/1 (0 on padded frames)   object_poses (T,4,4)
//   contact_points (S,T,P,2,3)   contact_valid (S,T,P,2) 0/1   meta (N,) uint8, UTF-8 JSON object
// The reader accepts float64 for the float arrays (widened) and bool for valid; it ignores extra keys.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace stacom::output {

inline constexpr int64_t kMotionPersons = 2;
inline constexpr int64_t kBodyPoseJoints = 21;  // SMPL-X body joints without the root
inline constexpr int64_t kMotionBetas = 10;
inline constexpr int64_t kMotionJoints = 55;  // SMPL-X joints
inline constexpr int64_t kHands = 2;          // [left, right]

struct MotionFile {
  int64_t samples = 0;                // S ≥ 1
  int64_t frames = 0;                 // T ≥ 1
  std::vector<float> global_orient;   // global_orient: (S, P, T, 3) axis-angle
  std::vector<float> body_pose;       // body_pose: (S, P, T, 21, 3) axis-angle
  std::vector<float> betas;           // betas: (S, P, 10) mean over frames of the per-frame prediction
  std::vector<float> transl;          // transl: (S, P, T, 3) metres
  std::vector<float> joints;          // joints: (S, P, T, 55, 3) world metres
  std::vector<uint8_t> valid;         // valid: (T,) 1 on real frames, 0 on padding
  std::vector<float> object_poses;    // object_poses: (T, 4, 4) row-major world-from-object
  std::vector<float> contact_points;  // contact_points: (S, T, P, 2, 3) world metres, [left, right]
  std::vector<float> contact_valid;   // contact_valid: (S, T, P, 2) 0/1
  std::string meta_json = "{}";       // a JSON object (seed, steps, mode, weights provenance, versions)

  // A file of the given sizes with every array allocated (zeros; valid = 1).
  static MotionFile zeros(int64_t samples, int64_t frames);
};

// What a generation records of itself beyond the basic fields (MotionMeta::generation).
struct GenerationRecord {
  int64_t samples = 0;
  nlohmann::json contact_weights_provenance = nlohmann::json::object();  // the contact weights' manifest provenance
  float contact_guidance = 0.f, smooth_guidance = 0.f, prior_guidance = 0.f;  // the weights used
  std::string physics = "off";                // what the stage at K−2 was asked and did
  std::vector<std::string> physics_warnings;  // frames the stage kept unrefined, rollouts that blew up
  bool trained_weights = false;               // false when any network runs random test weights
  int64_t source_frames = 0;                  // frames of the input trajectory (before windowing)
  // A long trajectory's windows: their first frames (empty: one window), their length, the overlap asked for and
  // the frames of it held exactly (the rest of an overlap is blended).
  std::vector<int64_t> window_starts;
  int64_t window_length = 0, window_overlap = 0, window_held = 0;
  bool mask_padded_frames = false;
  double contact_valid_threshold = 0.5;  // contact_valid = probability > this
  // The body's defaults for the joints motion.npz does not hold (22..54) and the expression folded into its
  // template, when the motion weights carried an SMPL-X module state; empty `applied` = none.
  std::string body_state_applied;
  std::vector<float> body_state_pose;        // (33·3) axis-angles of joints 22..54
  std::vector<float> body_state_expression;  // (E)
};

// The metadata record of motion.npz (its meta_json); make_motion_meta serialises it and adds the library
// version, the frame rate and the hand order.
struct MotionMeta {
  uint64_t seed = 0;
  int64_t steps = 0;
  std::string mode;                                              // "paper" or "release"
  nlohmann::json weights_provenance = nlohmann::json::object();  // the weights' manifest "provenance" object
  std::optional<GenerationRecord> generation;                    // written when set
};
std::string make_motion_meta(const MotionMeta& meta);

// Checks every size, the 0/1 arrays, finiteness and that meta_json is a JSON object. Throws
// std::invalid_argument "motion.npz: <field>: <expected>, got <found>".
void check_motion(const MotionFile& motion);
// check_motion, then writes the archive atomically (temporary name + rename).
void write_motion_npz(const std::string& path, const MotionFile& motion);
// Reads and validates every key's presence, dtype, shape (against S and T taken from global_orient),
// finiteness and 0/1 values. Throws stacom::wf::FormatError "<path>: <key>: <problem>".
MotionFile read_motion_npz(const std::string& path);

}  // namespace stacom::output
