// physics/tracking.cpp — see tracking.h.
#include "physics/tracking.h"

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

namespace stacom::physics {

int add_object(World& world, const TrackedObject& object, const Eigen::Vector3d& position,
               const Eigen::Quaterniond& orientation) {
  if (object.trimesh)
    return world.add_trimesh(object.mesh_vertices, object.mesh_triangles, object.mass, object.centre_of_mass,
                             object.inertia, position, orientation);
  return world.add_convex(object.hull_vertices, object.hull_triangles, object.mass, object.centre_of_mass,
                          object.inertia, position, orientation);
}

TrackingReport simulate_tracking(const std::vector<TrackedPerson>& people, const TrackedObject& object,
                                 const TrackingOptions& options) {
  const size_t T = object.position.size();
  if (T < 2 || object.orientation.size() != T) throw std::invalid_argument("tracking: the object needs >= 2 poses");
  for (const TrackedPerson& p : people)
    if (p.local.size() != T || p.root.size() != T)
      throw std::invalid_argument("tracking: every person needs the object's number of frames");
  for (size_t t = 0; t < T; ++t)
    if (!object.position[t].allFinite() || !object.orientation[t].coeffs().allFinite())
      throw std::invalid_argument("tracking: a non-finite object pose at frame " + std::to_string(t));
  if (options.substeps < 1 || !(options.fps > 0) || !(options.gain_scale > 0))
    throw std::invalid_argument("tracking: bad fps, substeps or gain scale");

  WorldOptions wo = options.world;
  wo.dt = 1.0 / (options.fps * options.substeps);
  World world(wo);
  const int obj = add_object(world, object, object.position[0], object.orientation[0]);
  world.watch(obj);
  std::vector<std::unique_ptr<Humanoid>> humans;
  for (const TrackedPerson& p : people) {
    HumanoidSpec spec = p.spec;
    for (SegmentSpec& g : spec.segments) g.kp *= options.gain_scale, g.kd *= options.gain_scale;
    const bool free_root = options.residual_root > 0;
    humans.push_back(std::make_unique<Humanoid>(world, spec, !free_root));
    if (free_root) humans.back()->set_residual_root(options.residual_root, options.residual_damping);
    humans.back()->set_pose(p.local[0], p.root[0]);
  }

  TrackingReport r;
  const double g = wo.gravity.norm();
  double balance_sum = 0;
  int balance_count = 0;
  for (size_t t = 1; t < T; ++t) {
    Eigen::Vector3d contact = Eigen::Vector3d::Zero();
    TrackingFrame frame;
    for (size_t p = 0; p < people.size(); ++p)  // PD towards a moving target: the motion's velocities over the frame
      humans[p]->set_target_velocities(
          local_angular_velocities(people[p].local[t - 1], people[p].local[t], options.fps),
          (people[p].root[t] - people[p].root[t - 1]) * options.fps);
    for (int k = 1; k <= options.substeps && r.failure.empty(); ++k) {
      const double u = double(k) / options.substeps;  // the targets move from frame t − 1 to frame t
      for (size_t p = 0; p < people.size(); ++p) {
        std::vector<Eigen::Quaterniond> q(people[p].local[t].size());
        for (size_t s = 0; s < q.size(); ++s) q[s] = people[p].local[t - 1][s].slerp(u, people[p].local[t][s]);
        humans[p]->set_targets(q, (1 - u) * people[p].root[t - 1] + u * people[p].root[t]);
        humans[p]->apply_control();
      }
      world.step();
      r.failure = world.blow_up();
      contact += world.watched_force() / double(options.substeps);
      frame.depth = std::max(frame.depth, world.watched_depth());
    }
    if (!r.failure.empty()) {
      r.failure = "frame " + std::to_string(t) + ": " + r.failure;
      break;
    }
    const BodyState s = world.body(obj);
    frame.position_error = (s.position - object.position[t]).norm();
    frame.angle_error = Eigen::AngleAxisd(s.orientation * object.orientation[t].conjugate()).angle();
    frame.held = frame.position_error < options.held_distance && frame.angle_error < options.held_angle;
    frame.force_balance = std::numeric_limits<double>::quiet_NaN();
    if (t + 1 < T) {
      const Eigen::Vector3d a =
          (object.position[t + 1] - 2 * object.position[t] + object.position[t - 1]) * options.fps * options.fps;
      frame.force_balance = (contact + object.mass * wo.gravity - object.mass * a).norm() / (object.mass * g);
      balance_sum += frame.force_balance;
      ++balance_count;
    }
    r.frames.push_back(frame);
  }
  int held = 0;
  for (const TrackingFrame& f : r.frames) {
    held += f.held ? 1 : 0;
    r.mean_position_error += f.position_error / double(r.frames.size());
    r.mean_angle_error += f.angle_error / double(r.frames.size());
    r.max_position_error = std::max(r.max_position_error, f.position_error);
    r.max_depth = std::max(r.max_depth, f.depth);
  }
  // Over every frame of the motion: those after a blow-up are not held (the object's state is unknown).
  r.held_share = double(held) / double(T - 1);
  r.mean_force_balance = balance_count ? balance_sum / balance_count : std::numeric_limits<double>::quiet_NaN();
  return r;
}

}  // namespace stacom::physics
