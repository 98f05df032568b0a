// tests/physics/test_tracking.cpp — the physical check of a motion: people tracking their motion under PD and a
// free object. An object left resting is held (it stays where the motion has it, its contact forces balance its
// weight); an object the motion lifts while nobody holds it falls, and the check says so.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/geometry/primitives.h"
#include "engine/stability/humanoid_spec.h"
#include "engine/stability/object_body.h"
#include "engine/stability/physical_check.h"
#include "physics/tracking.h"

using namespace stacom;

namespace {

// A person standing still (arms down) `x` metres along +X, soles on the ground, for T frames.
physics::TrackedPerson standing_person(double x, size_t T) {
  float betas[10] = {};
  physics::TrackedPerson p;
  p.spec = stability::humanoid_spec(body::default_body_model(), betas, 10);
  double lowest = 1e9;
  for (const auto& g : p.spec.segments) lowest = std::min({lowest, g.a.y() - g.radius, g.b.y() - g.radius});
  std::vector<Eigen::Quaterniond> pose(p.spec.segments.size(), Eigen::Quaterniond::Identity());
  pose[16] = Eigen::AngleAxisd(-1.3, Eigen::Vector3d::UnitZ());
  pose[17] = Eigen::AngleAxisd(1.3, Eigen::Vector3d::UnitZ());
  p.local.assign(T, pose);
  p.root.assign(T, p.spec.segments[0].joint + Eigen::Vector3d(x, -lowest + 0.002, 0));
  return p;
}

physics::TrackedObject box_object(size_t T, double lift) {
  physics::TrackedObject o = stability::tracked_object(stability::object_body(geometry::box_mesh({0.6, 0.45, 0.4})));
  for (size_t t = 0; t < T; ++t) {
    const double u = std::min(1.0, double(t) / 30.0);  // lifted by `lift` over the first second
    o.position.emplace_back(0, 0.225 + lift * u * u * (3 - 2 * u), 0);
    o.orientation.push_back(Eigen::Quaterniond::Identity());
  }
  return o;
}

}  // namespace

TEST_CASE("tracking: an object left resting is held and its contact forces balance its weight") {
  const size_t T = 60;
  const std::vector<physics::TrackedPerson> people = {standing_person(1.5, T), standing_person(-1.5, T)};
  const physics::TrackingReport r = physics::simulate_tracking(people, box_object(T, 0.0));
  CHECK(r.failure.empty());
  REQUIRE(r.frames.size() == T - 1);
  MESSAGE("resting: held " << r.held_share << ", position error mean " << r.mean_position_error << " m, force balance "
                           << r.mean_force_balance);
  CHECK(r.held_share == 1.0);
  CHECK(r.max_position_error < 0.01);
  CHECK(r.mean_force_balance < 0.05);
  CHECK(r.max_depth == 0.0);  // nobody touches it
}

TEST_CASE("tracking: an object the motion lifts while nobody holds it falls, and the check says so") {
  const size_t T = 60;
  const std::vector<physics::TrackedPerson> people = {standing_person(1.5, T), standing_person(-1.5, T)};
  const physics::TrackingReport r = physics::simulate_tracking(people, box_object(T, 0.5));
  MESSAGE("unheld lift: held " << r.held_share << ", position error max " << r.max_position_error
                               << " m, force balance " << r.mean_force_balance);
  CHECK(r.held_share < 0.3);
  CHECK(r.max_position_error > 0.4);
  // While the motion accelerates it (the first second), its contacts (the ground's) cannot: up to 0.3 g unexplained.
  double worst = 0;
  for (const auto& f : r.frames)
    if (std::isfinite(f.force_balance)) worst = std::max(worst, f.force_balance);
  MESSAGE("unheld lift: worst force balance " << worst);
  CHECK(worst > 0.2);
  CHECK_THROWS_AS(physics::simulate_tracking({standing_person(1.5, 10)}, box_object(20, 0.0)), std::invalid_argument);
}
