// physics/world_internal.h — the ODE handles behind World, for the files of physics/ that build on a world
// (humanoid.cpp). Not part of the module's interface.
#pragma once

#include <ode/ode.h>

#include <algorithm>
#include <deque>
#include <vector>

#include "physics/world.h"

namespace stacom::physics {

// Allocates this thread's ODE data once (released when the thread ends). Throws std::runtime_error.
void ensure_thread_data();

struct World::Impl {
  WorldOptions options;
  dWorldID world = nullptr;
  dSpaceID space = nullptr;
  dJointGroupID contacts = nullptr;
  dThreadingImplementationID threading = nullptr;
  dGeomID ground = nullptr;
  std::vector<dBodyID> bodies;
  std::vector<dGeomID> geoms;
  std::vector<Eigen::Vector3d> centre;  // per body: its centre of mass in its own frame (ODE's body origin)
  struct Convex {                       // the hull data ODE reads for the geometry's lifetime
    std::vector<dReal> planes, points;
    std::vector<unsigned int> polygons;
  };
  std::deque<Convex> convex;
  struct TriMesh {  // the triangle data ODE reads for the geometry's lifetime
    std::vector<dReal> points;
    std::vector<dTriIndex> indices;
    dTriMeshDataID data = nullptr;
  };
  std::deque<TriMesh> trimeshes;
  std::deque<dJointFeedback> ground_feedback;  // a deque: the joints keep pointers into it while it grows
  dBodyID watched = nullptr;                   // the body whose contact forces are summed (the carried object)
  struct Watched {
    dJointFeedback feedback{};
    int side = 0;  // 1: the force on the joint's first body, 2: on its second, 0: either (the other is the ground)
  };
  std::deque<Watched> watched_feedback;
  std::vector<const dJointFeedback*> ground_watched;  // the watched body's ground contacts (in ground_force too)
  double watched_depth = 0;  // the deepest contact of the watched body with another body in the last step, m
  Eigen::Vector3d last_ground_force = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_watched_force = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_watched_torque = Eigen::Vector3d::Zero();

  static void near(void* data, dGeomID a, dGeomID b) { static_cast<Impl*>(data)->collide(a, b); }

  // A new body of mass `m` carrying `geom`, whose origin (ODE's: the centre of mass) is `centre` in the body's own
  // frame, posed with its frame's origin at `position`; returns its index (world.cpp).
  int attach(World& world, dGeomID geom, const dMass& m, const Eigen::Vector3d& centre, const Eigen::Vector3d& position,
             const Eigen::Quaterniond& orientation);

  void collide(dGeomID a, dGeomID b) {
    dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
    if (ba && bb && dAreConnectedExcluding(ba, bb, dJointTypeContact)) return;
    // Geometries of one humanoid (the same non-null group in their data) do not collide with each other.
    if (dGeomGetData(a) != nullptr && dGeomGetData(a) == dGeomGetData(b)) return;
    std::vector<dContact> contact(static_cast<size_t>(options.max_contacts));
    const int n = dCollide(a, b, options.max_contacts, &contact[0].geom, sizeof(dContact));
    for (int i = 0; i < n; ++i) {
      dContact& c = contact[size_t(i)];
      c.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
      c.surface.mu = options.friction;
      c.surface.soft_erp = options.contact_erp;
      c.surface.soft_cfm = options.contact_cfm;
      dJointID j = dJointCreateContact(world, contacts, &c);
      dJointAttach(j, ba, bb);
      if (a == ground || b == ground) {
        ground_feedback.emplace_back();
        dJointSetFeedback(j, &ground_feedback.back());
      }
      if (watched && (ba == watched || bb == watched)) {
        const bool on_ground = a == ground || b == ground;
        if (!on_ground) watched_depth = std::max(watched_depth, double(c.geom.depth));
        // A joint has one feedback: a ground contact of the watched body reads it as the ground's does.
        if (on_ground) {
          watched_feedback.push_back({dJointFeedback{}, 0});
          ground_feedback.pop_back();
          ground_watched.push_back(&watched_feedback.back().feedback);
        } else {
          watched_feedback.push_back({dJointFeedback{}, ba == watched ? 1 : 2});
        }
        dJointSetFeedback(j, &watched_feedback.back().feedback);
      }
    }
  }
};

}  // namespace stacom::physics
