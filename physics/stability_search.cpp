// physics/stability_search.cpp — see stability_search.h.
#include "physics/stability_search.h"

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include "physics/cmaes.h"

namespace stacom::physics {

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d rotation_vector(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q.normalized());
  double angle = aa.angle();
  if (angle > kPi) angle -= 2 * kPi;
  return angle * aa.axis();
}
Eigen::Quaterniond from_rotation_vector(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
}

void check_person(const StabilityPerson& p, int index) {
  const std::string who = "stability search: person " + std::to_string(index);
  if (!p.spec) throw std::invalid_argument(who + " has no humanoid");
  const size_t S = p.spec->segments.size();
  if (p.start_local.size() != S || p.target_local.size() != S)
    throw std::invalid_argument(who + " needs one rotation per segment at both frames");
  for (size_t s = 0; s < S; ++s)
    if (!p.start_local[s].coeffs().allFinite() || !p.target_local[s].coeffs().allFinite())
      throw std::invalid_argument(who + ": a non-finite rotation");
  if (!p.start_root.allFinite() || !p.target_root.allFinite())
    throw std::invalid_argument(who + ": a non-finite root position");
  for (int h = 0; h < 2; ++h) {
    if (p.wrist_segment[size_t(h)] < 0 || p.wrist_segment[size_t(h)] >= int(S))
      throw std::invalid_argument(who + ": a wrist segment out of range");
    if (p.contact_valid[size_t(h)] && !p.contact_point[size_t(h)].allFinite())
      throw std::invalid_argument(who + ": a non-finite contact point");
  }
}

// The state a world of these bodies has at `from` moving towards `to` in 1/fps s.
BodyState moving(const BodyState& from, const BodyState& to, double fps) {
  BodyState s = from;
  s.linear = (to.position - from.position) * fps;
  s.angular = rotation_vector(to.orientation * from.orientation.conjugate()) * fps;
  return s;
}

// One frame's world: two humanoids and the object, and the rollout's start state.
class FrameWorld {
 public:
  FrameWorld(const std::array<StabilityPerson, 2>& people, const TrackedObject& object, const StabilitySearchOptions& o)
      : people_(people), object_(object), o_(o), world_(world_options(o)) {
    object_index_ = add_object(world_, object, object.position[1], object.orientation[1]);
    world_.watch(object_index_);
    for (int p = 0; p < 2; ++p) {
      humans_[size_t(p)] = std::make_unique<Humanoid>(world_, *people[size_t(p)].spec, !(o.residual_root > 0));
      if (o.residual_root > 0) humans_[size_t(p)]->set_residual_root(o.residual_root, o.residual_damping);
    }
    // The people at f−1 moving as the motion does to f; the object at f at rest, or at f−1 moving as its trajectory.
    for (int p = 0; p < 2; ++p)
      humans_[size_t(p)]->set_pose(people[size_t(p)].target_local, people[size_t(p)].target_root);
    const WorldState at_f = world_.save();
    for (int p = 0; p < 2; ++p)
      humans_[size_t(p)]->set_pose(people[size_t(p)].start_local, people[size_t(p)].start_root);
    start_ = world_.save();
    for (size_t b = 0; b < start_.size(); ++b)
      if (int(b) != object_index_) start_[b] = moving(start_[b], at_f[b], o.fps);
    BodyState& obj = start_[size_t(object_index_)];
    if (o.cost == StabilityCost::Paper) {
      BodyState before, now;
      before.position = object.position[0] + object.orientation[0] * object.centre_of_mass;
      before.orientation = object.orientation[0];
      now.position = object.position[1] + object.orientation[1] * object.centre_of_mass;
      now.orientation = object.orientation[1];
      const BodyState v = moving(before, now, o.fps);  // of the centre of mass, as ODE keeps velocities
      obj.position = object.position[0];
      obj.orientation = object.orientation[0];
      obj.linear = v.linear;
      obj.angular = v.angular;
    } else {
      obj.position = object.position[1];
      obj.orientation = object.orientation[1];
      obj.linear.setZero();
      obj.angular.setZero();
    }
    for (size_t p = 0; p < 2; ++p) {  // the motion's own velocities from f−1 to f: PD follows them
      target_omega_[p] = local_angular_velocities(people[p].start_local, people[p].target_local, o.fps);
      target_velocity_[p] = (people[p].target_root - people[p].start_root) * o.fps;
    }
    for (int p = 0; p < 2; ++p)
      reference_joints_[size_t(p)] =
          pose_joint_positions(*people[size_t(p)].spec, people[size_t(p)].target_local, people[size_t(p)].target_root);
    // The trajectory's accelerations at f (central differences).
    const double fps = o.fps;
    a_ = (object.position[2] - 2 * object.position[1] + object.position[0]) * fps * fps;
    const Eigen::Vector3d w0 = rotation_vector(object.orientation[1] * object.orientation[0].conjugate()) * fps;
    const Eigen::Vector3d w1 = rotation_vector(object.orientation[2] * object.orientation[1].conjugate()) * fps;
    alpha_ = (w1 - w0) * fps;
    const Eigen::Matrix3d R = object.orientation[1].toRotationMatrix();
    inertia_world_ = R * object.inertia * R.transpose();
  }

  struct Outcome {
    double cost = std::numeric_limits<double>::infinity();
    std::string failure;
    std::array<std::vector<Eigen::Quaterniond>, 2> local, target_local;
    std::array<Eigen::Vector3d, 2> target_root;
    std::array<Eigen::Vector3d, 2> root;
  };

  // One rollout with residual x (per person: root Δ (3), then 3 per searched joint).
  Outcome rollout(const std::vector<double>& x) {
    Outcome out;
    for (auto& h : humans_) h->set_limp(false);
    world_.restore(start_);
    for (size_t p = 0; p < 2; ++p) humans_[p]->set_target_velocities(target_omega_[p], target_velocity_[p]);
    const size_t per_person = 3 + 3 * o_.joints.size();
    std::array<std::vector<Eigen::Quaterniond>, 2> target, halfway;
    std::array<Eigen::Vector3d, 2> root, root_halfway;
    for (size_t p = 0; p < 2; ++p) {
      const StabilityPerson& person = people_[p];
      const double* d = x.data() + p * per_person;
      target[p] = person.target_local;
      root[p] = person.target_root + Eigen::Vector3d(d[0], d[1], d[2]);
      for (size_t j = 0; j < o_.joints.size(); ++j) {
        const size_t s = size_t(o_.joints[j].segment);
        target[p][s] = from_rotation_vector(rotation_vector(person.target_local[s]) +
                                            Eigen::Vector3d(d[3 + 3 * j], d[4 + 3 * j], d[5 + 3 * j]));
      }
      halfway[p] = target[p];
      for (size_t s = 0; s < halfway[p].size(); ++s) halfway[p][s] = person.start_local[s].slerp(0.5, target[p][s]);
      root_halfway[p] = 0.5 * (person.start_root + root[p]);
    }
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
    double work = 0;
    const double dt = world_.options().dt;
    for (int k = 0; k < o_.control_steps; ++k) {
      // Paper: the PD targets change at 60 Hz, the first half of the frame towards the midpoint.
      const bool first_half = o_.cost == StabilityCost::Paper && 2 * k < o_.control_steps;
      for (size_t p = 0; p < 2; ++p) {
        humans_[p]->set_targets(first_half ? halfway[p] : target[p], first_half ? root_halfway[p] : root[p]);
        humans_[p]->apply_control();
        work += humans_[p]->control_power() * dt;
      }
      world_.step();
      ++steps_;
      force += world_.watched_force() / double(o_.control_steps);
      torque += world_.watched_torque() / double(o_.control_steps);
      out.failure = world_.blow_up(o_.max_speed, o_.max_spin, o_.max_depth);
      if (!out.failure.empty()) return out;
    }
    double cost = 0;
    for (size_t p = 0; p < 2; ++p) {
      out.local[p] = humans_[p]->local_rotations();
      out.root[p] = humans_[p]->joint_position(0);
      out.target_local[p] = target[p];
      out.target_root[p] = root[p];
    }
    const StabilityWeights& w = o_.weights;
    if (o_.cost == StabilityCost::Release) {
      for (size_t p = 0; p < 2; ++p)
        for (size_t h = 0; h < 2; ++h) {
          if (!people_[p].contact_valid[h]) continue;
          const double d =
              (humans_[p]->joint_position(people_[p].wrist_segment[h]) - people_[p].contact_point[h]).norm();
          cost += w.wrist * std::abs(d - w.wrist_shell);
        }
      cost += w.penetration * world_.penetration(object_index_);
      for (auto& h : humans_) h->set_limp(true);
      for (int k = 0; k < o_.lookahead_steps; ++k) {
        for (auto& h : humans_) h->apply_control();  // limp: only the joint limits' angles
        world_.step();
        ++steps_;
        out.failure = world_.blow_up(o_.max_speed, o_.max_spin, o_.max_depth);
        if (!out.failure.empty()) return out;
      }
      const BodyState s = world_.body(object_index_);
      const double e_pos = (s.position - object_.position[1]).norm();
      const double e_rot = Eigen::AngleAxisd(s.orientation * object_.orientation[1].conjugate()).angle();
      cost += w.drift * (e_pos + e_rot);
    } else {
      for (size_t p = 0; p < 2; ++p)
        for (size_t s = 0; s < reference_joints_[p].size(); ++s)
          cost += w.body * (humans_[p]->joint_position(int(s)) - reference_joints_[p][s]).squaredNorm();
      const BodyState s = world_.body(object_index_);
      cost += w.object_rotation *
              (s.orientation.toRotationMatrix() - object_.orientation[1].toRotationMatrix()).squaredNorm();
      cost += w.object_position * (s.position - object_.position[1]).squaredNorm();
      const double M = object_.mass;
      const Eigen::Vector3d g = world_.options().gravity;
      cost += w.force * (force + M * g - M * a_).squaredNorm() / (M * g).squaredNorm();
      const Eigen::Vector3d Ia = inertia_world_ * alpha_;
      const double floor = inertia_world_.norm();  // ‖I‖·1 rad/s²
      cost += w.torque * (torque - Ia).squaredNorm() / std::max(Ia.squaredNorm(), floor * floor);
      cost += w.energy * (1.0 - std::exp(-work / w.energy_scale));
    }
    out.cost = std::isfinite(cost) ? cost : std::numeric_limits<double>::infinity();
    if (!std::isfinite(cost)) out.failure = "a non-finite cost";
    return out;
  }

  int64_t steps() const { return steps_; }

 private:
  static WorldOptions world_options(const StabilitySearchOptions& o) {
    WorldOptions w = o.world;
    w.dt = 1.0 / (o.fps * o.control_steps);
    return w;
  }
  const std::array<StabilityPerson, 2>& people_;
  const TrackedObject& object_;
  const StabilitySearchOptions& o_;
  World world_;
  int object_index_ = 0;
  std::array<std::unique_ptr<Humanoid>, 2> humans_;
  WorldState start_;
  std::array<std::vector<Eigen::Vector3d>, 2> reference_joints_;
  std::array<std::vector<Eigen::Vector3d>, 2> target_omega_;
  std::array<Eigen::Vector3d, 2> target_velocity_;
  Eigen::Vector3d a_ = Eigen::Vector3d::Zero(), alpha_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_world_ = Eigen::Matrix3d::Identity();
  int64_t steps_ = 0;
};

}  // namespace

const char* stability_cost_name(StabilityCost cost) { return cost == StabilityCost::Paper ? "paper" : "release"; }

StabilityFrameResult optimise_frame(const std::array<StabilityPerson, 2>& people, const TrackedObject& object,
                                    const StabilitySearchOptions& o) {
  for (int p = 0; p < 2; ++p) check_person(people[size_t(p)], p);
  if (object.position.size() != 3 || object.orientation.size() != 3)
    throw std::invalid_argument("stability search: the object needs its poses at f−1, f and f+1");
  for (int k = 0; k < 3; ++k)
    if (!object.position[size_t(k)].allFinite() || !object.orientation[size_t(k)].coeffs().allFinite())
      throw std::invalid_argument("stability search: a non-finite object pose");
  for (const SearchedJoint& j : o.joints)
    if (j.segment <= 0 || j.segment >= int(people[0].spec->segments.size()) || !(j.bound >= 0))
      throw std::invalid_argument("stability search: a searched joint out of range (the root is searched by position)");
  if (o.population < 2 || o.generations < 1 || o.control_steps < 1 || o.lookahead_steps < 0 || !(o.fps > 0) ||
      !(o.sigma > 0))
    throw std::invalid_argument("stability search: bad budget (population >= 2, generations >= 1, sigma > 0)");

  FrameWorld scene(people, object, o);
  StabilityFrameResult r;
  const int n = 2 * (3 + 3 * int(o.joints.size()));
  // The rollout with Δ = 0 is a candidate too: the search never returns a state its own cost rates worse.
  FrameWorld::Outcome best = scene.rollout(std::vector<double>(size_t(n), 0.0));
  r.unrefined_cost = best.cost;
  if (!best.failure.empty()) r.failure = "the unrefined pose: " + best.failure;

  CmaesOptions co;
  co.mean.assign(size_t(n), 0.0);
  co.sigma = o.sigma;
  co.seed = o.seed;
  co.lambda = o.population;
  co.max_generations = o.generations;
  co.max_evaluations = int64_t(o.generations) * o.population;
  co.tol_x = 0;
  co.tol_fun = 0;  // the release runs its 20 generations whatever happens
  for (int p = 0; p < 2; ++p) {
    for (int c = 0; c < 3; ++c) co.lower.push_back(-o.root_bound), co.upper.push_back(o.root_bound);
    for (const SearchedJoint& j : o.joints)
      for (int c = 0; c < 3; ++c) co.lower.push_back(-j.bound), co.upper.push_back(j.bound);
  }
  Cmaes es(co);
  while (!es.stopped()) {
    const std::vector<std::vector<double>>& X = es.ask();
    std::vector<double> values(X.size());
    for (size_t k = 0; k < X.size(); ++k) {
      FrameWorld::Outcome out = scene.rollout(X[k]);
      ++r.rollouts;
      if (!out.failure.empty()) {
        ++r.failed;
        if (r.failure.empty()) r.failure = out.failure;
      }
      values[k] = out.cost;
      if (out.cost < best.cost) best = std::move(out);  // strict: the first of equal costs, as the release
    }
    es.tell(values);
  }
  r.world_steps = scene.steps();
  r.refined = std::isfinite(best.cost);
  if (r.refined) {
    r.best_cost = best.cost;
    r.search_improved = best.cost < r.unrefined_cost;
    r.local = best.local;
    r.root = best.root;
    r.target_local = best.target_local;
    r.target_root = best.target_root;
  } else {
    r.best_cost = std::numeric_limits<double>::infinity();
    r.failure = "no rollout finished: " + r.failure;
  }
  return r;
}

}  // namespace stacom::physics
