// engine/synth/carriers.h — the two people who carry an object: where they stand and where their hands hold
// it, and their motion over a carry plan (root path, footsteps with planted feet, reaching, the whole-body
// solve of body_ik.h per frame).
//
// Arrangement: the people stand at the object's two ends along its x axis (the walking direction). A box,
// crate, table or cylinder is held from both ends facing each other (the one in front walks backward); a long
// object (SynthObject::carried_at_ends) is held at its ends with both people facing the walking direction (the
// one in front holds it behind them). Each hand holds a side face (±z) near its person's end, below the top edge;
// an object too wide for that is held on its end face. Grasp points are the object surface's closest points to
// these candidates, with the surface normal there.
//
// Root: the pelvis path from the grasp points (standoff, crouch, lean, walking in and back), then its corrections
// where the arms cannot reach and its keep-out from the object, each widened and smoothed over time (no pops).
//
// Gait: each foot stays planted on its footprint until the pelvis has moved or turned far enough from it, then
// swings in 11 frames along an arc to where the pelvis will be, one foot at a time; the pelvis is lowered
// where needed so that both legs reach their ankles at 97 % of their length. Turning makes sideways and crossing
// steps the same way.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/geometry/mesh_distance.h"
#include "engine/random.h"
#include "engine/synth/body_ik.h"
#include "engine/synth/carry_plan.h"

namespace stacom::synth {

struct GraspPoint {
  Vec3 point;   // object frame, on the surface
  Vec3 normal;  // outward unit normal there
};

// The object surface's closest point to `near` (object frame) and the normal of its face there, turned away from
// the object's centre (its bounding box's, the origin).
GraspPoint grasp_on_surface(const SynthObject& object, const geometry::MeshDistance& surface, const Vec3& near);

struct Carrier {
  double end = 1;                   // +1: stands at the object's +x end (in front when walking), −1: at the −x end
  bool faces_object = true;         // false: faces away from the object (the front person of a long object)
  bool hands_hang = false;          // the object is carried at hanging-hand height (a long object, at its ends)
  std::array<GraspPoint, 2> hands;  // [left, right]
  double standoff = 0.3;            // pelvis distance beyond the hands' midpoint, along the outward axis, m
  double approach = 0.7;            // how far away the person starts (and steps back to), m
  double half_length = 0.3;         // the object's half extent along the people's axis (its x), m
  double half_height = 0.2;         // and its half height (y), m
};

struct Arrangement {
  std::array<Carrier, 2> people;
  std::string rejected;  // why the object cannot be carried this way (empty: it can)
};
Arrangement arrange_carriers(const SynthObject& object, const geometry::MeshDistance& surface, Rng& rng);

// One person's motion: per frame the local joint rotations (J each) and the SMPL translation, and per hand
// whether it holds the object and how far the solve left it from its grasp point.
struct CarrierMotion {
  std::vector<std::vector<Mat3>> local;          // (T) × (J)
  std::vector<Vec3> transl;                      // (T)
  std::vector<std::array<Vec3, 2>> grasp_world;  // (T) the grasp points in the world
  std::vector<std::array<uint8_t, 2>> contact;   // (T) 1 while the hand holds the object
  std::vector<std::array<uint8_t, 2>> planted;   // (T) 1 while the foot is planted
  double worst_hand_gap = 0;                     // metres the arms fell short of a grasp point (0: reached)
};
// When each of one person's hands holds the object: (T) × [left, right], 1 while holding. The hands reach out
// over the 10 frames before a hold begins and let go over the 10 after it ends; the person walks in from
// Carrier::approach before their first hold and steps back after their last.
using ContactSchedule = std::vector<std::array<uint8_t, 2>>;
ContactSchedule plan_schedule(const CarryPlan& plan);  // both hands on [grasp, release)

// poses: the object's (T, 4, 4) trajectory (plan_trajectory, or a given one); schedule: (T) frames.
CarrierMotion carrier_motion(const Skeleton& skeleton, const Carrier& carrier, const ContactSchedule& schedule,
                             const Tensor& poses);

}  // namespace stacom::synth
