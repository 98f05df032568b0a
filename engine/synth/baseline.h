// engine/synth/baseline.h — the procedural baseline: two people carrying a given object along a given trajectory
// (`stacom synth --obj-mesh M --obj-traj T [--contacts-file C]`), made by the generator of sequence.h, so that
// `stacom eval` can rank it beside the networks.
//
// How the given input maps onto the generator:
//   - the reference frame is the first frame a hand holds the object (the contacts file's, else the first frame
//     the object is lifted or moved); the object's orientation there fixes "up" for choosing grasps;
//   - the carrying axis (the generator's object x) is the horizontal direction from person 1's hands to person
//     0's in the contacts file, else the object's longer horizontal side; the generator runs in that canonical
//     frame and every output is in the world, with the given mesh and poses;
//   - hands: the contacts file's points, averaged in the object frame over the frames each hand holds, moved onto
//     the surface, and its validity flags as the schedule; without a file, the generator's grasps and one hold
//     from 8 frames before the object leaves its rest until 8 frames after it comes to rest (both people).
#pragma once

#include <cstdint>
#include <string>

#include "engine/synth/sequence.h"

namespace stacom::synth {

struct BaselineInput {
  std::string name = "object";
  geometry::TriMesh mesh;  // object frame, metres
  Tensor poses;            // poses: (T, 4, 4) world-from-object, rotations orthonormal (geometry/trajectory.h)
  Tensor contact_points;   // contact_points: (T, 2, 2, 3) world [person][left, right], or empty
  Tensor contact_valid;    // contact_valid: (T, 2, 2) in [0, 1] (held: > 0.5), or empty
};

// The limits of a trajectory two people can follow, over any 0.5 s (a jump of a frame or two is a warning).
inline constexpr double kMaxGivenSpeed = 3.0;          // m/s, the object's speed
inline constexpr double kMaxGivenTurnRate = 3.141593;  // rad/s, its rotation
inline constexpr double kMaxHoldHeight = 2.0;          // m, the object's centre above the floor while held

// Throws InputError naming the problem when the input cannot be carried at all: fewer than 2 frames, a
// non-finite value, a trajectory faster than the limits above (over any 0.5 s) or held out of reach, contacts of another length,
// no frame where a hand holds the object, or a person who never holds it. Otherwise returns the sequence; its
// `rejected` says why when the generator cannot meet the quality bounds (an unreachable grasp, no graspable side).
// Sequence::poses and object.mesh are in the canonical frame; motion.object_poses are the given poses.
Sequence baseline_sequence(const body::BodyModel& body, const BaselineInput& input, uint64_t seed,
                           const SequenceOptions& options = {});

}  // namespace stacom::synth
