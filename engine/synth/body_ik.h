// engine/synth/body_ik.h — analytic inverse kinematics on the body model's skeleton for the procedural
// generator: a person's rest joints for their betas, forward kinematics of local joint rotations, two-bone
// solutions for arms and legs (the middle joint bent towards a pole), and the whole-body solve that puts each
// palm on its grasp point facing the surface, each ankle over its footprint with the foot flat, the spine bent
// towards the hands and the head towards a look-at point.
//
// Rotations are relative to the rest T-pose, as the body model's are (a joint's global rotation maps rest-pose
// directions to posed ones); world Y is up and a person with yaw 0 faces +Z.
#pragma once

#include <array>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/geometry/vec3.h"

namespace stacom::synth {

using geometry::Vec3;

// A 3×3 rotation, row-major.
struct Mat3 {
  std::array<double, 9> m{1, 0, 0, 0, 1, 0, 0, 0, 1};
  Vec3 operator*(const Vec3& v) const;
  Mat3 operator*(const Mat3& o) const;
  Mat3 transposed() const;
  static Mat3 axis_angle(const Vec3& axis, double angle);  // axis need not be unit
  static Mat3 from_columns(const Vec3& a, const Vec3& b, const Vec3& c);
};
Vec3 normalized(const Vec3& v);
// The angle (rad, in (−π, π]) of R's twist about `axis` in the swing-twist split R = swing · twist.
double twist_angle(const Mat3& R, const Vec3& axis);
// R split as swing · twist about `axis` (unit), with the swing's angle at most max_swing and the twist's magnitude at
// most max_twist: the nearest rotation within a joint's limits of this kind.
Mat3 limit_swing_twist(const Mat3& R, const Vec3& axis, double max_swing, double max_twist);

// Limits of the arm joints, rad: the twist about the forearm (the elbow's and the wrist's each) and the rest of
// their rotation (swing). The solver keeps the wrist within them; sequence.cpp checks every joint.
inline constexpr double kForearmTwistLimit = 1.7, kElbowSwingLimit = 2.6, kWristSwingLimit = 1.4;

// The rotation that maps the frame (dir, pole) to (to_dir, to_pole): both poles are first made orthogonal to their
// directions (a degenerate pole takes a fallback axis).
Mat3 align_frames(const Vec3& dir, const Vec3& pole, const Vec3& to_dir, const Vec3& to_pole);

// SMPL-X joint indices the generator drives.
namespace joint {
inline constexpr int kPelvis = 0, kLeftHip = 1, kRightHip = 2, kSpine1 = 3, kLeftKnee = 4, kRightKnee = 5, kSpine2 = 6,
                     kLeftAnkle = 7, kRightAnkle = 8, kSpine3 = 9, kLeftFoot = 10, kRightFoot = 11, kNeck = 12,
                     kLeftCollar = 13, kRightCollar = 14, kHead = 15, kLeftShoulder = 16, kRightShoulder = 17,
                     kLeftElbow = 18, kRightElbow = 19, kLeftWrist = 20, kRightWrist = 21;
inline constexpr int kLeftMiddle1 = 28, kRightMiddle1 = 43;  // the palm's far end
}  // namespace joint

// One person's skeleton for their betas.
struct Skeleton {
  std::vector<int32_t> parents;  // (J)
  std::vector<Vec3> rest;        // (J) rest joints: j_template + j_shapedirs·β
  double sole_y = 0;             // the rest pose's lowest vertex (the soles), rest coordinates
  double height = 0;             // rest standing height (top of the head − soles), m
  std::array<Vec3, 2> palm;      // [left, right] the palm's contact point in the rest pose (on its surface)
  std::array<double, 2> upper_arm{}, forearm{}, thigh{}, shin{};  // bone lengths, m
  double hip_width = 0;                                           // distance between the hip joints
  int joints() const { return int(rest.size()); }
};
// betas: num_betas floats (the first min(10, model's) are used). The body needs SMPL-X's 55-joint tree.
Skeleton make_skeleton(const body::BodyModel& model, const float* betas, int num_betas);

// Global rotations and joint positions of local rotations `local` (J) with SMPL translation `transl`
// (pelvis world = rest pelvis + transl).
struct WorldPose {
  std::vector<Mat3> global;
  std::vector<Vec3> joints;
};
WorldPose forward_kinematics(const Skeleton& s, const std::vector<Mat3>& local, const Vec3& transl);

// The middle and end joint of a two-bone chain from `root` towards `target` with lengths l1, l2, bending towards
// `pole`. An out-of-reach target is approached along its direction (reached = false, gap in metres).
struct TwoBone {
  Vec3 middle, end;
  Vec3 bend;  // unit, perpendicular to root→target, towards the middle joint: with the bones it spans the bend plane
  bool reached = true;
  double gap = 0;
};
TwoBone solve_two_bone(const Vec3& root, const Vec3& target, double l1, double l2, const Vec3& pole);

// What one person's pose must do in one frame.
struct BodyTargets {
  Vec3 pelvis;                       // world position of the pelvis joint
  double yaw = 0;                    // facing, rad about +Y (0 = +Z)
  double lean = 0;                   // forward bend of the spine, rad (spread over its three joints)
  std::array<bool, 2> grasp{};       // [left, right]: the palm is placed (else the arm hangs relaxed)
  std::array<double, 2> reach{};     // 0 relaxed .. 1 on the grasp point (blends the two)
  std::array<Vec3, 2> palm_point;    // world grasp points
  std::array<Vec3, 2> palm_normal;   // the surface's outward normals there (the palm faces −normal)
  std::array<Vec3, 2> ankle;         // world ankle positions
  std::array<double, 2> foot_yaw{};  // rad about +Y
  Vec3 look_at;                      // the head turns towards it
};
struct BodySolve {
  std::vector<Mat3> local;  // (J) local rotations (joints past the body's 22: identity)
  Vec3 transl;              // SMPL translation
  std::array<bool, 2> hand_reached{true, true};
  std::array<double, 2> hand_gap{};    // metres short of the grasp point when out of reach
  std::array<Vec3, 2> hand_shortfall;  // where the wrist should have been minus where it is (zero when reached)
};
BodySolve solve_body(const Skeleton& s, const BodyTargets& t);

// Where a hand's palm lies for a solved pose: the rest palm point carried by the wrist's global rotation.
Vec3 palm_position(const Skeleton& s, const WorldPose& pose, int hand);

}  // namespace stacom::synth
