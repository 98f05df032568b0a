// engine/metrics/metrics.h — the evaluation metrics of docs/ARCHITECTURE.md §5b as plain functions over arrays:
// hand–object contact (accuracy, precision, recall, F1), penetration, the interaction distance field (IDF),
// hand drift, foot sliding and diversity. `stacom eval` (tools/cli/eval.cpp, through evaluate.h) poses the
// bodies and calls these; the Fréchet distance for FID is in frechet.h.
//
// Conventions shared by every function here:
//   - points are float32 world coordinates in metres, laid out (T, N, 3): frame-major, N points a frame;
//   - object_poses: (T, 4, 4) row-major world-from-object matrices, as motion.npz and trajectories store them;
//   - valid: (T,) 0/1, the motion's frame validity. An invalid (padded) frame is never read: its points, poses
//     and labels may hold anything (zeros, garbage) and no metric changes;
//   - results are accumulators (a sum and a count, or confusion counts) so that the caller pools samples,
//     persons and hands by calling again with the same accumulator. An empty accumulator's mean is NaN:
//     "nothing to average" is reported as such, never as 0.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/mesh_distance.h"

namespace stacom::metrics {

// The thresholds of docs/ARCHITECTURE.md §5b.
inline constexpr double kContactDistance = 0.05;    // a hand vertex within 5 cm of the surface: contact
inline constexpr double kDeepPenetration = 0.04;    // a frame with a vertex deeper than 4 cm
inline constexpr double kFootFloorDistance = 0.02;  // a foot within 2 cm of the floor is planted
inline constexpr double kFramesPerSecond = 30.0;

// sum / count over the elements added; NaN when nothing was added.
struct MeanAccumulator {
  double sum = 0;
  int64_t count = 0;
  void add(double v) { sum += v, ++count; }
  void merge(const MeanAccumulator& o) { sum += o.sum, count += o.count; }
  double mean() const;
};

// ---------------------------------------------------------------------------------------------
// Body regions: vertices whose largest skinning weight belongs to a set of joints (the first such joint
// on ties). The §5b hand is the wrist and its fingers; the foot is the ankle and the foot (toe) joint.
std::vector<int32_t> vertices_of_joints(const body::BodyModel& model, const std::vector<int>& joints);
std::vector<int> hand_joints(int hand);  // hand 0 left: {20, 25..39}; 1 right: {21, 40..54} (SMPL-X order)
std::vector<int> foot_joints(int foot);  // 0 left: {7, 10}; 1 right: {8, 11}

// p_object = Rᵀ·(p_world − t) for a rigid world-from-object pose (16 floats, row-major).
geometry::Vec3 world_to_object(const float* pose, const geometry::Vec3& p_world);
geometry::Vec3 object_to_world(const float* pose, const geometry::Vec3& p_object);

// ---------------------------------------------------------------------------------------------
// Contact. A hand touches the object in a frame when any of its vertices lies within `threshold` of the
// object's surface (unsigned distance, so a vertex inside the object also counts when it is within
// `threshold` of the surface; deeper ones are penetration, not contact).
// points: (T, N, 3) one hand's vertices; returns (T,) 0/1, 0 on invalid frames.
std::vector<uint8_t> surface_contact(const geometry::MeshDistance& object, const float* object_poses,
                                     const float* points, int64_t frames, int64_t n, const uint8_t* valid,
                                     double threshold = kContactDistance);

// Binary agreement of predicted and ground-truth contact per frame and hand.
struct ContactCounts {
  int64_t true_positive = 0, false_positive = 0, true_negative = 0, false_negative = 0;
  int64_t total() const { return true_positive + false_positive + true_negative + false_negative; }
  double accuracy() const;   // (TP + TN) / all
  double precision() const;  // TP / (TP + FP); NaN when nothing was predicted in contact
  double recall() const;     // TP / (TP + FN); NaN when the ground truth has no contact
  double f1() const;         // 2·TP / (2·TP + FP + FN) (= 2·P·R / (P + R)); NaN when TP + FP + FN = 0
};
// predicted, truth: (T,) 0/1 for one hand; only valid frames are counted.
void count_contacts(const uint8_t* predicted, const uint8_t* truth, const uint8_t* valid, int64_t frames,
                    ContactCounts& counts);

// ---------------------------------------------------------------------------------------------
// Penetration. A vertex is inside the object when the generalised winding number says so (≥ 0.5,
// mesh_distance.h: works on open meshes such as box001); its depth is its distance to the surface.
//   mean depth: the mean depth over the vertices inside (0 inside vertices → NaN);
//   deep-frame share: the share of valid frames with at least one vertex deeper than `deep_threshold`.
struct PenetrationStats {
  MeanAccumulator depth;            // over inside vertices, metres
  double max_depth = 0;             // metres
  int64_t frames = 0;               // valid frames seen
  int64_t deep_frames = 0;          // frames with a vertex deeper than the threshold
  int64_t vertices_seen = 0;        // every vertex tested
  double deep_frame_share() const;  // deep_frames / frames (NaN when no frame)
};
// vertices: (T, N, 3) every body vertex of the frame (all persons together, so that a frame counts once).
void add_penetration(const geometry::MeshDistance& object, const float* object_poses, const float* vertices,
                     int64_t frames, int64_t n, const uint8_t* valid, PenetrationStats& stats,
                     double deep_threshold = kDeepPenetration);

// ---------------------------------------------------------------------------------------------
// Interaction distance field (IDF). For one person and frame, the 8 × 24 matrix of Euclidean distances
// between the upper-limb points (SMPL-X joints 16–21: shoulders, elbows, wrists; then the left and the
// right hand centroid) and the object keypoints posed in the world. The metric is the mean squared
// difference of the generated and ground-truth matrices over valid frames (m²).
inline constexpr int kUpperLimbPoints = 8;
inline constexpr int kObjectKeypoints = 24;
inline constexpr int kObjectFpsKeypoints = 16;
// The 24 object-frame keypoints: the 8 corners of the axis-aligned box of the mesh's vertices (x fastest:
// corner i takes hi on axis a when bit a of i is set), then 16 farthest-point samples of a seeded
// area-uniform surface sample of `pool` points (geometry/sampling.h), starting from its first point.
std::vector<geometry::Vec3> object_keypoints(const geometry::TriMesh& mesh, uint64_t seed = 0, int64_t pool = 4096);
// limb_points: (T, 8, 3) world; keypoints: (24) object frame → field: (T, 8, 24) metres (invalid frames: 0).
std::vector<float> interaction_distance_field(const float* limb_points, const std::vector<geometry::Vec3>& keypoints,
                                              const float* object_poses, int64_t frames, const uint8_t* valid);
// Adds (a − b)² for every entry of every valid frame; a, b: (T, 8, 24).
void add_field_error(const float* a, const float* b, int64_t frames, const uint8_t* valid, MeanAccumulator& out);

// ---------------------------------------------------------------------------------------------
// Hand drift: for each valid frame where the hand is meant to be in contact (in_contact = 1), the distance
// from its contact point to the nearest vertex of the hand (0 when the hand touches the point), metres.
// hand_points: (T, N, 3); contact_points: (T, 3); in_contact: (T,) 0/1.
void add_hand_drift(const float* hand_points, int64_t frames, int64_t n, const float* contact_points,
                    const uint8_t* in_contact, const uint8_t* valid, MeanAccumulator& out);

// ---------------------------------------------------------------------------------------------
// Foot sliding: the mean horizontal speed of a planted foot. For each pair of consecutive valid frames
// (t, t + 1) in which the foot's lowest vertex is within `floor_distance` of the floor (world Y up,
// floor at y = floor_height) in both frames, the speed is the mean horizontal (XZ) displacement, times
// the frame rate, of the foot's vertices that are within `floor_distance` of the floor at t (the sole on
// the ground; a heel lifting while the toes stay put does not count as sliding). m/s.
struct FootSlidingOptions {
  double floor_height = 0.0;
  double floor_distance = kFootFloorDistance;
  double fps = kFramesPerSecond;
};
// foot_points: (T, N, 3) one foot's vertices.
void add_foot_sliding(const float* foot_points, int64_t frames, int64_t n, const uint8_t* valid, MeanAccumulator& out,
                      const FootSlidingOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Diversity over a batch: the mean over sample pairs i < j of the mean joint distance
// d(i, j) = mean over valid frames, persons and the first `joints_used` joints of ‖x_i − x_j‖ (metres).
// joints: (S, P, T, J, 3) as motion.npz stores them. NaN for fewer than 2 samples.
double diversity(const float* joints, int64_t samples, int64_t persons, int64_t frames, int64_t joints_per_body,
                 const uint8_t* valid, int64_t joints_used);

// ---------------------------------------------------------------------------------------------
// Joins of a motion generated as overlapping windows: how visible each one is. Per frame t, the position change
// d_t = mean over persons and the first `joints_used` joints of ‖x_t − x_{t−1}‖ and the velocity change
// a_t = mean ‖x_{t+1} − 2x_t + x_{t−1}‖ (valid frames only). A join's transition is the n frames [first, last]
// where the output passes from the previous window's motion to the next one's (JoinSpan). Its position ratio is
// the largest d_t over the transition divided by the median, over every stretch of n consecutive frames inside
// the two windows it joins (outside every transition), of that stretch's largest d_t — the motion around the join,
// in the same phase of the carry, not a slower approach elsewhere; the velocity ratio the same with a_t over
// [first − 1, last]. So ≈ 1 means the join cannot be told from any other stretch of the motion (a plain "largest
// over the transition / median frame" would read a motion's own variation as a seam: the procedural ground truth
// scores 3.8 on velocity that way with no join at all). Per sample; the ratios returned are the largest over
// samples. joints: (S, P, T, J, 3) as motion.npz stores them.
struct JoinSpan {
  int64_t first = 0, last = 0;  // frames: the first not held exactly to the previous window, the first it no longer covers
  // The frames of the two windows it joins, where its reference stretches are taken ([0, T) when both are 0).
  int64_t context_begin = 0, context_end = 0;
};
struct JoinMeasure {
  JoinSpan span;
  double position_ratio = 0, velocity_ratio = 0;  // NaN when the frames do not allow it
};
std::vector<JoinMeasure> join_ratios(const float* joints, int64_t samples, int64_t persons, int64_t frames,
                                     int64_t joints_per_body, const uint8_t* valid, int64_t joints_used,
                                     const std::vector<JoinSpan>& joins);
// The joins of the windows a generation records (motion.npz meta "windows": starts, length, overlap, held): for
// window w ≥ 1, first = start_w + shared_w − (overlap − held), last = start_{w−1} + length, shared_w the frames
// the two windows share; the context is [start_{w−1}, start_w + length). Empty when the record has no windows. Throws std::invalid_argument for a malformed record.
std::vector<JoinSpan> window_joins(const std::string& meta_json, int64_t frames);

}  // namespace stacom::metrics
