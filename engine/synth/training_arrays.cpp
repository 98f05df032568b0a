// engine/synth/training_arrays.cpp — a data set sequence as the training scripts' arrays (training_arrays.h).
#include "engine/synth/training_arrays.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/body/rotations.h"
#include "engine/features/features.h"
#include "engine/geometry/bps.h"
#include "engine/geometry/mesh_distance.h"
#include "engine/random.h"
#include "weights_format/manifest.h"

namespace stacom::synth {

AffordanceSamples read_affordance_samples(const std::string& path) {
  const wf::NpzReader npz(path);
  AffordanceSamples a;
  a.points = npz.read("points").to_tensor(path, "points");
  a.normals = npz.read("normals").to_tensor(path, "normals");
  a.scores = npz.read("sampled_scores").to_tensor(path, "sampled_scores");
  if (a.points.ndim() != 2 || a.points.dim(1) != 3 || a.points.dim(0) < 1)
    throw wf::FormatError(path, "points", "expected (N, 3), got " + a.points.shape().str());
  if (a.normals.shape() != a.points.shape())
    throw wf::FormatError(path, "normals", "expected " + a.points.shape().str() + ", got " + a.normals.shape().str());
  if (a.scores.ndim() != 1 || a.scores.dim(0) != a.points.dim(0))
    throw wf::FormatError(path, "sampled_scores",
                          "expected (" + std::to_string(a.points.dim(0)) + ",), got " + a.scores.shape().str());
  for (const auto& [t, key] : {std::pair{&a.points, "points"}, std::pair{&a.normals, "normals"},
                               std::pair{&a.scores, "sampled_scores"}})
    for (int64_t i = 0; i < t->numel(); ++i)
      if (!std::isfinite(t->data()[i])) throw wf::FormatError(path, key, "holds a NaN or an infinity");
  return a;
}

std::map<std::string, wf::NpyArray> training_arrays(const output::MotionFile& motion,
                                                    const metrics::ContactLabels& contacts,
                                                    const AffordanceSamples& affordance,
                                                    const geometry::TriMesh& mesh, const body::BodyModel& body,
                                                    const body::KeypointPlan& halpe, const Tensor& basis,
                                                    const TrainingArrayOptions& options) {
  const int64_t T = motion.frames, P = features::kPersons, F = features::kFeatureDim;
  if (contacts.frames != T)
    throw std::invalid_argument("the contacts have " + std::to_string(contacts.frames) + " frames, the motion " +
                                std::to_string(T));
  if (options.bps_draws < 1) throw std::invalid_argument("bps_draws must be at least 1");
  const int64_t J = features::kPoseJoints;

  // Person vectors: sample 0, person p; SMPL joints 22 and 23 stay identity (the release's layout).
  std::vector<float> x(size_t(T * P * F));
  for (int64_t p = 0; p < P; ++p) {
    Tensor rotations({T, J, 9}), betas({T, 10}), transl({T, 3});
    for (int64_t t = 0; t < T; ++t) {
      for (int64_t j = 0; j < J; ++j) {
        float aa[3] = {0, 0, 0};
        const float* src = j == 0 ? &motion.global_orient[size_t((p * T + t) * 3)]
                           : j <= 21 ? &motion.body_pose[size_t(((p * T + t) * 21 + (j - 1)) * 3)]
                                     : aa;
        body::axis_angle_to_matrix(src, rotations.data() + (t * J + j) * 9);
      }
      for (int k = 0; k < 10; ++k) betas.at(t, k) = motion.betas[size_t(p * 10 + k)];
      for (int k = 0; k < 3; ++k) transl.at(t, k) = motion.transl[size_t((p * T + t) * 3 + k)];
    }
    body::BodyRequest request;
    request.keypoints = &halpe;
    const Tensor body_rotations = rotations.slice(1, 0, features::kBodyJointsUsed).contiguous();
    const body::BodyOutputs out = body::body_forward(body, body_rotations, betas, transl, request);
    const Tensor person = features::encode_person(rotations, betas, transl, out.keypoints);
    for (int64_t t = 0; t < T; ++t)
      for (int64_t i = 0; i < F; ++i) x[size_t((t * P + p) * F + i)] = person.at(t, i);
  }

  std::vector<float> valid(size_t(T * P));
  for (int64_t t = 0; t < T; ++t)
    for (int64_t p = 0; p < P; ++p) valid[size_t(t * P + p)] = motion.valid[size_t(t)] ? 1.f : 0.f;

  const int64_t N = affordance.points.dim(0);
  std::vector<float> surface(size_t(N * 7));
  for (int64_t n = 0; n < N; ++n) {
    for (int k = 0; k < 3; ++k) {
      surface[size_t(n * 7 + k)] = affordance.points.at(n, k);
      surface[size_t(n * 7 + 3 + k)] = affordance.normals.at(n, k);
    }
    surface[size_t(n * 7 + 6)] = affordance.scores.at(n);
  }

  const int64_t B = basis.dim(0);
  std::vector<float> bps(size_t(options.bps_draws * B));
  for (int64_t d = 0; d < options.bps_draws; ++d) {
    Rng rng(options.seed, uint64_t(d));
    const Tensor feature = geometry::object_bps(mesh, basis, rng);
    for (int64_t b = 0; b < B; ++b) bps[size_t(d * B + b)] = feature.at(b);
  }

  // Contact normals: the nearest face's outward normal, turned into the world by the object's rotation.
  const geometry::MeshDistance distance(mesh);
  std::vector<float> normals(size_t(T * P * 2 * 3), 0.f);
  std::vector<float> contact_valid(size_t(T * P * 2));
  for (int64_t t = 0; t < T; ++t) {
    const float* M = &motion.object_poses[size_t(t * 16)];
    for (int64_t h = 0; h < P * 2; ++h) {
      contact_valid[size_t(t * P * 2 + h)] = contacts.valid[size_t(t * P * 2 + h)] ? 1.f : 0.f;
      const float* w = &contacts.points[size_t((t * P * 2 + h) * 3)];
      double d[3], local[3];
      for (int k = 0; k < 3; ++k) d[k] = double(w[k]) - M[4 * k + 3];
      for (int k = 0; k < 3; ++k) local[k] = M[k] * d[0] + M[4 + k] * d[1] + M[8 + k] * d[2];  // Rᵀ·d
      const geometry::MeshDistance::Closest c = distance.closest({local[0], local[1], local[2]});
      if (c.face < 0) continue;
      const geometry::Vec3 n = geometry::face_normal(mesh, c.face);
      for (int k = 0; k < 3; ++k)
        normals[size_t((t * P * 2 + h) * 3 + k)] = float(M[4 * k] * n.x + M[4 * k + 1] * n.y + M[4 * k + 2] * n.z);
    }
  }

  std::map<std::string, wf::NpyArray> arrays;
  arrays["x"] = wf::NpyArray::from_float32(x.data(), {T, P, F});
  arrays["valid"] = wf::NpyArray::from_float32(valid.data(), {T, P});
  arrays["obj_pose"] = wf::NpyArray::from_float32(motion.object_poses.data(), {T, 4, 4});
  arrays["obj_surface"] = wf::NpyArray::from_float32(surface.data(), {N, 7});
  arrays["obj_bps"] = wf::NpyArray::from_float32(bps.data(), {options.bps_draws, B});
  arrays["contact_points"] = wf::NpyArray::from_float32(contacts.points.data(), {T, P, 2, 3});
  arrays["contact_valid"] = wf::NpyArray::from_float32(contact_valid.data(), {T, P, 2});
  arrays["contact_normals"] = wf::NpyArray::from_float32(normals.data(), {T, P, 2, 3});
  return arrays;
}

}  // namespace stacom::synth
