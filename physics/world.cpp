// physics/world.cpp — see world.h.
#include "physics/world.h"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>
#include <string>

#include "physics/ode_runtime.h"
#include "physics/world_internal.h"

namespace stacom::physics {

namespace {

// Every thread that touches a world needs its own ODE data, allocated once and released when the thread ends.
struct ThreadData {
  bool allocated = false;
  ~ThreadData() {
    if (allocated) dCleanupODEAllDataForThread();
  }
};
}  // namespace

void ensure_thread_data() {
  thread_local ThreadData data;
  if (!data.allocated) {
    if (!ensure_ode_initialised() || !dAllocateODEDataForThread(dAllocateMaskAll))
      throw std::runtime_error("physics: ODE could not allocate its data for this thread");
    data.allocated = true;
  }
}

World::World(const WorldOptions& options) : impl_(std::make_unique<Impl>()) {
  ensure_thread_data();
  Impl& w = *impl_;
  w.options = options;
  if (!(options.dt > 0) || options.solver_iterations < 1 || options.max_contacts < 1 ||
      !(options.max_correcting_velocity > 0))
    throw std::invalid_argument(
        "physics: the world needs dt > 0, >= 1 solver iteration, >= 1 contact and a positive correcting velocity");
  w.world = dWorldCreate();
  w.space = dSimpleSpaceCreate(nullptr);  // collides in the order geometries were added: repeatable
  w.contacts = dJointGroupCreate(0);
  w.threading = dThreadingAllocateSelfThreadedImplementation();
  dWorldSetStepThreadingImplementation(w.world, dThreadingImplementationGetFunctions(w.threading), w.threading);
  dWorldSetGravity(w.world, options.gravity.x(), options.gravity.y(), options.gravity.z());
  dWorldSetQuickStepNumIterations(w.world, options.solver_iterations);
  dWorldSetERP(w.world, 0.2);
  dWorldSetCFM(w.world, 1e-5);
  dWorldSetContactSurfaceLayer(w.world, 0.0005);
  dWorldSetContactMaxCorrectingVel(w.world, options.max_correcting_velocity);
  w.ground = dCreatePlane(w.space, 0, 1, 0, options.ground_height);
}

World::~World() {
  Impl& w = *impl_;
  dJointGroupDestroy(w.contacts);
  dSpaceDestroy(w.space);  // destroys the geometries it holds
  for (Impl::TriMesh& t : w.trimeshes) dGeomTriMeshDataDestroy(t.data);
  dWorldSetStepThreadingImplementation(w.world, nullptr, nullptr);
  dWorldDestroy(w.world);
  dThreadingFreeImplementation(w.threading);
}

namespace {

// A rigid body's mass of `mass` kg with `inertia` about its centre of mass. Throws for an inertia no body has.
dMass rigid_mass(double mass, const Eigen::Matrix3d& inertia) {
  dMass m;
  dMassSetParameters(&m, mass, 0, 0, 0, inertia(0, 0), inertia(1, 1), inertia(2, 2), inertia(0, 1), inertia(0, 2),
                     inertia(1, 2));
  if (!dMassCheck(&m)) throw std::invalid_argument("physics: the inertia is not that of a rigid body");
  return m;
}

}  // namespace

int World::Impl::attach(World& world, dGeomID geom, const dMass& m, const Eigen::Vector3d& centre,
                        const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation) {
  dBodyID body = dBodyCreate(this->world);
  dBodySetMass(body, &m);
  dGeomSetBody(geom, body);
  bodies.push_back(body);
  geoms.push_back(geom);
  this->centre.push_back(centre);
  WorldState all = world.save();
  all.back().position = position;
  all.back().orientation = orientation.normalized();
  world.restore(all);
  return int(bodies.size()) - 1;
}

int World::add_box(const Eigen::Vector3d& size, double mass, const Eigen::Vector3d& position,
                   const Eigen::Quaterniond& orientation) {
  if (!(size.minCoeff() > 0) || !(mass > 0) || !position.allFinite())
    throw std::invalid_argument("physics: a box needs positive sizes and mass and a finite position");
  Impl& w = *impl_;
  dMass m;
  dMassSetBoxTotal(&m, mass, size.x(), size.y(), size.z());
  return w.attach(*this, dCreateBox(w.space, size.x(), size.y(), size.z()), m, Eigen::Vector3d::Zero(), position,
                  orientation);
}

int World::add_convex(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& triangles,
                      double mass, const Eigen::Vector3d& centre_of_mass, const Eigen::Matrix3d& inertia,
                      const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation) {
  if (vertices.size() < 4 || triangles.size() < 4 || !(mass > 0) || !centre_of_mass.allFinite() ||
      !inertia.allFinite() || !position.allFinite())
    throw std::invalid_argument("physics: a convex body needs a closed hull, a positive mass and finite properties");
  const dMass m = rigid_mass(mass, inertia);  // checked before any geometry enters the space
  Impl& w = *impl_;
  // ODE puts a body's origin at its centre of mass: the hull is given relative to it.
  Impl::Convex hull;
  for (const Eigen::Vector3d& v : vertices) {
    if (!v.allFinite()) throw std::invalid_argument("physics: a hull vertex is not finite");
    for (int c = 0; c < 3; ++c) hull.points.push_back(v[c] - centre_of_mass[c]);
  }
  for (const auto& t : triangles) {
    for (int k : t)
      if (k < 0 || k >= int(vertices.size())) throw std::invalid_argument("physics: a hull index is out of range");
    const Eigen::Vector3d a = vertices[size_t(t[0])] - centre_of_mass, b = vertices[size_t(t[1])] - centre_of_mass,
                          c = vertices[size_t(t[2])] - centre_of_mass;
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-15) continue;  // a degenerate sliver of the hull
    n.normalize();
    hull.planes.insert(hull.planes.end(), {n.x(), n.y(), n.z(), n.dot(a)});
    hull.polygons.insert(hull.polygons.end(), {3u, unsigned(t[0]), unsigned(t[1]), unsigned(t[2])});
  }
  w.convex.push_back(std::move(hull));
  Impl::Convex& stored = w.convex.back();
  dGeomID geom = dCreateConvex(w.space, stored.planes.data(), unsigned(stored.planes.size() / 4), stored.points.data(),
                               unsigned(stored.points.size() / 3), stored.polygons.data());
  return w.attach(*this, geom, m, centre_of_mass, position, orientation);
}

int World::add_trimesh(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& triangles,
                       double mass, const Eigen::Vector3d& centre_of_mass, const Eigen::Matrix3d& inertia,
                       const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation) {
  if (vertices.size() < 3 || triangles.empty() || !(mass > 0) || !centre_of_mass.allFinite() || !inertia.allFinite() ||
      !position.allFinite())
    throw std::invalid_argument("physics: a trimesh body needs triangles, a positive mass and finite properties");
  const dMass m = rigid_mass(mass, inertia);
  Impl& w = *impl_;
  Impl::TriMesh mesh;
  for (const Eigen::Vector3d& v : vertices) {
    if (!v.allFinite()) throw std::invalid_argument("physics: a mesh vertex is not finite");
    for (int c = 0; c < 3; ++c) mesh.points.push_back(v[c] - centre_of_mass[c]);  // ODE's origin: the centre of mass
  }
  for (const auto& t : triangles)
    for (int k : t) {
      if (k < 0 || k >= int(vertices.size())) throw std::invalid_argument("physics: a mesh index is out of range");
      mesh.indices.push_back(dTriIndex(k));
    }
  w.trimeshes.push_back(std::move(mesh));
  Impl::TriMesh& stored = w.trimeshes.back();
  stored.data = dGeomTriMeshDataCreate();
  dGeomTriMeshDataBuildDouble(stored.data, stored.points.data(), 3 * sizeof(dReal), int(stored.points.size() / 3),
                              stored.indices.data(), int(stored.indices.size()), 3 * sizeof(dTriIndex));
  return w.attach(*this, dCreateTriMesh(w.space, stored.data, nullptr, nullptr, nullptr), m, centre_of_mass, position,
                  orientation);
}

void World::step() {
  ensure_thread_data();
  Impl& w = *impl_;
  w.ground_feedback.clear();
  w.watched_feedback.clear();
  w.ground_watched.clear();
  w.watched_depth = 0;
  dSpaceCollide(w.space, &w, &Impl::near);
  dWorldQuickStep(w.world, w.options.dt);
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  // On the body's side: ODE fills the feedback of the joint's attached body (the ground has none; the other stays 0).
  for (const dJointFeedback& fb : w.ground_feedback)
    f += Eigen::Vector3d(fb.f1[0] + fb.f2[0], fb.f1[1] + fb.f2[1], fb.f1[2] + fb.f2[2]);
  for (const dJointFeedback* fb : w.ground_watched)
    f += Eigen::Vector3d(fb->f1[0] + fb->f2[0], fb->f1[1] + fb->f2[1], fb->f1[2] + fb->f2[2]);
  w.last_ground_force = f;
  Eigen::Vector3d g = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
  const auto vec = [](const dVector3 v) { return Eigen::Vector3d(v[0], v[1], v[2]); };
  for (const Impl::Watched& x : w.watched_feedback) {
    const dJointFeedback& fb = x.feedback;
    if (x.side == 0) {
      g += vec(fb.f1) + vec(fb.f2);
      torque += vec(fb.t1) + vec(fb.t2);
    } else {
      g += x.side == 2 ? vec(fb.f2) : vec(fb.f1);
      torque += x.side == 2 ? vec(fb.t2) : vec(fb.t1);
    }
  }
  w.last_watched_force = g;
  w.last_watched_torque = torque;
  dJointGroupEmpty(w.contacts);
}

void World::steps(int count) {
  for (int i = 0; i < count; ++i) step();
}

WorldState World::save() const {
  WorldState out;
  for (int i = 0; i < bodies(); ++i) out.push_back(body(i));
  return out;
}

void World::restore(const WorldState& state) {
  Impl& w = *impl_;
  if (state.size() != w.bodies.size())
    throw std::invalid_argument("physics: restore() with " + std::to_string(state.size()) + " bodies, the world has " +
                                std::to_string(w.bodies.size()));
  for (size_t i = 0; i < state.size(); ++i) {
    const BodyState& s = state[i];
    const Eigen::Vector3d origin = s.position + s.orientation.normalized().toRotationMatrix() * w.centre[i];
    dBodySetPosition(w.bodies[i], origin.x(), origin.y(), origin.z());
    const dReal q[4] = {s.orientation.w(), s.orientation.x(), s.orientation.y(), s.orientation.z()};
    dBodySetQuaternion(w.bodies[i], q);
    dBodySetLinearVel(w.bodies[i], s.linear.x(), s.linear.y(), s.linear.z());
    dBodySetAngularVel(w.bodies[i], s.angular.x(), s.angular.y(), s.angular.z());
    dBodySetForce(w.bodies[i], 0, 0, 0);
    dBodySetTorque(w.bodies[i], 0, 0, 0);
  }
}

BodyState World::body(int index) const {
  if (index < 0 || index >= int(impl_->bodies.size())) throw std::out_of_range("physics: no such body");
  const dBodyID b = impl_->bodies[size_t(index)];
  const dReal* p = dBodyGetPosition(b);
  const dReal* q = dBodyGetQuaternion(b);  // (w, x, y, z)
  const dReal* v = dBodyGetLinearVel(b);
  const dReal* a = dBodyGetAngularVel(b);
  BodyState s;
  s.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  // ODE's origin is the centre of mass; the state is the body frame's origin.
  s.position = Eigen::Vector3d(p[0], p[1], p[2]) - s.orientation.toRotationMatrix() * impl_->centre[size_t(index)];
  s.linear = {v[0], v[1], v[2]};
  s.angular = {a[0], a[1], a[2]};
  return s;
}

int World::bodies() const { return int(impl_->bodies.size()); }

Eigen::Vector3d World::ground_force() const { return impl_->last_ground_force; }

void World::watch(int index) {
  if (index < 0 || index >= int(impl_->bodies.size())) throw std::out_of_range("physics: no such body to watch");
  impl_->watched = impl_->bodies[size_t(index)];
}
Eigen::Vector3d World::watched_force() const { return impl_->last_watched_force; }
double World::watched_depth() const { return impl_->watched_depth; }
Eigen::Vector3d World::watched_torque() const { return impl_->last_watched_torque; }

double World::penetration(int index) const {
  const Impl& w = *impl_;
  if (index < 0 || index >= int(w.bodies.size())) throw std::out_of_range("physics: no such body");
  const dGeomID mine = w.geoms[size_t(index)];
  std::vector<dContactGeom> contact(static_cast<size_t>(w.options.max_contacts));
  double total = 0;
  for (size_t i = 0; i < w.geoms.size(); ++i) {
    if (int(i) == index) continue;
    const int n = dCollide(mine, w.geoms[i], w.options.max_contacts, contact.data(), sizeof(dContactGeom));
    double deepest = 0;
    for (int k = 0; k < n; ++k) deepest = std::max(deepest, double(contact[size_t(k)].depth));
    total += deepest;
  }
  return total;
}

bool World::finite() const {
  for (const BodyState& s : save())
    if (!s.position.allFinite() || !s.orientation.coeffs().allFinite() || !s.linear.allFinite() ||
        !s.angular.allFinite())
      return false;
  return true;
}

std::string World::blow_up(double max_speed, double max_spin, double max_depth) const {
  const WorldState all = save();
  for (size_t i = 0; i < all.size(); ++i) {
    const BodyState& b = all[i];
    const std::string which = "body " + std::to_string(i);
    if (!b.position.allFinite() || !b.orientation.coeffs().allFinite() || !b.linear.allFinite() ||
        !b.angular.allFinite())
      return which + ": a non-finite state";
    if (b.linear.norm() > max_speed) return which + ": moving at " + std::to_string(b.linear.norm()) + " m/s";
    if (b.angular.norm() > max_spin) return which + ": spinning at " + std::to_string(b.angular.norm()) + " rad/s";
    if (b.position.y() < impl_->options.ground_height - max_depth) return which + ": through the ground";
  }
  return {};
}

const WorldOptions& World::options() const { return impl_->options; }

}  // namespace stacom::physics
