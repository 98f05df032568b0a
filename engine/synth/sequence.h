// engine/synth/sequence.h — one procedural two-person carrying sequence: object, carry plan, trajectory, the two
// people's motion on the body model, the labels (contacts per person, hand and frame; the object's affordance;
// the motion type) and its quality figures, measured with the evaluation metrics' code (engine/metrics).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/output/motion_npz.h"
#include "engine/synth/carriers.h"
#include "engine/synth/carry_plan.h"
#include "engine/synth/objects.h"
#include "kernels/tensor.h"

namespace stacom::synth {

// The bounds a sequence must meet to be written (checked by sequence_quality).
struct QualityBounds {
  double hand_drift = 0.02;          // m: in contact frames, each palm within this of its grasp point
  double hand_penetration = 0.01;    // m: the deepest hand vertex inside the object
  double body_penetration = 0.05;    // m: the deepest other body vertex inside the object (knees, legs, torso)
  double floor_penetration = 0.01;   // m: the lowest body vertex below the floor
  double foot_sliding = 0.05;        // m/s: mean speed of planted feet
  double body_gap = 0.0;             // m: the least clearance between the two people's limbs (bones less their radii)
  double joint_acceleration = 75.0;  // m/s²: the largest acceleration of a body joint (a pop of 8 cm/frame² is more)
};

struct Quality {
  double hand_drift_max = 0, hand_drift_mean = 0;  // palm-to-grasp-point distance in contact frames, m
  double hand_penetration_max = 0;                 // m
  double body_penetration_max = 0;                 // m, the rest of the body (every vertex but the hands')
  double floor_penetration_max = 0;                // m
  double foot_sliding = 0;                         // m/s (NaN when no foot was planted twice in a row)
  double body_gap_min = 0;                         // m, clearance between the two people's limbs (< 0: overlap)
  double joint_limit_worst = 0;                    // rad beyond the anatomical limits (0: within)
  double reach_gap = 0;                            // m the arms fell short of a grasp point while holding (0: reached)
  int reach_person = 0;                            // whose
  double joint_acceleration_max = 0;  // m/s², the largest of the 22 body joints' (central second differences)
  std::string rejected;               // the first bound broken, with its figure (empty: passes)
};

struct Sequence {
  SynthObject object;
  CarryPlan plan;
  Arrangement arrangement;
  Tensor poses;  // (T, 4, 4) world-from-object
  std::array<std::array<float, 10>, 2> betas{};
  output::MotionFile motion;     // one sample, the motion.npz arrays
  std::vector<float> rotations;  // (1, 2, T, 22, 9) local rotations, as Generation::rotations
  Tensor contact_points;         // (T, 2, 2, 3) world, [person][left, right]: the gt_contact.npz layout
  Tensor contact_valid;          // (T, 2, 2) 0/1
  Quality quality;
  std::string rejected;               // why it cannot be made or fails its bounds (empty: a good sequence)
  std::vector<std::string> warnings;  // what was followed but looks wrong in a given input, one line each
};

struct SequenceOptions {
  int64_t frames = 128;
  QualityBounds bounds;
  // An unreachable grasp ends the sequence at once (a data set skips it) unless this is set: then the motion is
  // made all the same and the gap is the first bound it breaks (the baseline writes it with a warning).
  bool finish_unreachable = false;
};

// Sequence `index` of a data set drawn with `seed`: its object is catalogue_object(seed, object_index), its motion
// type, plan and people's shapes come from a generator seeded with (seed, index). Deterministic.
Sequence make_sequence(const body::BodyModel& body, const SynthObject& object, MotionType type, uint64_t seed,
                       int64_t index, const SequenceOptions& options = {});

// The people, labels and quality of a sequence whose object, poses and arrangement are set: draws each person's
// betas from `rng`, solves their motion over their contact schedule and fills motion, rotations, contacts,
// quality and `rejected` (an unreachable grasp or a broken bound). surface: of q.object.mesh.
void solve_sequence(const body::BodyModel& body, Sequence& q, const geometry::MeshDistance& surface,
                    const std::array<ContactSchedule, 2>& schedules, Rng& rng, const SequenceOptions& options);

// The anatomical limits the generator keeps to (per joint, the rotation angle from the rest pose): see
// sequence.cpp. Returns radians beyond the limits over every frame and joint (0 when within) and, if asked, the
// joint that went furthest.
double joint_limit_excess(const std::vector<float>& rotations, int64_t persons, int64_t frames,
                          int* worst_joint = nullptr);

// Per-point affordance labels for points (N, 3) of the object frame, as contact-frequency labels are made: each
// point scores the frames in which a hand held the object near it (every held frame-hand adds a Gaussian of 5 cm
// over its distance to the point), normalised so that the most-held point scores 1 (all 0 when nothing is held).
struct HeldPoint {
  Vec3 point;          // object frame
  int64_t frames = 0;  // frames a hand held it
};
Tensor contact_frequency(const Tensor& points, const std::vector<HeldPoint>& held);
// The held points of a sequence: each hand's grasp point with its contact frames.
std::vector<HeldPoint> held_points(const Sequence& sequence);

}  // namespace stacom::synth
