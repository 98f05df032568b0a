// tests/physics/test_object_body.cpp — the carried object as a physics body: the release's box001 (an open mesh:
// its hull's mass properties) dropped onto the ground comes to rest on its hull, held by m·g within 1 %.
#include <doctest/doctest.h>

#include <cmath>

#include "engine/geometry/mesh.h"
#include "engine/geometry/primitives.h"
#include "engine/stability/object_body.h"
#include "engine/stability/physical_check.h"
#include "physics/world.h"
#include "tests/test_support.h"

using namespace stacom;

namespace {

// Dropped 0.2 m, tilted: the object (as its hull, or as its mesh with `trimesh`) settles on the ground.
void drop_and_rest(const geometry::TriMesh& mesh, const std::string& what, bool trimesh = false) {
  const stability::ObjectBody body = stability::object_body(mesh);
  CHECK(body.mass == doctest::Approx(stability::kDefaultObjectMass));
  double lowest = 1e9;
  for (const auto& v : body.hull_vertices) lowest = std::min(lowest, v.y());
  physics::World world;
  const Eigen::Quaterniond tilt(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()));
  physics::TrackedObject object = stability::tracked_object(body);
  object.trimesh = trimesh;
  physics::add_object(world, object, Eigen::Vector3d(0.3, 0.2 - lowest, -0.1), tilt);
  world.steps(480);  // falls 0.2 m, settles
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < 120; ++i) {
    world.step();
    mean += world.ground_force() / 120.0;
  }
  const physics::BodyState s = world.body(0);
  double rest_low = 1e9;
  for (const auto& v : body.hull_vertices) rest_low = std::min(rest_low, (s.position + s.orientation * v).y());
  MESSAGE(what << ": ground force " << mean.y() << " N for m·g " << body.mass * 9.81 << " N; lowest hull point "
               << rest_low << " m");
  CHECK(std::fabs(mean.y() - body.mass * 9.81) < 0.01 * body.mass * 9.81);
  CHECK(std::fabs(rest_low) < 0.005);
  CHECK(s.linear.norm() < 0.01);
}

}  // namespace

TEST_CASE("object body: a procedural box and the release's box001 rest on the ground, held by m·g") {
  drop_and_rest(geometry::box_mesh({0.6, 0.45, 0.4}), "box 0.6 x 0.45 x 0.4");
  const auto path = test::shared_data("stacom_test01/box001.obj");
  if (!path) return;
  const geometry::LoadedMesh box001 = geometry::load_mesh(*path);
  const stability::ObjectBody body = stability::object_body(box001.mesh);
  CHECK_FALSE(body.warnings.empty());  // not watertight: its hull's mass properties
  drop_and_rest(box001.mesh, "box001");
}

TEST_CASE("object body: as a trimesh (the mesh itself, open ones too) it rests held by m·g as well") {
  drop_and_rest(geometry::box_mesh({0.6, 0.45, 0.4}), "box as trimesh", true);
  const auto path = test::shared_data("stacom_test01/box001.obj");
  if (!path) return;
  drop_and_rest(geometry::load_mesh(*path).mesh, "box001 as trimesh", true);
}

TEST_CASE("object body: mass by density, and bad input refused") {
  const stability::ObjectBody dense = stability::object_body(geometry::box_mesh({0.5, 0.5, 0.5}), 0, 200);
  CHECK(dense.mass == doctest::Approx(200 * 0.125).epsilon(1e-6));
  CHECK(dense.inertia(0, 0) == doctest::Approx(dense.mass * (0.25 + 0.25) / 12).epsilon(1e-6));
  CHECK_THROWS_AS(stability::object_body(geometry::box_mesh({0.5, 0.5, 0.5}), 0, 0), std::invalid_argument);
  physics::World world;
  CHECK_THROWS_AS(
      world.add_convex({}, {}, 1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()),
      std::invalid_argument);
}
