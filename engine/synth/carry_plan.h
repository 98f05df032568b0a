// engine/synth/carry_plan.h — what happens to a carried object over time: the phases (approach, grasp, lift,
// carry, lower, release, step back), the path and speed of the carry, and the object's 6-DoF trajectory.
//
// Frames are 30 fps, Y up. The object starts and ends at rest on the floor (its bounding box's bottom at y = 0,
// upright); it is lifted to a carry height, carried along a smooth path (straight, turning, with speed changes
// and stops, at most 1.5 m/s, turning at most 0.9 rad/s, accelerating at most 4 m/s²) while its height varies a little and it tilts (at most 30°), then lowered. Every
// phase is blended with C²-continuous curves, so positions, velocities and accelerations have no jumps.
// The object's x axis points along the walking direction (its yaw follows the path's heading): the people who
// carry it stand at its ±x sides or ends.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/random.h"
#include "engine/synth/objects.h"
#include "kernels/tensor.h"

namespace stacom::synth {

inline constexpr double kFps = 30.0;
inline constexpr double kMaxCarrySpeed = 1.5;           // m/s, the object's horizontal speed
inline constexpr double kMaxTilt = 0.5235987755982988;  // 30° in radians
inline constexpr double kMaxTurnRate = 0.9;             // rad/s, the heading's peak rate of change
inline constexpr double kMaxCarryAccel = 4.0;           // m/s², the speed profile's steepest change

enum class MotionType { Lift, CarryStraight, CarryTurn, Rotate };
inline constexpr int kMotionTypes = 4;
const char* motion_type_name(MotionType type);

enum class Phase { Approach, Grasp, Lift, Carry, Lower, Release, StepBack };
const char* phase_name(Phase phase);

struct CarryPlan {
  MotionType type = MotionType::CarryStraight;
  int64_t frames = 128;
  // Phase boundaries (frame indices, increasing): approach [0, grasp), grasp [grasp, lift_begin), lift
  // [lift_begin, lift_end), carry [lift_end, lower_begin), lower [lower_begin, lower_end), release
  // [lower_end, release), step back [release, frames). The hands touch the object on [grasp, release).
  int64_t grasp = 0, lift_begin = 0, lift_end = 0, lower_begin = 0, lower_end = 0, release = 0;
  double start_x = 0, start_z = 0;       // the object's centre at rest, m
  double heading = 0;                    // initial heading, rad about +Y (0 = +x)
  double carry_height = 0.9;             // the centre's height while carried, m
  double peak_speed = 1.0;               // m/s, the speed profile's plateau (0 for Lift and Rotate)
  bool stop_midway = false;              // the carry slows to a stop and goes on
  double turn = 0;                       // heading change over the carry (CarryTurn) or in place (Rotate), rad
  double tilt_pitch = 0, tilt_roll = 0;  // peak tilts about the object's z and x axes, rad
  double bob = 0;                        // amplitude of the carry height's variation, m
};

// A plan of `frames` ≥ 128 frames drawn for this object and motion type. Deterministic in the generator.
CarryPlan random_plan(const SynthObject& object, MotionType type, int64_t frames, Rng& rng);
// Throws std::invalid_argument naming the field when the plan's phases do not fit its frames or its numbers are
// out of range (speed, tilt, heights).
void check_plan(const CarryPlan& plan, const SynthObject& object);

Phase phase_at(const CarryPlan& plan, int64_t frame);
bool in_contact(const CarryPlan& plan, int64_t frame);  // grasp ≤ frame < release

// The object's trajectory (frames, 4, 4), world-from-object, row-major, float32 (the trajectory file layout).
Tensor plan_trajectory(const CarryPlan& plan, const SynthObject& object);
// The path's heading (rad) at each frame: the direction the people walk (constant while not carrying).
std::vector<double> plan_headings(const CarryPlan& plan);

}  // namespace stacom::synth
