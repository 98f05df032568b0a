// engine/stability/stage.h — the stability stage (docs/STABILITY.md): the engine's side of physics/stability_search.h.
// It takes decoded people (SMPL-X local rotations, transl, betas) and the object's trajectory, picks the frames
// to refine (every `frame_stride`-th frame of those with a valid contact), runs one search per frame — frames
// in parallel, each in its own world, each seeded from (seed, sample, frame), so the result does not depend on
// the number of threads — and writes each refined frame's simulated pose back: the root's rotation and
// position and the 17 joints the release's humanoid maps (legs, spine, neck, head, collars, shoulders, elbows);
// feet and wrists keep their pose. Then (release preset) the spine, neck, collar, shoulder and elbow rotations
// are smoothed in time, σ = 2 frames, as the release does (smooth_joints; the sampler's hook smooths the state's
// normalised 6D dims as the release does, engine/pipeline/stages.cpp).
//
// Presets (stage_options_for):
//   release — RELEASE_PHYSICS.md §2–5 without the bugs of §7: the release's 30 searched dimensions per person
//             and bounds, σ 0.3, λ 12, 20 generations, one 1/30 s control window plus a 0.05 s limp look-ahead,
//             the wrist-shell + penetration + drift cost, the object kept at frame f during a frame's search,
//             contact sides as the guidance pulls them, one threshold (0.5) for frames and wrists.
//   paper   — the same search and budget with the paper's L_phys = L_sim + L_sta (stability_search.h), PD
//             targets at 60 Hz, the object starting at f−1 with the trajectory's velocity, no smoothing.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "engine/body/body_model.h"
#include "engine/stability/object_body.h"
#include "engine/stacom.h"
#include "physics/stability_search.h"

namespace stacom::stability {

enum class PhysicsPreset { Release, Paper };
const char* preset_name(PhysicsPreset preset);
// "release" or "paper"; throws std::invalid_argument naming the choices.
PhysicsPreset parse_preset(const std::string& name);

// The SMPL-X joints whose pose a refined frame takes from the simulation (besides the root).
inline constexpr std::array<int, 17> kWrittenBackJoints = {1, 4, 7, 2, 5, 8, 3, 6, 9, 12, 15, 13, 16, 18, 14, 17, 19};
// The joints the release smooths in time after the stage.
inline constexpr std::array<int, 10> kSmoothedJoints = {3, 6, 9, 12, 13, 14, 16, 17, 18, 19};
inline constexpr int kLeftWrist = 20, kRightWrist = 21;  // SMPL-X

// What a refined frame takes: the best rollout's simulated state at the control window's end (the release and the
// paper), or the PD targets that drove it (frame f + Δ: hands pressing where the simulation met the object).
enum class WriteBack { Simulated, Targets };

struct StageOptions {
  PhysicsPreset preset = PhysicsPreset::Release;
  int frame_stride = 3;            // every n-th frame of the list of frames with a valid contact
  double contact_threshold = 0.5;  // a contact slot is valid above this
  double smoothing_sigma = 2.0;    // frames; 0 = none
  // The frames between refined ones take the refined frames' corrections interpolated (within a stride of one
  // refined frame, faded out). Off (the default): only the searched frames change, as the release, whose last
  // flow step follows. Measured on the demo and 4 procedural cases (docs/STABILITY.md): spreading raised the hand
  // drift in all five and changed no object-held share, so it is an option.
  bool spread = false;
  WriteBack write_back = WriteBack::Simulated;
  // The object collides with its mesh (ODE trimesh), not its convex hull (the release's); runs on one thread.
  bool trimesh = false;
  int threads = 0;  // 0: OpenMP's default
  physics::StabilitySearchOptions search;
  // Called after each frame (from one thread at a time): frames done, frames in all, and "N rollouts/s" since the
  // stage began.
  std::function<void(int done, int total, const std::string& rate)> progress;
};
// The residual root force of `--physics-root residual` (Humanoid::set_residual_root): a 70 kg body on it has a natural
// frequency of 17 rad/s, damped at 0.85 of critical; a standing stand-in stays within 2 cm (tests/physics).
inline constexpr double kResidualRootStiffness = 2e4, kResidualRootDamping = 2e3;

// The preset's defaults (the searched joints and bounds filled in).
StageOptions stage_options_for(PhysicsPreset preset);
// The preset `--physics` alone picks (docs/STABILITY.md says why).
inline constexpr PhysicsPreset kDefaultPreset = PhysicsPreset::Paper;
// The engine's options (engine/stacom.h) resolved over their preset: "auto" is kDefaultPreset. Throws
// std::invalid_argument for an unknown preset or weight, or a value out of range.
StageOptions stage_options_from(const PhysicsOptions& options);
// Sets one cost weight by its name (wrist, wrist_shell, penetration, drift, body, object_rotation,
// object_position, force, torque, energy, energy_scale). Throws std::invalid_argument naming the choices.
void set_cost_weight(physics::StabilityWeights& weights, const std::string& name, double value);

// One person of one sample, as decoded: frames (T) of local rotations of the 22 SMPL-X body joints (the root's
// global), transl, one shape, and the contact slots the guidance used (slot → wrist joint: `slot_wrist`).
struct StagePerson {
  std::vector<float> betas;                                   // (num_betas)
  std::vector<std::vector<Eigen::Quaterniond>> local;         // (T) × (22)
  std::vector<Eigen::Vector3d> transl;                        // (T)
  std::vector<std::array<Eigen::Vector3d, 2>> contact_point;  // (T) world m
  std::vector<std::array<float, 2>> contact_valid;            // (T) probability or 0/1
  std::array<int, 2> slot_wrist{{kLeftWrist, kRightWrist}};
};
using StageSample = std::array<StagePerson, 2>;

struct StageObject {
  ObjectBody body;
  std::vector<Eigen::Vector3d> position;        // (T) the object frame's origin
  std::vector<Eigen::Quaterniond> orientation;  // (T)
};

// A world-from-object matrix (16 floats, row-major) as a pose: its translation and the nearest rotation of its 3 × 3
// block (a given trajectory may be a little off orthonormal).
void object_pose_from_matrix(const float* matrix, Eigen::Vector3d& position, Eigen::Quaterniond& orientation);

struct StageFrame {
  int64_t sample = 0;
  int frame = 0;
  bool refined = false;
  double unrefined_cost = 0, best_cost = 0;
  int rollouts = 0, failed = 0;
  std::string failure;
};
struct StageReport {
  std::vector<StageFrame> frames;  // in (sample, frame) order
  int refined = 0, kept = 0;       // frames refined, frames that kept their unrefined pose
  int64_t rollouts = 0, world_steps = 0;
  double seconds = 0;
  std::vector<std::string> warnings;  // one per frame kept, and per failure worth saying
  std::string summary() const;        // one line: preset, frames, rollouts, rollouts/s, costs
};

// Refines `samples` in place over their first `frames` frames (the valid ones); no smoothing (smooth_joints).
// `first_sample` numbers them for the seeds; `seed` is the generation's. Throws std::invalid_argument for
// inconsistent sizes; a frame whose inputs are not finite, or whose every rollout blew up, keeps its pose and is
// reported in the warnings.
StageReport run_stability_stage(const body::BodyModel& model, std::vector<StageSample>& samples,
                                const StageObject& object, int64_t frames, uint64_t seed, int64_t first_sample,
                                const StageOptions& options);

// The release's smoothing on decoded rotations: the 6D (first two rows) of kSmoothedJoints filtered along the first
// `frames` frames, then made rotations again (Gram–Schmidt, as the 6D is decoded).
void smooth_joints(StageSample& sample, int64_t frames, double sigma);

// Gaussian smoothing along time of `n` values spaced `stride` apart, σ in samples, reflecting at the ends
// (scipy.ndimage.gaussian_filter1d's mode "reflect", truncate 4: radius ⌊4σ + 0.5⌋), in place.
void gaussian_filter_1d(float* values, int64_t n, int64_t stride, double sigma);

}  // namespace stacom::stability
