// physics/humanoid.cpp — capsules, ball joints and implicit PD motors (see humanoid.h).
#include "physics/humanoid.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "physics/world_internal.h"

namespace stacom::physics {

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d body_rotation(dBodyID b) {
  const dReal* q = dBodyGetQuaternion(b);  // (w, x, y, z)
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}
Eigen::Vector3d body_position(dBodyID b) {
  const dReal* p = dBodyGetPosition(b);
  return {p[0], p[1], p[2]};
}
void set_body_pose(dBodyID b, const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  dBodySetPosition(b, p.x(), p.y(), p.z());
  const Eigen::Quaterniond q(R);
  const dReal w[4] = {q.w(), q.x(), q.y(), q.z()};
  dBodySetQuaternion(b, w);
}
// The rotation vector (axis × angle, |angle| ≤ π) of R.
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > kPi) angle -= 2 * kPi;
  return angle * axis;
}

}  // namespace

double HumanoidSpec::total_mass() const {
  double m = 0;
  for (const SegmentSpec& s : segments) m += s.mass;
  return m;
}

struct Humanoid::Impl {
  World* world = nullptr;
  HumanoidSpec spec;
  bool kinematic_root = true;
  std::vector<dBodyID> bodies;
  std::vector<dGeomID> geoms;
  std::vector<dJointID> balls, motors;         // per segment (null for the root)
  std::vector<Eigen::Matrix3d> rest_rotation;  // R0: the body's orientation at rest (capsule axis along its z)
  std::vector<Eigen::Vector3d> rest_centre;    // the body's centre at rest (offset included)
  std::vector<Eigen::Quaterniond> target;      // local targets
  std::vector<Eigen::Vector3d> target_omega;   // their local angular velocities (parent rest frame; root: world)
  Eigen::Vector3d root_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_target;  // the root joint's target position
  Eigen::Vector3d offset;
  bool limp = false;
  dBodyID anchor = nullptr;     // a free root's residual: a kinematic body at the root's target …
  dJointID residual = nullptr;  // … and a soft fixed joint from it to the root
  std::vector<bool> limited;    // per segment: its motor has stops (and needs its angles each step)
  double power = 0;             // of the last apply_control()

  Eigen::Matrix3d global(int s) const {
    return body_rotation(bodies[size_t(s)]) * rest_rotation[size_t(s)].transpose();
  }
};

Humanoid::Humanoid(World& world, const HumanoidSpec& spec, bool kinematic_root, const Eigen::Vector3d& offset)
    : impl_(std::make_unique<Impl>()) {
  ensure_thread_data();
  Impl& h = *impl_;
  h.world = &world;
  h.spec = spec;
  h.kinematic_root = kinematic_root;
  h.offset = offset;
  const int S = int(spec.segments.size());
  if (S < 1 || spec.segments[0].parent != -1) throw std::invalid_argument("humanoid: segment 0 must be the root");
  World::Impl& w = *world.impl_;
  // Each humanoid's geometries share one group (their data pointer): no self-collision.
  void* group = &h;
  for (int s = 0; s < S; ++s) {
    const SegmentSpec& g = spec.segments[size_t(s)];
    if (s > 0 && (g.parent < 0 || g.parent >= s))
      throw std::invalid_argument("humanoid: segment " + g.name + " must come after its parent");
    const Eigen::Vector3d axis = g.b - g.a;
    if (!(g.radius > 0) || !(g.mass > 0) || !axis.allFinite() || !(g.kp >= 0) || !(g.kd >= 0))
      throw std::invalid_argument("humanoid: segment " + g.name + " needs a positive radius and mass, finite ends");
    const bool box = g.box_size.squaredNorm() > 0;
    if (box &&
        (!(g.box_size.minCoeff() > 0) || !g.box_centre.allFinite() || !(std::abs(g.box_axes.determinant() - 1) < 1e-6)))
      throw std::invalid_argument("humanoid: segment " + g.name + "'s box needs positive sizes and rotation axes");
    const double length = axis.norm();
    const Eigen::Vector3d z = length > 1e-9 ? Eigen::Vector3d(axis / length) : Eigen::Vector3d::UnitY();
    const Eigen::Matrix3d R0 =
        box ? g.box_axes : Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), z).toRotationMatrix();
    const Eigen::Vector3d centre = (box ? g.box_centre : Eigen::Vector3d(0.5 * (g.a + g.b))) + offset;
    dBodyID body = dBodyCreate(w.world);
    dMass m;
    if (box)
      dMassSetBoxTotal(&m, g.mass, g.box_size.x(), g.box_size.y(), g.box_size.z());
    else
      dMassSetCapsuleTotal(&m, g.mass, 3, g.radius, std::max(length, 1e-6));
    dBodySetMass(body, &m);
    dGeomID geom = box ? dCreateBox(w.space, g.box_size.x(), g.box_size.y(), g.box_size.z())
                       : dCreateCapsule(w.space, g.radius, std::max(length, 1e-6));
    dGeomSetBody(geom, body);
    dGeomSetData(geom, group);
    set_body_pose(body, centre, R0);
    h.bodies.push_back(body);
    h.geoms.push_back(geom);
    h.rest_rotation.push_back(R0);
    h.rest_centre.push_back(centre);
    h.balls.push_back(nullptr);
    h.motors.push_back(nullptr);
    if (s == 0) {
      if (kinematic_root) dBodySetKinematic(body);
      h.limited.push_back(false);
      continue;
    }
    dBodyID parent = h.bodies[size_t(g.parent)];
    const Eigen::Vector3d anchor = g.joint + offset;
    dJointID ball = dJointCreateBall(w.world, nullptr);
    dJointAttach(ball, parent, body);
    dJointSetBallAnchor(ball, anchor.x(), anchor.y(), anchor.z());
    dJointID motor = dJointCreateAMotor(w.world, nullptr);
    dJointAttach(motor, parent, body);
    dJointSetAMotorMode(motor, dAMotorUser);
    dJointSetAMotorNumAxes(motor, 3);
    // The world's axes at rest, fixed to the parent: its rest frame as it moves (the frame of local rotations).
    for (int i = 0; i < 3; ++i) dJointSetAMotorAxis(motor, i, 1, i == 0, i == 1, i == 2);
    const double dt = world.options().dt, denominator = dt * g.kp + g.kd;
    const int cfm[3] = {dParamCFM1, dParamCFM2, dParamCFM3}, fmax[3] = {dParamFMax1, dParamFMax2, dParamFMax3};
    const int lo[3] = {dParamLoStop1, dParamLoStop2, dParamLoStop3},
              hi[3] = {dParamHiStop1, dParamHiStop2, dParamHiStop3};
    for (int i = 0; i < 3; ++i) {
      dJointSetAMotorParam(motor, cfm[i], denominator > 0 ? 1.0 / denominator : 1e9);
      dJointSetAMotorParam(motor, fmax[i], 4.0 * g.kp);
      if (!(g.limit_lo[i] <= g.limit_hi[i]))
        throw std::invalid_argument("humanoid: segment " + g.name + "'s limits must be ordered");
      // ODE measures a motor's angle as the first body's (the parent's) rotation against the second's: the child's
      // local rotation negated, so its stops are the limits negated. Stops inside (−π, π) only: beyond, the
      // rotation vector wraps and a stop would hold the joint at the wrap.
      if (g.limit_lo[i] > -kPi) dJointSetAMotorParam(motor, hi[i], -g.limit_lo[i]);
      if (g.limit_hi[i] < kPi) dJointSetAMotorParam(motor, lo[i], -g.limit_hi[i]);
    }
    h.limited.push_back(g.limit_lo.minCoeff() > -kPi || g.limit_hi.maxCoeff() < kPi);
    h.balls.back() = ball;
    h.motors.back() = motor;
  }
  // To the bodies' list of the world, so that save/restore carries them.
  for (int s = 0; s < S; ++s) {
    w.bodies.push_back(h.bodies[size_t(s)]);
    w.geoms.push_back(h.geoms[size_t(s)]);
    w.centre.push_back(Eigen::Vector3d::Zero());  // a capsule's body origin is its centre
  }
  h.target.assign(size_t(S), Eigen::Quaterniond::Identity());
  h.target_omega.assign(size_t(S), Eigen::Vector3d::Zero());
  h.root_target = spec.segments[0].joint + offset;
}

Humanoid::~Humanoid() = default;  // the world owns the ODE objects and destroys them with it

int Humanoid::segments() const { return int(impl_->bodies.size()); }

void Humanoid::set_targets(const std::vector<Eigen::Quaterniond>& local, const Eigen::Vector3d& root_position) {
  if (local.size() != impl_->bodies.size())
    throw std::invalid_argument("humanoid: set_targets needs one rotation per segment");
  for (const Eigen::Quaterniond& q : local)
    if (!q.coeffs().allFinite()) throw std::invalid_argument("humanoid: a target rotation is not finite");
  if (!root_position.allFinite()) throw std::invalid_argument("humanoid: the root target is not finite");
  Impl& h = *impl_;
  h.target = local;
  for (size_t s = 0; s < h.target.size(); ++s) {
    h.target[s].normalize();
    if (!h.limited[s]) continue;
    // A target past a limit is moved onto it: the motor then never pushes a joint against its stop.
    const Eigen::Vector3d v = rotation_vector(h.target[s].toRotationMatrix());
    const SegmentSpec& g = h.spec.segments[s];
    const Eigen::Vector3d clamped = v.cwiseMax(g.limit_lo).cwiseMin(g.limit_hi);
    if (clamped != v) {
      const double angle = clamped.norm();
      h.target[s] = angle > 1e-12 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, clamped / angle))
                                  : Eigen::Quaterniond::Identity();
    }
  }
  impl_->root_target = root_position;
}

namespace {
// Forward kinematics: the global rotation and joint position of every segment.
void forward(const HumanoidSpec& spec, const std::vector<Eigen::Quaterniond>& local, const Eigen::Vector3d& root,
             std::vector<Eigen::Matrix3d>& G, std::vector<Eigen::Vector3d>& joint) {
  const size_t S = spec.segments.size();
  G.resize(S);
  joint.resize(S);
  for (size_t s = 0; s < S; ++s) {
    const SegmentSpec& g = spec.segments[s];
    const Eigen::Matrix3d L = local[s].normalized().toRotationMatrix();
    if (g.parent < 0) {
      G[s] = L;
      joint[s] = root;
    } else {
      const size_t p = size_t(g.parent);
      G[s] = G[p] * L;
      joint[s] = joint[p] + G[p] * (g.joint - spec.segments[p].joint);
    }
  }
}
}  // namespace

std::vector<Eigen::Vector3d> local_angular_velocities(const std::vector<Eigen::Quaterniond>& from,
                                                      const std::vector<Eigen::Quaterniond>& to, double fps) {
  if (from.size() != to.size()) throw std::invalid_argument("humanoid: two poses of different sizes");
  std::vector<Eigen::Vector3d> w(from.size());
  for (size_t s = 0; s < from.size(); ++s)
    w[s] = rotation_vector((to[s].normalized() * from[s].normalized().conjugate()).toRotationMatrix()) * fps;
  return w;
}

std::vector<Eigen::Vector3d> pose_joint_positions(const HumanoidSpec& spec,
                                                  const std::vector<Eigen::Quaterniond>& local,
                                                  const Eigen::Vector3d& root_position) {
  if (local.size() != spec.segments.size())
    throw std::invalid_argument("humanoid: pose_joint_positions needs one rotation per segment");
  std::vector<Eigen::Matrix3d> G;
  std::vector<Eigen::Vector3d> joint;
  forward(spec, local, root_position, G, joint);
  return joint;
}

void Humanoid::set_target_velocities(const std::vector<Eigen::Vector3d>& local_angular,
                                     const Eigen::Vector3d& root_linear) {
  if (local_angular.size() != impl_->bodies.size())
    throw std::invalid_argument("humanoid: set_target_velocities needs one angular velocity per segment");
  for (const Eigen::Vector3d& w : local_angular)
    if (!w.allFinite()) throw std::invalid_argument("humanoid: a target velocity is not finite");
  if (!root_linear.allFinite()) throw std::invalid_argument("humanoid: the root's target velocity is not finite");
  impl_->target_omega = local_angular;
  impl_->root_velocity = root_linear;
}

void Humanoid::set_pose(const std::vector<Eigen::Quaterniond>& local, const Eigen::Vector3d& root_position) {
  set_targets(local, root_position);
  Impl& h = *impl_;
  h.target_omega.assign(h.bodies.size(), Eigen::Vector3d::Zero());
  h.root_velocity.setZero();
  const size_t S = h.bodies.size();
  std::vector<Eigen::Matrix3d> G;
  std::vector<Eigen::Vector3d> joint;
  forward(h.spec, h.target, root_position, G, joint);
  for (size_t s = 0; s < S; ++s) {
    const SegmentSpec& g = h.spec.segments[s];
    const Eigen::Vector3d centre = joint[s] + G[s] * (h.rest_centre[s] - (g.joint + h.offset));
    set_body_pose(h.bodies[s], centre, G[s] * h.rest_rotation[s]);
    dBodySetLinearVel(h.bodies[s], 0, 0, 0);
    dBodySetAngularVel(h.bodies[s], 0, 0, 0);
  }
}

void Humanoid::set_limp(bool limp) {
  Impl& h = *impl_;
  if (limp == h.limp) return;
  h.limp = limp;
  const int fmax[3] = {dParamFMax1, dParamFMax2, dParamFMax3}, vel[3] = {dParamVel1, dParamVel2, dParamVel3};
  for (size_t s = 1; s < h.bodies.size(); ++s)
    for (int i = 0; i < 3; ++i) {
      dJointSetAMotorParam(h.motors[s], fmax[i], limp ? 0.0 : 4.0 * h.spec.segments[s].kp);
      dJointSetAMotorParam(h.motors[s], vel[i], 0.0);
    }
  if (h.kinematic_root) {
    if (limp)
      dBodySetDynamic(h.bodies[0]);
    else
      dBodySetKinematic(h.bodies[0]);
  }
  if (h.residual) {
    if (limp)
      dJointDisable(h.residual);
    else
      dJointEnable(h.residual);
  }
  h.power = 0;
}

void Humanoid::set_residual_root(double stiffness, double damping) {
  Impl& h = *impl_;
  if (h.kinematic_root) throw std::invalid_argument("humanoid: a residual root force needs a free root");
  if (!(stiffness > 0) || !(damping >= 0)) throw std::invalid_argument("humanoid: bad residual root gains");
  World::Impl& w = *h.world->impl_;
  if (!h.anchor) {
    h.anchor = dBodyCreate(w.world);
    dBodySetKinematic(h.anchor);
    const dReal* p = dBodyGetPosition(h.bodies[0]);
    dBodySetPosition(h.anchor, p[0], p[1], p[2]);
    dBodySetQuaternion(h.anchor, dBodyGetQuaternion(h.bodies[0]));
    h.residual = dJointCreateFixed(w.world, nullptr);
    dJointAttach(h.residual, h.anchor, h.bodies[0]);
    dJointSetFixed(h.residual);  // holds the root at the anchor's pose as it is now: the two coincide
  }
  // A spring-damper in ODE's implicit form (as the joint motors): ERP = h·k / (h·k + c), CFM = 1 / (h·k + c), the same
  // numbers on the linear (N/m, N·s/m) and the angular rows (N·m/rad, N·m·s/rad).
  const double dt = h.world->options().dt, denominator = dt * stiffness + damping;
  dJointSetFixedParam(h.residual, dParamERP, dt * stiffness / denominator);
  dJointSetFixedParam(h.residual, dParamCFM, 1.0 / denominator);
}

double Humanoid::control_power() const { return impl_->power; }

void Humanoid::apply_control() {
  Impl& h = *impl_;
  const SegmentSpec& root = h.spec.segments[0];
  // A kinematic root, or a free root's residual anchor, goes where the root's target is, moving as the target: the
  // capsule's centre moves as the root joint plus the rotation's sweep of the offset between them.
  const auto place_at_target = [&](dBodyID body) {
    const Eigen::Matrix3d R = h.target[0].toRotationMatrix();
    const Eigen::Vector3d centre = h.root_target + R * (h.rest_centre[0] - (root.joint + h.offset));
    set_body_pose(body, centre, R * h.rest_rotation[0]);
    const Eigen::Vector3d& w = h.target_omega[0];
    const Eigen::Vector3d v = h.root_velocity + w.cross(centre - h.root_target);
    dBodySetLinearVel(body, v.x(), v.y(), v.z());
    dBodySetAngularVel(body, w.x(), w.y(), w.z());
  };
  if (!h.limp) {  // nothing drives a limp body
    if (h.anchor) place_at_target(h.anchor);
    if (h.kinematic_root) place_at_target(h.bodies[0]);
  }
  std::vector<Eigen::Matrix3d> G(h.bodies.size());
  for (size_t s = 0; s < h.bodies.size(); ++s) G[s] = h.global(int(s));
  // The joint angles the stops compare with: the local rotation's rotation vector in the parent's rest frame.
  const int fmax[3] = {dParamFMax1, dParamFMax2, dParamFMax3};
  for (size_t s = 1; s < h.bodies.size(); ++s) {
    if (!h.limited[s]) continue;
    const SegmentSpec& g = h.spec.segments[s];
    const Eigen::Vector3d angle = rotation_vector(G[size_t(g.parent)].transpose() * G[s]);
    for (int i = 0; i < 3; ++i) {
      dJointSetAMotorAngle(h.motors[s], i, -angle[i]);  // ODE's sign: see the stops
      // At a stop ODE applies a powered axis's whole force cap as an explicit torque (joint.cpp, addLimot), which
      // light segments do not survive: the motor is off on an axis at its limit, and the stop holds it there.
      const bool at_stop = angle[i] >= g.limit_hi[i] || angle[i] <= g.limit_lo[i];
      if (!h.limp) dJointSetAMotorParam(h.motors[s], fmax[i], at_stop ? 0.0 : 4.0 * g.kp);
    }
  }
  if (h.limp) return;
  const double dt = h.world->options().dt;
  const int vel[3] = {dParamVel1, dParamVel2, dParamVel3};
  h.power = 0;
  for (size_t s = 1; s < h.bodies.size(); ++s) {
    const SegmentSpec& g = h.spec.segments[s];
    const dBodyID parent = h.bodies[size_t(g.parent)];
    const Eigen::Matrix3d wanted = G[size_t(g.parent)] * h.target[s].toRotationMatrix();
    const Eigen::Vector3d e_world = rotation_vector(wanted * G[s].transpose());
    const Eigen::Vector3d e = G[size_t(g.parent)].transpose() * e_world;  // the motor's axes: the parent's rest frame
    const double denominator = dt * g.kp + g.kd;
    const Eigen::Vector3d& w = h.target_omega[s];  // ω*, in the same frame
    for (int i = 0; i < 3; ++i) dJointSetAMotorParam(h.motors[s], vel[i], -(g.kp * e[i] + g.kd * w[i]) / denominator);
    const dReal *wc = dBodyGetAngularVel(h.bodies[s]), *wp = dBodyGetAngularVel(parent);
    const Eigen::Vector3d relative(wc[0] - wp[0], wc[1] - wp[1], wc[2] - wp[2]);
    h.power += std::abs((g.kp * e_world - g.kd * relative).dot(relative));
  }
}

std::vector<Eigen::Quaterniond> Humanoid::local_rotations() const {
  const Impl& h = *impl_;
  std::vector<Eigen::Quaterniond> out;
  for (size_t s = 0; s < h.bodies.size(); ++s) {
    const int p = h.spec.segments[s].parent;
    const Eigen::Matrix3d G = h.global(int(s));
    out.emplace_back(p < 0 ? G : Eigen::Matrix3d(h.global(p).transpose() * G));
  }
  return out;
}

Eigen::Quaterniond Humanoid::global_rotation(int segment) const { return Eigen::Quaterniond(impl_->global(segment)); }

Eigen::Vector3d Humanoid::joint_position(int segment) const {
  const Impl& h = *impl_;
  const SegmentSpec& g = h.spec.segments[size_t(segment)];
  const int s = segment;
  // The joint's rest point in the segment's own body frame, carried by the body now.
  const Eigen::Vector3d local =
      h.rest_rotation[size_t(s)].transpose() * (g.joint + h.offset - h.rest_centre[size_t(s)]);
  return body_position(h.bodies[size_t(s)]) + body_rotation(h.bodies[size_t(s)]) * local;
}

double Humanoid::total_mass() const { return impl_->spec.total_mass(); }

}  // namespace stacom::physics
