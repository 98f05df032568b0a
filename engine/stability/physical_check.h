// engine/stability/physical_check.h — `stacom eval --physics`: one sample of a motion.npz simulated with its people
// tracking their motion under PD (humanoids from the body model and each person's betas, roots kinematic) and the
// object free (physics/tracking.h): is the object held where the motion carries it?
#pragma once

#include "engine/body/body_model.h"
#include "engine/geometry/mesh.h"
#include "engine/output/motion_npz.h"
#include "engine/stability/object_body.h"
#include "physics/tracking.h"

namespace stacom::stability {

struct PhysicalCheckOptions {
  int64_t sample = 0;
  double object_mass = 5.0;  // kg (the release's), or ≤ 0 with density
  double object_density = 0;
  bool trimesh = false;  // the object collides with its mesh, not its convex hull
  physics::TrackingOptions tracking;
};

// The object's body as the tracking's object (its poses left empty).
physics::TrackedObject tracked_object(const ObjectBody& body);

// Frames marked invalid (padding) are left out from the end; at least 2 valid frames are needed. Throws
// std::invalid_argument for a sample out of range or too few frames.
physics::TrackingReport physical_check(const body::BodyModel& model, const output::MotionFile& motion,
                                       const geometry::TriMesh& object, const PhysicalCheckOptions& options = {});

}  // namespace stacom::stability
