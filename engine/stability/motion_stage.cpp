// engine/stability/motion_stage.cpp — see motion_stage.h.
#include "engine/stability/motion_stage.h"

#include <stdexcept>

#include "engine/body/rotations.h"

namespace stacom::stability {

namespace {

Eigen::Quaterniond from_axis_angle(const float* aa) {
  float R[9];
  body::axis_angle_to_matrix(aa, R);
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M(r, c) = R[r * 3 + c];
  return Eigen::Quaterniond(M).normalized();
}

void to_axis_angle(const Eigen::Quaterniond& q, float* aa) {
  const Eigen::AngleAxisd a(q.normalized());
  const Eigen::Vector3d v = a.angle() * a.axis();
  for (int c = 0; c < 3; ++c) aa[c] = float(v[c]);
}

}  // namespace

int64_t motion_valid_frames(const output::MotionFile& motion) {
  int64_t frames = 0;
  while (frames < motion.frames && (motion.valid.empty() || motion.valid[size_t(frames)])) ++frames;
  return frames;
}

std::vector<Eigen::Quaterniond> motion_local_rotations(const output::MotionFile& motion, int64_t s, int64_t p,
                                                       int64_t t) {
  const int64_t pt = (s * output::kMotionPersons + p) * motion.frames + t;
  std::vector<Eigen::Quaterniond> local(size_t(body::kSmplxBodyJoints));
  local[0] = from_axis_angle(&motion.global_orient[size_t(pt * 3)]);
  for (size_t j = 1; j < local.size(); ++j)
    local[j] = from_axis_angle(&motion.body_pose[size_t((pt * output::kBodyPoseJoints + int64_t(j) - 1) * 3)]);
  return local;
}

void motion_object_pose(const output::MotionFile& motion, int64_t t, Eigen::Vector3d& position,
                        Eigen::Quaterniond& orientation) {
  object_pose_from_matrix(&motion.object_poses[size_t(t * 16)], position, orientation);
}

StageSample stage_sample_from_motion(const output::MotionFile& motion, int64_t s) {
  if (s < 0 || s >= motion.samples) throw std::invalid_argument("stability stage: no sample " + std::to_string(s));
  const int64_t P = output::kMotionPersons, T = motion.frames;
  StageSample sample;
  for (int64_t p = 0; p < P; ++p) {
    StagePerson& person = sample[size_t(p)];
    const float* betas = &motion.betas[size_t((s * P + p) * output::kMotionBetas)];
    person.betas.assign(betas, betas + output::kMotionBetas);
    for (int64_t t = 0; t < T; ++t) {
      person.local.push_back(motion_local_rotations(motion, s, p, t));
      const float* tr = &motion.transl[size_t(((s * P + p) * T + t) * 3)];
      person.transl.emplace_back(tr[0], tr[1], tr[2]);
      std::array<Eigen::Vector3d, 2> points;
      std::array<float, 2> valid{};
      for (int h = 0; h < 2; ++h) {
        const int64_t slot = ((s * T + t) * P + p) * output::kHands + h;
        const float* c = &motion.contact_points[size_t(slot * 3)];
        points[size_t(h)] = Eigen::Vector3d(c[0], c[1], c[2]);
        valid[size_t(h)] = motion.contact_valid[size_t(slot)];
      }
      person.contact_point.push_back(points);
      person.contact_valid.push_back(valid);
    }
    person.slot_wrist = {kLeftWrist, kRightWrist};  // motion.npz's slots are [left, right]
  }
  return sample;
}

StageObject stage_object_from_motion(const output::MotionFile& motion, const geometry::TriMesh& mesh,
                                     double object_mass, double object_density) {
  StageObject object;
  object.body = object_body(mesh, object_mass, object_density);
  for (int64_t t = 0; t < motion.frames; ++t) {
    Eigen::Vector3d p;
    Eigen::Quaterniond q;
    motion_object_pose(motion, t, p, q);
    object.position.push_back(p);
    object.orientation.push_back(q);
  }
  return object;
}

void store_stage_sample(const body::BodyModel& model, const StageSample& sample, int64_t frames,
                        output::MotionFile& motion, int64_t s) {
  const int64_t P = output::kMotionPersons, T = motion.frames, J = body::kSmplxBodyJoints;
  for (int64_t p = 0; p < P; ++p) {
    const StagePerson& person = sample[size_t(p)];
    Tensor rot({frames, J, 9}), betas({frames, output::kMotionBetas}), transl({frames, 3});
    for (int64_t t = 0; t < frames; ++t) {
      const int64_t pt = (s * P + p) * T + t;
      for (int64_t j = 0; j < J; ++j) {
        const Eigen::Quaterniond& q = person.local[size_t(t)][size_t(j)];
        float* aa = j == 0 ? &motion.global_orient[size_t(pt * 3)]
                           : &motion.body_pose[size_t((pt * output::kBodyPoseJoints + j - 1) * 3)];
        to_axis_angle(q, aa);
        body::axis_angle_to_matrix(aa, rot.data() + (t * J + j) * 9);  // the rotation motion.npz now holds
      }
      for (int c = 0; c < 3; ++c) {
        motion.transl[size_t(pt * 3 + c)] = float(person.transl[size_t(t)][c]);
        transl.at(t, c) = float(person.transl[size_t(t)][c]);
      }
      for (int64_t b = 0; b < output::kMotionBetas; ++b) betas.at(t, b) = person.betas[size_t(b)];
    }
    const body::BodyOutputs bo = body::body_forward(model, rot, betas, transl, {});
    const int64_t joints = std::min<int64_t>(bo.joints.dim(1), output::kMotionJoints);
    for (int64_t t = 0; t < frames; ++t)
      for (int64_t j = 0; j < joints; ++j)
        for (int c = 0; c < 3; ++c)
          motion.joints[size_t((((s * P + p) * T + t) * output::kMotionJoints + j) * 3 + c)] = bo.joints.at(t, j, c);
  }
}

StageReport stabilize_motion(const body::BodyModel& model, output::MotionFile& motion, const geometry::TriMesh& mesh,
                             double object_mass, double object_density, uint64_t seed, const StageOptions& options) {
  const int64_t frames = motion_valid_frames(motion);
  if (frames < 2) throw std::invalid_argument("stability stage: the motion needs at least 2 valid frames");
  const StageObject object = stage_object_from_motion(motion, mesh, object_mass, object_density);
  std::vector<StageSample> samples;
  for (int64_t s = 0; s < motion.samples; ++s) samples.push_back(stage_sample_from_motion(motion, s));
  StageReport report = run_stability_stage(model, samples, object, frames, seed, 0, options);
  for (int64_t s = 0; s < motion.samples; ++s) {
    smooth_joints(samples[size_t(s)], frames, options.smoothing_sigma);
    store_stage_sample(model, samples[size_t(s)], frames, motion, s);
  }
  return report;
}

}  // namespace stacom::stability
