// physics/stability_search.h — the stability stage's search for one frame (RELEASE_PHYSICS.md §2–5, the paper's
// "Stability-driven simulation"): CMA-ES (physics/cmaes.h) samples residuals Δ of the two people's PD targets
// (axis-angle components of chosen joints, the root's position), each candidate is one rollout in an ODE world
// (physics/world.h, physics/humanoid.h) from frame f−1 towards frame f, and the best rollout's simulated state is
// the frame's refined pose. Plain data in and out: the engine says which segments are searched and which are the
// wrists (engine/stability/stage.h).
//
// A rollout (the control window is one frame, 1/fps s, in `control_steps` world steps):
//   1. both people at frame f−1 with the velocities of the motion from f−1 to f (frame 0: at f, at rest);
//      the object at frame f at rest (Release) or at frame f−1 with the trajectory's velocity (Paper);
//   2. PD targets f + Δ, roots kinematic at the target root position + Δ_root. Release: the targets of frame f for
//      the whole window; Paper: PD targets at 60 Hz (the window's first half towards the midpoint of f−1 and f + Δ);
//   3. the cost of the state at the window's end (below), after `lookahead_steps` limp steps for the object's
//      drift (Release: 12, the release's 0.05 s with the people limp).
// Costs, minimised:
//   Release: Σ_people [ Σ_valid wrists w·|‖wrist − contact‖ − shell| + w_pen·Σ_segments depth ] + w_drift·(e_pos + e_rot)
//            (wrist: the wrist segment's joint; e_pos, e_rot: the object's position (m) and angle (rad) off frame f
//            after the look-ahead)
//   Paper:   L_sim + L_sta with L_sim = Σ_people Σ_joints ‖x̃_j − x_j‖² + ‖R̃ᵒ − Rᵒ‖²_F + ‖d̃ᵒ − dᵒ‖² (simulated against
//            frame f's joints and object pose) and L_sta = ‖f − M·a‖² / ‖M·g‖² + ‖μ − I·α‖² / ‖I·α‖²
//            + (1 − e^{−E/E₀}): f, μ the window's mean resultant force (contacts + gravity) and contact torque about
//            the centre of mass, a and α from the trajectory (central differences at f), ‖I·α‖ floored at ‖I‖·1 rad/s²
//            (a trajectory that does not turn would divide by 0), E the PD's work over the window. The paper's
//            energy term e^{−m(t)} leaves m undefined; it cites DeepMimic, whose terms are rewards e^{−k·error}:
//            we take the complement of that reward on the PD's work as the cost (0 at no work, below 1).
// The best rollout of the search and of Δ = 0 is the result (the release takes the best of the search alone,
// which can be worse than not searching: measured on the paper's cost, tests/physics/test_stability_search.cpp).
// A rollout that blows up (non-finite state, a body too fast, spinning too fast or through the floor) is failed:
// its cost is +∞ and it is never chosen. With no finite rollout the frame is not refined.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "physics/humanoid.h"
#include "physics/tracking.h"
#include "physics/world.h"

namespace stacom::physics {

enum class StabilityCost { Release, Paper };
const char* stability_cost_name(StabilityCost cost);

// A searched joint: Δ is added to the three axis-angle components of its local rotation, each within ±bound.
struct SearchedJoint {
  int segment = 0;
  double bound = 0.0;  // rad
};

struct StabilityPerson {
  const HumanoidSpec* spec = nullptr;
  std::vector<Eigen::Quaterniond> start_local, target_local;  // frames f−1 and f (local rotations, root global)
  Eigen::Vector3d start_root = Eigen::Vector3d::Zero(), target_root = Eigen::Vector3d::Zero();  // root joint
  std::array<int, 2> wrist_segment{{-1, -1}};  // the segments of the two contact slots' hands
  std::array<bool, 2> contact_valid{{false, false}};
  std::array<Eigen::Vector3d, 2> contact_point{{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}};
};

struct StabilityWeights {
  // Release
  double wrist = 80.0, wrist_shell = 0.10, penetration = 500.0, drift = 10.0;
  // Paper
  double body = 1.0, object_rotation = 1.0, object_position = 1.0, force = 1.0, torque = 1.0, energy = 1.0;
  double energy_scale = 10.0;  // E₀, J
};

struct StabilitySearchOptions {
  StabilityCost cost = StabilityCost::Release;
  std::vector<SearchedJoint> joints;  // the same for both people
  double root_bound = 0.15;           // m, each component of the root's Δ
  double sigma = 0.3;                 // CMA-ES σ₀
  int population = 12;                // λ
  int generations = 20;
  uint64_t seed = 1;
  double fps = 30.0;
  int control_steps = 8;     // world steps of the control window (dt = 1 / (fps · control_steps))
  int lookahead_steps = 12;  // limp steps after it before the drift is measured (Release)
  double max_speed = 50.0, max_spin = 200.0, max_depth = 0.5;  // blow-up thresholds (World::blow_up)
  // > 0: free roots held towards their targets by a residual root force of this stiffness (Humanoid::
  // set_residual_root, damping residual_damping); 0: kinematic roots (the release's).
  double residual_root = 0, residual_damping = 0;
  StabilityWeights weights;
  WorldOptions world;  // dt is set from fps and control_steps
};

struct StabilityFrameResult {
  bool refined = false;  // a finite rollout was found; the pose below is its simulated state
  std::array<std::vector<Eigen::Quaterniond>, 2> local;  // at the control window's end
  std::array<Eigen::Vector3d, 2> root{{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}};
  // The best rollout's PD targets (frame f + Δ) and root target: what the simulated state was driven towards.
  std::array<std::vector<Eigen::Quaterniond>, 2> target_local;
  std::array<Eigen::Vector3d, 2> target_root{{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}};
  double unrefined_cost = 0;     // the rollout with Δ = 0 (+∞ when it blew up)
  double best_cost = 0;          // ≤ unrefined_cost: the Δ = 0 rollout is a candidate
  bool search_improved = false;  // a searched rollout beat the Δ = 0 one
  int rollouts = 0, failed = 0;  // the search's (the Δ = 0 rollout not counted)
  int64_t world_steps = 0;       // every rollout's, the Δ = 0 one's too
  std::string failure;           // the first blow-up seen, or why the frame was not refined
};

// `object`: hull and mass properties, and three poses: frames f−1, f and f+1 (repeat f at the ends).
// Throws std::invalid_argument for inconsistent inputs (sizes, a missing spec, non-finite poses).
StabilityFrameResult optimise_frame(const std::array<StabilityPerson, 2>& people, const TrackedObject& object,
                                    const StabilitySearchOptions& options);

}  // namespace stacom::physics
