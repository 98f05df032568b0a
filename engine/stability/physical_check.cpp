// engine/stability/physical_check.cpp — see physical_check.h.
#include "engine/stability/physical_check.h"

#include <stdexcept>

#include "engine/body/rotations.h"
#include "engine/geometry/nearest_rotation.h"
#include "engine/stability/humanoid_spec.h"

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

}  // namespace

physics::TrackedObject tracked_object(const ObjectBody& body) {
  physics::TrackedObject object;
  object.hull_vertices = body.hull_vertices;
  object.hull_triangles = body.hull_triangles;
  object.mass = body.mass;
  object.centre_of_mass = body.centre_of_mass;
  object.inertia = body.inertia;
  return object;
}

physics::TrackingReport physical_check(const body::BodyModel& model, const output::MotionFile& motion,
                                       const geometry::TriMesh& mesh, const PhysicalCheckOptions& options) {
  const int64_t S = motion.samples, P = output::kMotionPersons, T = motion.frames, s = options.sample;
  if (s < 0 || s >= S) throw std::invalid_argument("physical_check: no sample " + std::to_string(s));
  int64_t frames = T;
  while (frames > 0 && !motion.valid.empty() && !motion.valid[size_t(frames - 1)]) --frames;
  if (frames < 2) throw std::invalid_argument("physical_check: the motion needs at least 2 valid frames");

  std::vector<physics::TrackedPerson> people(static_cast<size_t>(P));
  for (int64_t p = 0; p < P; ++p) {
    physics::TrackedPerson& person = people[size_t(p)];
    person.spec =
        humanoid_spec(model, &motion.betas[size_t((s * P + p) * output::kMotionBetas)], int(output::kMotionBetas));
    const size_t J = person.spec.segments.size();  // 22: the root and the 21 body joints of body_pose
    for (int64_t t = 0; t < frames; ++t) {
      const int64_t pt = (s * P + p) * T + t;
      std::vector<Eigen::Quaterniond> local(J);
      local[0] = from_axis_angle(&motion.global_orient[size_t(pt * 3)]);
      for (size_t j = 1; j < J; ++j)
        local[j] = from_axis_angle(&motion.body_pose[size_t((pt * 21 + int64_t(j) - 1) * 3)]);
      person.local.push_back(local);
      const float* pelvis = &motion.joints[size_t(pt * output::kMotionJoints * 3)];
      person.root.emplace_back(pelvis[0], pelvis[1], pelvis[2]);
    }
  }

  physics::TrackedObject object = tracked_object(object_body(mesh, options.object_mass, options.object_density));
  for (int64_t t = 0; t < frames; ++t) {
    const float* m = &motion.object_poses[size_t(t * 16)];
    double block[9], rotation[9];  // the nearest rotation: a given trajectory may be a little off orthonormal
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) block[r * 3 + c] = m[r * 4 + c];
    geometry::nearest_rotation(block, rotation);
    object.position.emplace_back(m[3], m[7], m[11]);
    object.orientation.emplace_back(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(rotation));
  }
  return physics::simulate_tracking(people, object, options.tracking);
}

}  // namespace stacom::stability
