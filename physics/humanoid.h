// physics/humanoid.h — a person in a World, from plain data: one capsule (or box) per segment (the bone tree of the body
// model, fitted by the engine to each bone's skinned vertices: engine/stability/humanoid_spec.h), ball joints at
// the rest joints, and PD control of every joint towards target local rotations.
//
// PD is implicit, through one user-mode angular motor (3 axes: the parent's rest frame, moving with it) per ball
// joint, whose stops are the joint's limits: a motor
// of constraint-force mixing CFM = 1 / (h·kp + kd) and target velocity (kp·e + kd·ω*) / (h·kp + kd) (e: the rotation
// vector from the child's orientation to its target, in the parent's frame; ω*: the target's own relative angular
// velocity) applies kp·e + kd·ω* − (kp·h + kd)·ω and stays
// stable at full gains where explicit torques diverge on light segments (DESIGN.md §7, measured); the force is
// capped at 4·kp per axis. The root is kinematic (it follows a given pose, as the release's base does) unless
// built free. The segments of one humanoid do not collide with each other.
//
// Rotations are rest-relative as the body model's: segment s's global rotation G_s maps rest-pose directions to
// posed ones, and its local rotation is G_parent⁻¹ G_s.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "physics/world.h"

namespace stacom::physics {

struct SegmentSpec {
  std::string name;
  int parent = -1;        // index of the parent segment (−1: the root, which must be segment 0)
  Eigen::Vector3d joint;  // rest position of the joint where the segment hangs from its parent, world m
  Eigen::Vector3d a, b;   // rest capsule axis ends, world m
  double radius = 0.05;   // capsule radius, m
  // A box instead of the capsule (the hands: a flat palm meets a flat face over an area, where a capsule rests
  // on a line and rolls): its full edge lengths along the columns of `box_axes` (a rotation, rest world frame),
  // centred at `box_centre`. Off when box_size is zero.
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();
  Eigen::Vector3d box_centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d box_axes = Eigen::Matrix3d::Identity();
  double mass = 1.0;             // kg
  double kp = 300.0, kd = 30.0;  // PD gains of its joint (N·m/rad, N·m·s/rad)
  // Joint limits: bounds of the local rotation's rotation vector, per component in the parent's rest frame (rad);
  // a bound of ±π or beyond is no limit. Enforced by the joint motor's stops.
  Eigen::Vector3d limit_lo = Eigen::Vector3d::Constant(-4.0), limit_hi = Eigen::Vector3d::Constant(4.0);
};
struct HumanoidSpec {
  std::vector<SegmentSpec> segments;  // parents before children
  double total_mass() const;
};

class Humanoid {
 public:
  // Adds the humanoid to `world`, posed at rest with its root joint at spec position + `offset`.
  // Throws std::invalid_argument for a spec whose tree, sizes or masses are not valid.
  Humanoid(World& world, const HumanoidSpec& spec, bool kinematic_root = true,
           const Eigen::Vector3d& offset = Eigen::Vector3d::Zero());
  ~Humanoid();
  Humanoid(const Humanoid&) = delete;
  Humanoid& operator=(const Humanoid&) = delete;

  int segments() const;
  // Targets: local rotations (one per segment; the root's is its global rotation; a rotation past a joint's limits
  // is moved onto them) and the root joint's position.
  void set_targets(const std::vector<Eigen::Quaterniond>& local, const Eigen::Vector3d& root_position);
  // The targets' velocities (the motion's, so that PD follows a moving target instead of lagging kd/kp s behind
  // it): per segment the local angular velocity (rad/s) of the segment against its parent in the parent's rest
  // frame (the root's: its world angular velocity), and the root joint's linear velocity (m/s). A kinematic root
  // then moves with these velocities between its target poses. Zero until set; set_pose zeroes them.
  void set_target_velocities(const std::vector<Eigen::Vector3d>& local_angular, const Eigen::Vector3d& root_linear);
  // Places every segment at the pose (local rotations, root joint position) at rest, velocities zero, and makes it
  // the target: a rollout starts from the motion's first frame instead of the T-pose.
  void set_pose(const std::vector<Eigen::Quaterniond>& local, const Eigen::Vector3d& root_position);
  // Before each World::step(): moves a kinematic root to its target and sets every joint motor from the state (a
  // limp humanoid: only the joint angles its limits need).
  void apply_control();
  // A free root (kinematic_root false) held towards its target by a residual wrench: a soft fixed joint to a
  // kinematic anchor moved to the root's target each apply_control(), a spring-damper of `stiffness` (N/m and
  // N·m/rad) and `damping` in implicit form. Off while limp. Throws std::invalid_argument for a kinematic root.
  void set_residual_root(double stiffness, double damping);
  // Limp: every joint motor off and a kinematic root let go (it falls with the rest), as the release's look-ahead;
  // set_limp(false) restores the motors and the kinematic root.
  void set_limp(bool limp);
  // The mechanical power of the joints' PD in the last apply_control(), estimated from the state
  // (Σ_joints |τ·ω_rel| with τ = kp·e − kd·ω_rel), W.
  double control_power() const;
  std::vector<Eigen::Quaterniond> local_rotations() const;  // the current ones
  Eigen::Quaterniond global_rotation(int segment) const;
  Eigen::Vector3d joint_position(int segment) const;  // where the segment's joint is now
  double total_mass() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The local angular velocities (set_target_velocities' convention) of a motion from one pose to the next 1/fps s
// later: rotvec(to · from⁻¹) · fps per segment.
std::vector<Eigen::Vector3d> local_angular_velocities(const std::vector<Eigen::Quaterniond>& from,
                                                      const std::vector<Eigen::Quaterniond>& to, double fps);

// Where every segment's joint is in a pose (local rotations, root joint position) of `spec`: forward kinematics.
std::vector<Eigen::Vector3d> pose_joint_positions(const HumanoidSpec& spec,
                                                  const std::vector<Eigen::Quaterniond>& local,
                                                  const Eigen::Vector3d& root_position);

}  // namespace stacom::physics
