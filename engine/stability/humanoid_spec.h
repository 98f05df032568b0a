// engine/stability/humanoid_spec.h — the engine's side of the stability stage's humanoids: a person of the body
// model with given betas as the plain data physics/humanoid.h builds (one capsule per body joint's bone, fitted to
// the vertices that bone skins most, the hands boxes; masses from the body mesh's volume at body density shared as
// the segments' volumes are; PD gains and joint limits per joint group).
#pragma once

#include "engine/body/body_model.h"
#include "physics/humanoid.h"

namespace stacom::stability {

inline constexpr double kBodyDensity = 1010.0;  // kg/m³, the human body's mean density

struct HumanoidFit {
  double density = kBodyDensity;
  double radius_quantile = 0.5;  // the capsule radius: this quantile of the vertices' distances to the axis
  bool box_hands = true;         // the wrists' segments (hand and wrist vertices) as boxes, not capsules
  bool joint_limits = true;      // the limits below on the humanoid's joints (motor stops)
  double box_quantile = 0.05;    // a box spans its vertices' q … 1 − q quantiles along each principal axis
};

// The 22 body joints of SMPL-X (pelvis … wrists) as segments, the hands' and face's vertices with the wrists' and
// the head's. Capsule of segment j: the principal axis of its vertices, from the 5 % to the 95 % quantile of their
// projections, shortened by the radius at both ends. Rest pose for `betas` (num_betas floats), world metres.
// Gains (kp N·m/rad, kd = kp / 10): hips and spine 500, knees and collars 400, ankles and shoulders 200, neck
// 150, elbows 120, head 80, feet and wrists 50. Joint limits with HumanoidFit::joint_limits (± rad on each component
// of the local rotation vector): hips 2.5, knees 2.7, ankles 1.2, spine 1.0, neck and head 1.2, collars 0.8, shoulders 3.0,
// elbows 2.8, wrists 1.8.
physics::HumanoidSpec humanoid_spec(const body::BodyModel& model, const float* betas, int num_betas,
                                    const HumanoidFit& fit = {});

}  // namespace stacom::stability
