// engine/metrics/evaluate.h — evaluation of a generated motion.npz against a ground truth: poses the bodies
// with a body model, calls the metric functions of metrics.h and collects the numbers with the reasons of
// every metric that could not be computed. `stacom eval` is a thin user of evaluate(); so is a C++ caller.
//
// What each metric needs (beyond the generated motion and a body model):
//   contact accuracy / precision / recall / F1: the object mesh and ground-truth contacts (a ground-truth
//     motion.npz's contact_valid, or the release's gt_contact.npz);
//   penetration: the object mesh;  IDF: the object mesh and ground-truth bodies (a motion.npz);
//   hand drift: planned contacts in the generated file (contact_valid = 1 somewhere);
//   foot sliding, window joins (a motion whose meta records windows): nothing more;  diversity: at least 2 samples;  FID: a feature extractor (frechet.h, the shipped
//     one is motion_features.h) and reference motions, with at least 2 feature vectors on each side.
// Frames: metrics of the generated motion alone use its valid frames; metrics that compare with the ground
// truth use the frames both have (the shorter length when they differ) and are valid in both.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/geometry/mesh.h"
#include "engine/metrics/frechet.h"
#include "engine/metrics/metrics.h"
#include "engine/output/motion_npz.h"

namespace stacom::metrics {

// The release's gt_contact.npz: points (T, 2, 2, 3) float world [frame, person, hand, xyz] and
// valid (T, 2, 2) in {0, 1}, hands [left, right] (../shared/data/README.md).
struct ContactLabels {
  int64_t frames = 0;
  std::vector<float> points;   // points: (T, P, 2, 3) world metres
  std::vector<uint8_t> valid;  // valid: (T, P, 2) 0/1
};
// Reads and validates the keys, dtypes (float32/float64), shapes, finiteness and the 0/1 values.
// Throws wf::FormatError "<path>: <key>: <problem>".
ContactLabels read_gt_contact_npz(const std::string& path);
// True when the archive holds "points" and "valid" and no "global_orient" (so it is not a motion.npz).
bool looks_like_gt_contact_npz(const std::string& path);

struct EvalInputs {
  const output::MotionFile* generated = nullptr;  // required
  const output::MotionFile* truth = nullptr;      // ground truth in the motion.npz layout (sample 0 is used)
  const ContactLabels* truth_contacts = nullptr;  // or ground-truth contacts only
  const geometry::TriMesh* object = nullptr;      // the object in its own frame, metres
  const body::BodyModel* body = nullptr;          // required: poses the vertices (hands, feet, whole body)
  // FID (frechet.h): the extractor, the reference motions, and generated motions pooled with `generated`'s
  // samples (every sample of every file is one feature vector; each side needs at least 2).
  const MotionFeatureExtractor* features = nullptr;
  std::vector<const output::MotionFile*> fid_reference;
  std::vector<const output::MotionFile*> fid_generated;
};

struct EvalOptions {
  double contact_distance = kContactDistance;
  double deep_penetration = kDeepPenetration;
  FootSlidingOptions foot;
  uint64_t keypoint_seed = 0;          // the IDF object keypoints' surface sample
  int64_t diversity_joints = 22;       // the body joints the networks predict (root + 21)
  double joints_mismatch_note = 0.01;  // note when the file's joints differ from the body model's by more (m)
};

struct MetricValue {
  std::string key;     // stable name for JSON: contact_accuracy, penetration_depth, idf, ...
  std::string label;   // for the table
  double value = 0;    // NaN when undefined (the detail says why)
  std::string unit;    // "", "m", "m²", "m/s", "share"
  std::string detail;  // what was counted
};
struct SkippedMetric {
  std::string metric;  // the key (or family) skipped
  std::string reason;  // which input is missing
};

struct EvalReport {
  int64_t samples = 0, frames = 0, valid_frames = 0;  // of the generated motion
  int64_t compared_frames = 0;                        // frames also in the ground truth and valid in both
  std::vector<MetricValue> values;
  std::vector<SkippedMetric> skipped;
  std::vector<std::string> notes;  // things a user should know (frame counts differ, joints disagree, ...)
  ContactCounts contact;           // pooled over samples, persons, hands (when computed)
  PenetrationStats penetration;    // pooled over samples (when computed)
  std::vector<JoinMeasure> joins;  // a long trajectory's window joins (its meta records windows), in order

  const MetricValue* find(const std::string& key) const;  // nullptr when not computed
};

// Throws std::invalid_argument when a required input is missing or the ground truth's persons/frames are
// unusable; every merely missing optional input becomes a SkippedMetric instead.
EvalReport evaluate(const EvalInputs& inputs, const EvalOptions& options = {});

// One sample's bodies posed with the model: vertices (T, P, V, 3) and joints (T, P, J, 3), frame-major so a
// frame's persons are contiguous. Betas: the first min(10, model betas) of the file's.
struct PosedSample {
  int64_t frames = 0, persons = 0, vertices_per_body = 0, joints_per_body = 0;
  std::vector<float> vertices;  // (T, P, V, 3)
  std::vector<float> joints;    // (T, P, J, 3)
};
PosedSample pose_sample(const body::BodyModel& model, const output::MotionFile& motion, int64_t sample);

}  // namespace stacom::metrics
