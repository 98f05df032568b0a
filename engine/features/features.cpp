// engine/features/features.cpp — 235-d person vectors, object features, windows and the hand-order mapping
// (see features.h; facts from docs/RELEASE_NETWORKS.md §1.2, §1.3, §1.5, §3, §5).
#include "engine/features/features.h"

#include <stdexcept>
#include <string>

#include "engine/body/rotations.h"

namespace stacom::features {
namespace {

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

void check_stats(const Tensor& x, const Tensor& mean, const Tensor& std, const char* what) {
  require(x.is_contiguous() && x.ndim() >= 1 && x.dim(-1) == kFeatureDim,
          std::string(what) + ": x must be contiguous (…, 235), got " + x.shape().str());
  require(mean.numel() == kFeatureDim && std.numel() == kFeatureDim,
          std::string(what) + ": global_mean/global_std must hold 235 values");
}

}  // namespace

void normalise(Tensor& x, const Tensor& mean, const Tensor& std) {
  check_stats(x, mean, std, "normalise");
  const Tensor m = mean.contiguous(), s = std.contiguous();
  const int64_t rows = x.numel() / kFeatureDim;
  float* p = x.data();  // x: (rows, F)
  for (int64_t r = 0; r < rows; ++r)
    for (int f = 0; f < kFeatureDim; ++f) p[r * kFeatureDim + f] = (p[r * kFeatureDim + f] - m.data()[f]) / s.data()[f];
}

void denormalise(Tensor& x, const Tensor& mean, const Tensor& std) {
  check_stats(x, mean, std, "denormalise");
  const Tensor m = mean.contiguous(), s = std.contiguous();
  const int64_t rows = x.numel() / kFeatureDim;
  float* p = x.data();  // x: (rows, F); the release computes x·std + mean (§1.5 "Return")
  for (int64_t r = 0; r < rows; ++r)
    for (int f = 0; f < kFeatureDim; ++f) p[r * kFeatureDim + f] = p[r * kFeatureDim + f] * s.data()[f] + m.data()[f];
}

PersonParams decode_person(const Tensor& x_in) {
  require(x_in.ndim() == 2 && x_in.dim(1) == kFeatureDim,
          "decode_person: x must be (T, 235), got " + x_in.shape().str());
  const Tensor x = x_in.contiguous();
  const int64_t T = x.dim(0);
  PersonParams out;
  out.pose_axis_angle = Tensor({T, kPoseJoints, 3});  // (T, 24, 3)
  out.rotations = Tensor({T, kPoseJoints, 9});        // (T, 24, 9)
  out.betas = Tensor({T, kNumBetas});                 // (T, 10)
  out.transl = Tensor({T, 3});                        // (T, 3)
  out.halpe = Tensor({T, kHalpeKeypoints, 3});        // (T, 26, 3)
  for (int64_t t = 0; t < T; ++t) {
    const float* row = x.data() + t * kFeatureDim;
    for (int j = 0; j < kPoseJoints; ++j) {
      float* R = out.rotations.data() + (t * kPoseJoints + j) * 9;
      body::rot6d_to_matrix(row + j * 6, R);
      body::matrix_to_axis_angle(R, out.pose_axis_angle.data() + (t * kPoseJoints + j) * 3);
    }
    for (int b = 0; b < kNumBetas; ++b) out.betas.data()[t * kNumBetas + b] = row[kBetasBegin + b];
    for (int c = 0; c < 3; ++c) out.transl.data()[t * 3 + c] = row[kTranslBegin + c];
    for (int k = 0; k < kHalpeKeypoints * 3; ++k) out.halpe.data()[t * kHalpeKeypoints * 3 + k] = row[kHalpeBegin + k];
  }
  return out;
}

Tensor encode_person(const Tensor& rotations_in, const Tensor& betas_in, const Tensor& transl_in,
                     const Tensor& halpe_in) {
  require(rotations_in.ndim() == 3 && rotations_in.dim(1) == kPoseJoints && rotations_in.dim(2) == 9,
          "encode_person: rotations must be (T, 24, 9), got " + rotations_in.shape().str());
  const int64_t T = rotations_in.dim(0);
  require(transl_in.ndim() == 2 && transl_in.dim(0) == T && transl_in.dim(1) == 3,
          "encode_person: transl must be (T, 3), got " + transl_in.shape().str());
  require(betas_in.empty() || (betas_in.ndim() == 2 && betas_in.dim(0) == T && betas_in.dim(1) == kNumBetas),
          "encode_person: betas must be (T, 10) or empty, got " + betas_in.shape().str());
  require(halpe_in.empty() || (halpe_in.numel() == T * kHalpeKeypoints * 3 && halpe_in.dim(0) == T),
          "encode_person: halpe must be (T, 26, 3) or empty, got " + halpe_in.shape().str());
  const Tensor rot = rotations_in.contiguous(), transl = transl_in.contiguous();
  const Tensor betas = betas_in.empty() ? Tensor() : betas_in.contiguous();
  const Tensor halpe = halpe_in.empty() ? Tensor() : halpe_in.contiguous();
  Tensor x({T, kFeatureDim});  // x: (T, F)
  for (int64_t t = 0; t < T; ++t) {
    float* row = x.data() + t * kFeatureDim;
    for (int j = 0; j < kPoseJoints; ++j) body::matrix_to_rot6d(rot.data() + (t * kPoseJoints + j) * 9, row + j * 6);
    if (!betas.empty())
      for (int b = 0; b < kNumBetas; ++b) row[kBetasBegin + b] = betas.data()[t * kNumBetas + b];
    for (int c = 0; c < 3; ++c) row[kTranslBegin + c] = transl.data()[t * 3 + c];
    if (!halpe.empty())
      for (int k = 0; k < kHalpeKeypoints * 3; ++k) row[kHalpeBegin + k] = halpe.data()[t * kHalpeKeypoints * 3 + k];
  }
  return x;
}

Tensor object_pose12(const Tensor& obj_pose_in) {
  require(obj_pose_in.ndim() == 3 && obj_pose_in.dim(1) == 4 && obj_pose_in.dim(2) == 4,
          "object_pose12: obj_pose must be (T, 4, 4), got " + obj_pose_in.shape().str());
  const Tensor m = obj_pose_in.contiguous();
  const int64_t T = m.dim(0);
  Tensor out({T, 12});  // out: (T, 12)
  for (int64_t t = 0; t < T; ++t) {
    const float* M = m.data() + t * 16;
    float* o = out.data() + t * 12;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) o[r * 3 + c] = M[r * 4 + c];
    for (int r = 0; r < 3; ++r) o[9 + r] = M[r * 4 + 3];
  }
  return out;
}

Tensor tile_bps(const Tensor& bps_in, int64_t frames) {
  require(bps_in.ndim() == 1 || (bps_in.ndim() == 2 && bps_in.dim(0) == 1),
          "tile_bps: bps must be (D,) or (1, D), got " + bps_in.shape().str());
  require(frames >= 1, "tile_bps: frames must be >= 1");
  const Tensor bps = bps_in.contiguous();
  const int64_t D = bps.numel();
  Tensor out({frames, D});  // out: (T, D)
  for (int64_t t = 0; t < frames; ++t)
    for (int64_t d = 0; d < D; ++d) out.data()[t * D + d] = bps.data()[d];
  return out;
}

Tensor contact_object_points(const Tensor& obj_pose_in, const Tensor& points_in, const Tensor& normals_in,
                             const Tensor& affordance_in) {
  require(obj_pose_in.ndim() == 3 && obj_pose_in.dim(1) == 4 && obj_pose_in.dim(2) == 4,
          "contact_object_points: obj_pose must be (T, 4, 4), got " + obj_pose_in.shape().str());
  require(points_in.ndim() == 2 && points_in.dim(1) == 3,
          "contact_object_points: surface_points must be (N, 3), got " + points_in.shape().str());
  const int64_t N = points_in.dim(0), T = obj_pose_in.dim(0);
  require(normals_in.shape() == points_in.shape(),
          "contact_object_points: surface_normals must be (N, 3) like the points, got " + normals_in.shape().str());
  require(affordance_in.numel() == N, "contact_object_points: affordance must hold N = " + std::to_string(N) +
                                          " scores, got " + affordance_in.shape().str());
  const Tensor M = obj_pose_in.contiguous(), p = points_in.contiguous(), n = normals_in.contiguous(),
               a = affordance_in.contiguous();
  Tensor out({T, N, 7});  // out: (T, N, 7)
#pragma omp parallel for schedule(static)
  for (int64_t t = 0; t < T; ++t) {
    const float* m = M.data() + t * 16;
    for (int64_t i = 0; i < N; ++i) {
      const float* q = p.data() + i * 3;
      float* o = out.data() + (t * N + i) * 7;
      // world = (M @ [p; 1])[:3], summed in the order of the matmul's row.
      for (int r = 0; r < 3; ++r) o[r] = m[r * 4 + 0] * q[0] + m[r * 4 + 1] * q[1] + m[r * 4 + 2] * q[2] + m[r * 4 + 3];
      for (int c = 0; c < 3; ++c) o[3 + c] = n.data()[i * 3 + c];
      o[6] = a.data()[i];
    }
  }
  return out;
}

ContactInputs make_contact_inputs(const Tensor& points_in, const Tensor& valid_in,
                                  const std::vector<uint8_t>& frame_valid, float threshold) {
  require(points_in.ndim() == 4 && points_in.dim(1) == 2 && points_in.dim(2) == 2 && points_in.dim(3) == 3,
          "contact inputs: contact_points must be (T, 2, 2, 3), got " + points_in.shape().str());
  const int64_t T = points_in.dim(0);
  require(valid_in.ndim() == 3 && valid_in.dim(0) == T && valid_in.dim(1) == 2 && valid_in.dim(2) == 2,
          "contact inputs: contact_valid must be (T, 2, 2) with the points' T, got " + valid_in.shape().str());
  require(frame_valid.empty() || static_cast<int64_t>(frame_valid.size()) == T,
          "contact inputs: the frame mask must have T = " + std::to_string(T) + " entries");
  ContactInputs out;
  out.points = points_in.clone();
  out.valid = valid_in.clone();
  out.normals = Tensor({T, 2, 2, 3});  // zeros, as the release's _build_batch
  float* v = out.valid.data();         // v: (T, P, 2)
  for (int64_t t = 0; t < T; ++t)
    for (int k = 0; k < 4; ++k) {
      float& w = v[t * 4 + k];
      if (threshold >= 0.f) w = w > threshold ? 1.f : 0.f;
      if (!frame_valid.empty() && !frame_valid[t]) w = 0.f;
    }
  return out;
}

int64_t ObjectWindow::real_frames() const {
  int64_t n = 0;
  for (uint8_t v : valid) n += v ? 1 : 0;
  return n;
}

ObjectWindow object_window(const Tensor& poses_in, const std::vector<uint8_t>& frame_valid, int64_t begin,
                           int64_t length) {
  require(poses_in.ndim() == 3 && poses_in.dim(1) == 4 && poses_in.dim(2) == 4,
          "object window: poses must be (T, 4, 4), got " + poses_in.shape().str());
  require(begin >= 0, "object window: begin must be >= 0");
  require(length >= 1, "object window: length must be >= 1");
  const int64_t T = poses_in.dim(0);
  require(frame_valid.empty() || static_cast<int64_t>(frame_valid.size()) == T,
          "object window: the frame mask must have T = " + std::to_string(T) + " entries");
  const Tensor poses = poses_in.contiguous();
  ObjectWindow w;
  w.obj_pose = Tensor({length, 4, 4});  // zeros: the release pads with all-zero matrices
  w.valid.assign(static_cast<size_t>(length), 0);
  w.begin = begin;
  w.source_frames = T;
  for (int64_t i = 0; i < length; ++i) {
    const int64_t src = begin + i;
    if (src >= T) break;  // beyond the source: padding (trimming keeps only [begin, begin + length))
    for (int k = 0; k < 16; ++k) w.obj_pose.data()[i * 16 + k] = poses.data()[src * 16 + k];
    w.valid[i] = frame_valid.empty() ? 1 : frame_valid[src];
  }
  return w;
}

int halpe_keypoint_for_slot(int slot, HandOrder order) {
  require(slot == 0 || slot == 1, "hand slot must be 0 (left) or 1 (right)");
  // Storage: [left, right] = [Halpe 9, Halpe 10]. Release guidance: slot 0 → Halpe 10 (§7.10).
  if (order == HandOrder::Release) return slot == 0 ? kHalpeRightWrist : kHalpeLeftWrist;
  return slot == 0 ? kHalpeLeftWrist : kHalpeRightWrist;
}

std::vector<uint8_t> contact_gradient_mask() {
  std::vector<uint8_t> keep(kFeatureDim, 0);
  keep[0] = keep[1] = 1;  // root 6D dims 0, 1 only
  for (int j : {3, 6, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21, 22, 23})
    for (int k = 0; k < 6; ++k) keep[j * 6 + k] = 1;
  keep[kTranslBegin] = keep[kTranslBegin + 1] = 1;  // transl x, y (z, betas and Halpe are zeroed)
  return keep;
}

}  // namespace stacom::features
