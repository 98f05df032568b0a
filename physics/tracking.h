// physics/tracking.h — the physical check of a motion (`stacom eval --physics`): the people's humanoids track the
// motion under PD (root kinematic), the object is free (never moved by the trajectory), and each frame says how
// far the simulated object is from where the motion carries it, whether it is held, how deep it is pressed into,
// and how well the contact forces on it balance the trajectory's motion:
//   force balance = |f_contacts + M·g − M·a| / (M·|g|), a: the given trajectory's acceleration (central
//   differences), f_contacts: every contact force on the object (people and ground) averaged over the frame.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "physics/humanoid.h"
#include "physics/world.h"

namespace stacom::physics {

struct TrackedPerson {
  HumanoidSpec spec;
  std::vector<std::vector<Eigen::Quaterniond>> local;  // (T) × (segments): local rotations, the root's global
  std::vector<Eigen::Vector3d> root;                   // (T) the root joint's world position
};
struct TrackedObject {
  std::vector<Eigen::Vector3d> hull_vertices;  // object frame
  std::vector<std::array<int, 3>> hull_triangles;
  // Collide with the mesh itself (World::add_trimesh) instead of the hull: set `trimesh` and give the mesh.
  bool trimesh = false;
  std::vector<Eigen::Vector3d> mesh_vertices;
  std::vector<std::array<int, 3>> mesh_triangles;
  double mass = 5.0;
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Identity();
  std::vector<Eigen::Vector3d> position;        // (T) the given trajectory: the object frame's origin
  std::vector<Eigen::Quaterniond> orientation;  // (T)
};
struct TrackingOptions {
  double fps = 30.0;
  // World steps per frame and a factor on every segment's PD gains: a check tracks the motion closely, so that what
  // it reports is the motion's physics and not the humanoid's sag. Measured on a procedural lift (train-000008 of
  // `stacom synth --seed 1`), the wrists' worst tracking error in the grasp and lift: 8 steps (240 Hz) and the
  // spec's gains 26–31 cm; 32 steps and ×4 5–6 cm; 32 and ×16 2.4–3.7 cm; 64 and ×16 1–3 cm (0.9–3 s a sequence).
  int substeps = 32;
  double gain_scale = 16.0;
  // > 0: the roots are free, held towards the motion by a residual root force of this stiffness (N/m and N·m/rad;
  // damping residual_damping), Humanoid::set_residual_root; 0: the roots are kinematic (the release's).
  double residual_root = 0, residual_damping = 0;
  double held_distance = 0.05;   // m: held while within this of the trajectory …
  double held_angle = 0.174533;  // … and this (10°)
  WorldOptions world;
};
struct TrackingFrame {
  double position_error = 0, angle_error = 0;  // m, rad: simulated against given, at the frame's end
  bool held = false;
  double depth = 0;          // m, the deepest contact of the object with a person in the frame
  double force_balance = 0;  // see above (NaN at the first and last frame, which have no central difference)
};
struct TrackingReport {
  std::vector<TrackingFrame> frames;  // (T − 1): frames 1 … T − 1
  // held_share: of all T − 1 frames (none after a blow-up); the errors: over the frames simulated.
  double held_share = 0, mean_position_error = 0, max_position_error = 0, mean_angle_error = 0;
  double max_depth = 0, mean_force_balance = 0;
  std::string failure;  // a blow-up (the frames after it are not simulated), or empty
};

// The object's body in `world` at a pose: its hull, or its mesh when object.trimesh. Returns its index.
int add_object(World& world, const TrackedObject& object, const Eigen::Vector3d& position,
               const Eigen::Quaterniond& orientation);

// Throws std::invalid_argument when the arrays disagree in length or hold non-finite values.
TrackingReport simulate_tracking(const std::vector<TrackedPerson>& people, const TrackedObject& object,
                                 const TrackingOptions& options = {});

}  // namespace stacom::physics
