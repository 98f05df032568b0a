// engine/stability/motion_stage.h — the stability stage on a motion.npz (`stacom stabilize`): its samples as the
// stage's people (contacts from its contact_points / contact_valid, [left, right]), its object poses as the
// trajectory, and the refined people written back (global_orient, body_pose, transl and the joints recomputed).
// Also the readers physical_check.h shares.
#pragma once

#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "engine/body/body_model.h"
#include "engine/geometry/mesh.h"
#include "engine/output/motion_npz.h"
#include "engine/stability/stage.h"

namespace stacom::stability {

// The frames before the first invalid (padding) one.
int64_t motion_valid_frames(const output::MotionFile& motion);
// Person p of sample s at frame t: the 22 local rotations (the root's global) of global_orient and body_pose.
std::vector<Eigen::Quaterniond> motion_local_rotations(const output::MotionFile& motion, int64_t s, int64_t p,
                                                       int64_t t);
// The object's pose at frame t (the nearest rotation of its matrix: a given trajectory may be a little off
// orthonormal).
void motion_object_pose(const output::MotionFile& motion, int64_t t, Eigen::Vector3d& position,
                        Eigen::Quaterniond& orientation);

StageSample stage_sample_from_motion(const output::MotionFile& motion, int64_t s);
StageObject stage_object_from_motion(const output::MotionFile& motion, const geometry::TriMesh& mesh,
                                     double object_mass, double object_density);
// Writes the first `frames` frames of `sample` into sample s of `motion` (the joints by the body model).
void store_stage_sample(const body::BodyModel& model, const StageSample& sample, int64_t frames,
                        output::MotionFile& motion, int64_t s);

// Every sample of `motion` through the stage (and the preset's smoothing), in place. Throws
// std::invalid_argument for a motion with fewer than 2 valid frames.
StageReport stabilize_motion(const body::BodyModel& model, output::MotionFile& motion, const geometry::TriMesh& mesh,
                             double object_mass, double object_density, uint64_t seed, const StageOptions& options);

}  // namespace stacom::stability
