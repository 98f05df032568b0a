// engine/stability/physical_check.cpp — see physical_check.h.
#include "engine/stability/physical_check.h"

#include <stdexcept>

#include "engine/stability/humanoid_spec.h"
#include "engine/stability/motion_stage.h"

namespace stacom::stability {

physics::TrackedObject tracked_object(const ObjectBody& body) {
  physics::TrackedObject object;
  object.hull_vertices = body.hull_vertices;
  object.hull_triangles = body.hull_triangles;
  object.mass = body.mass;
  object.centre_of_mass = body.centre_of_mass;
  object.inertia = body.inertia;
  object.mesh_vertices = body.mesh_vertices;
  object.mesh_triangles = body.mesh_triangles;
  return object;
}

physics::TrackingReport physical_check(const body::BodyModel& model, const output::MotionFile& motion,
                                       const geometry::TriMesh& mesh, const PhysicalCheckOptions& options) {
  const int64_t S = motion.samples, P = output::kMotionPersons, T = motion.frames, s = options.sample;
  if (s < 0 || s >= S) throw std::invalid_argument("physical_check: no sample " + std::to_string(s));
  const int64_t frames = motion_valid_frames(motion);
  if (frames < 2) throw std::invalid_argument("physical_check: the motion needs at least 2 valid frames");

  std::vector<physics::TrackedPerson> people(static_cast<size_t>(P));
  for (int64_t p = 0; p < P; ++p) {
    physics::TrackedPerson& person = people[size_t(p)];
    person.spec =
        humanoid_spec(model, &motion.betas[size_t((s * P + p) * output::kMotionBetas)], int(output::kMotionBetas));
    for (int64_t t = 0; t < frames; ++t) {
      person.local.push_back(motion_local_rotations(motion, s, p, t));
      const float* pelvis = &motion.joints[size_t(((s * P + p) * T + t) * output::kMotionJoints * 3)];
      person.root.emplace_back(pelvis[0], pelvis[1], pelvis[2]);
    }
  }

  physics::TrackedObject object = tracked_object(object_body(mesh, options.object_mass, options.object_density));
  object.trimesh = options.trimesh;
  object.position.resize(size_t(frames));
  object.orientation.resize(size_t(frames));
  for (int64_t t = 0; t < frames; ++t)
    motion_object_pose(motion, t, object.position[size_t(t)], object.orientation[size_t(t)]);
  return physics::simulate_tracking(people, object, options.tracking);
}

}  // namespace stacom::stability
