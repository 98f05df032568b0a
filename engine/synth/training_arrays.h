// engine/synth/training_arrays.h — one sequence of a data set in the layout of engine/synth/dataset.h (a motion.npz,
// its <id>_contact.npz and <id>_affordance.npz, and the object mesh) as the arrays the training scripts of
// tools/train/ read: the release's training-sample keys over the whole sequence (docs/TRAINING.md §1). The scripts
// cut these into 128-frame windows; everything that needs the body model or the mesh is computed here, with the
// engine's own code, so that training sees exactly the features the engine computes at inference.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "engine/body/body_model.h"
#include "engine/geometry/mesh.h"
#include "engine/metrics/evaluate.h"
#include "engine/output/motion_npz.h"
#include "kernels/tensor.h"
#include "weights_format/npy.h"

namespace stacom::synth {

// The object's surface samples with their affordance scores (<id>_affordance.npz: points, normals, sampled_scores).
struct AffordanceSamples {
  Tensor points;   // (N, 3) object frame
  Tensor normals;  // (N, 3) object frame, unit
  Tensor scores;   // (N,) in [0, 1]
};
// Reads and checks an <id>_affordance.npz (shapes agree, finite). Throws wf::FormatError naming the file and key.
AffordanceSamples read_affordance_samples(const std::string& path);

struct TrainingArrayOptions {
  int64_t bps_draws = 4;  // BPS features from independent surface samples (the release redraws them per item)
  uint64_t seed = 0;      // of those draws
};

// The arrays, every one float32 (T = the motion's frames, N surface samples, D draws, B basis points):
//   x               (T, 2, 235) raw person vectors: 6D of SMPL joints 0..23 (22, 23 identity), betas, transl,
//                   the Halpe-26 keypoints of the body model (the release's layout, features/motion_layout.h)
//   valid           (T, 2)      1 on the motion's valid frames
//   obj_pose        (T, 4, 4)   world-from-object
//   obj_surface     (N, 7)      object-frame xyz, object-frame normal, affordance score (a window's obj_points
//                               (T, N, 7) is [pose · xyz, normal, score], features::contact_object_points)
//   obj_bps         (D, B)      the object's BPS feature (geometry::object_bps) with `basis`, D draws
//   contact_points  (T, 2, 2, 3) world [person][left, right];  contact_valid (T, 2, 2) 0/1
//   contact_normals (T, 2, 2, 3) world outward normal of the mesh face nearest each contact point
// Sample 0 of `motion` is used. Throws std::invalid_argument when the parts disagree (frames, N).
std::map<std::string, wf::NpyArray> training_arrays(const output::MotionFile& motion,
                                                    const metrics::ContactLabels& contacts,
                                                    const AffordanceSamples& affordance,
                                                    const geometry::TriMesh& mesh, const body::BodyModel& body,
                                                    const body::KeypointPlan& halpe, const Tensor& basis,
                                                    const TrainingArrayOptions& options = {});

}  // namespace stacom::synth
