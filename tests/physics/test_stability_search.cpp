// tests/physics/test_stability_search.cpp — the stability stage's search for one frame: it lowers the cost it is
// given, the same seed gives the same bits, a blow-up or a bad input falls back cleanly, and the paper's cost of a
// box resting between two people standing still is small (its force balance holds, nobody works).
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/geometry/primitives.h"
#include "engine/stability/humanoid_spec.h"
#include "engine/stability/object_body.h"
#include "engine/stability/physical_check.h"
#include "engine/stability/stage.h"
#include "physics/stability_search.h"

using namespace stacom;

namespace {

struct Scene {
  physics::HumanoidSpec spec;
  std::array<physics::StabilityPerson, 2> people;
  physics::TrackedObject object;
};

// Two people standing 1.2 m apart facing each other across a 0.6 m box resting on the ground, arms forward; the
// first person's left hand is asked to be `lift` metres above where it is.
Scene standing_scene(double lift) {
  Scene s;
  float betas[10] = {};
  s.spec = stability::humanoid_spec(body::default_body_model(), betas, 10);
  double lowest = 1e9;
  for (const auto& g : s.spec.segments) lowest = std::min({lowest, g.a.y() - g.radius, g.b.y() - g.radius});
  for (int p = 0; p < 2; ++p) {
    physics::StabilityPerson& person = s.people[size_t(p)];
    person.spec = &s.spec;
    std::vector<Eigen::Quaterniond> pose(s.spec.segments.size(), Eigen::Quaterniond::Identity());
    pose[0] = Eigen::AngleAxisd(p == 0 ? 0.0 : 3.14159265358979, Eigen::Vector3d::UnitY());
    pose[16] = Eigen::AngleAxisd(-1.2, Eigen::Vector3d::UnitZ());
    pose[17] = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitZ());
    person.start_local = person.target_local = pose;
    const Eigen::Vector3d root = s.spec.segments[0].joint + Eigen::Vector3d(0, -lowest + 0.002, p == 0 ? -0.9 : 0.9);
    person.start_root = person.target_root = root;
    person.wrist_segment = {stability::kLeftWrist, stability::kRightWrist};
    const std::vector<Eigen::Vector3d> joints = physics::pose_joint_positions(s.spec, pose, root);
    if (p == 0) {
      person.contact_valid = {true, false};
      person.contact_point[0] = joints[size_t(stability::kLeftWrist)] + Eigen::Vector3d(0, lift, 0);
    }
  }
  s.object = stability::tracked_object(stability::object_body(geometry::box_mesh({0.6, 0.45, 0.4})));
  for (int k = 0; k < 3; ++k) {
    s.object.position.emplace_back(0, 0.225, 0);
    s.object.orientation.push_back(Eigen::Quaterniond::Identity());
  }
  return s;
}

physics::StabilitySearchOptions release_search(int generations) {
  physics::StabilitySearchOptions o = stability::stage_options_for(stability::PhysicsPreset::Release).search;
  o.generations = generations;
  o.weights.wrist_shell = 0.0;  // the wrist on the point, to make the test's target exact
  return o;
}

bool same_pose(const physics::StabilityFrameResult& a, const physics::StabilityFrameResult& b) {
  for (size_t p = 0; p < 2; ++p) {
    if (a.root[p] != b.root[p] || a.local[p].size() != b.local[p].size()) return false;
    for (size_t s = 0; s < a.local[p].size(); ++s)
      if (a.local[p][s].coeffs() != b.local[p][s].coeffs()) return false;
  }
  return true;
}

}  // namespace

TEST_CASE(
    "stability search: CMA-ES lowers the release cost of a hand asked 12 cm higher; the same seed, the same bits") {
  const Scene s = standing_scene(0.12);
  const physics::StabilitySearchOptions o = release_search(10);
  const physics::StabilityFrameResult a = physics::optimise_frame(s.people, s.object, o);
  MESSAGE("unrefined cost " << a.unrefined_cost << ", best " << a.best_cost << " after " << a.rollouts << " rollouts ("
                            << a.failed << " failed, " << a.world_steps << " world steps)");
  REQUIRE(a.refined);
  CHECK(a.rollouts == 10 * o.population);
  CHECK(a.world_steps == int64_t(a.rollouts + 1) * (o.control_steps + o.lookahead_steps));
  CHECK(a.unrefined_cost > 80 * 0.09);  // the wrist term alone: 80 per metre off, the hand ~0.12 m off
  CHECK(a.best_cost < 0.5 * a.unrefined_cost);
  CHECK(a.search_improved);
  const physics::StabilityFrameResult again = physics::optimise_frame(s.people, s.object, o);
  CHECK(again.best_cost == a.best_cost);
  CHECK(same_pose(a, again));
  physics::StabilitySearchOptions other = o;
  other.seed = o.seed + 1;
  CHECK(physics::optimise_frame(s.people, s.object, other).best_cost != a.best_cost);
}

TEST_CASE("stability search: the paper's cost of a box resting between two people standing still is small") {
  const Scene s = standing_scene(0.0);
  physics::StabilitySearchOptions o = stability::stage_options_for(stability::PhysicsPreset::Paper).search;
  o.generations = 2;
  const physics::StabilityFrameResult r = physics::optimise_frame(s.people, s.object, o);
  MESSAGE("paper cost at rest: unrefined " << r.unrefined_cost << ", best of " << r.rollouts << ": " << r.best_cost);
  REQUIRE(r.refined);
  CHECK(r.failure.empty());
  // The box's weight is balanced by the ground (force term ≈ 0), it does not turn, and the people's PD barely
  // moves them in one frame: body and energy terms well under 1.
  CHECK(r.unrefined_cost < 0.2);
  // Every searched residual moves the people off their targets (σ 0.3 rad): the Δ = 0 rollout stays the best.
  CHECK(r.best_cost == r.unrefined_cost);
  CHECK_FALSE(r.search_improved);
}

TEST_CASE("stability search: a blow-up or an exploding gain falls back cleanly; non-finite inputs are refused") {
  Scene s = standing_scene(0.12);
  physics::StabilitySearchOptions o = release_search(2);
  o.max_speed = 1e-9;  // every rollout "blows up" at its first step
  const physics::StabilityFrameResult none = physics::optimise_frame(s.people, s.object, o);
  CHECK_FALSE(none.refined);
  CHECK(none.failed == none.rollouts);
  CHECK(none.unrefined_cost == std::numeric_limits<double>::infinity());
  CHECK(none.failure.find("no rollout finished") != std::string::npos);

  // Gains a million times too high on the arms: whatever ODE makes of them, nothing non-finite comes out.
  for (auto& g : s.spec.segments)
    if (g.name.find("elbow") != std::string::npos || g.name.find("shoulder") != std::string::npos) g.kp *= 1e6;
  const physics::StabilityFrameResult wild = physics::optimise_frame(s.people, s.object, release_search(2));
  MESSAGE("exploding gains: refined " << wild.refined << ", " << wild.failed << " of " << wild.rollouts
                                      << " rollouts failed: " << wild.failure);
  if (wild.refined) {
    CHECK(std::isfinite(wild.best_cost));
    for (size_t p = 0; p < 2; ++p) {
      CHECK(wild.root[p].allFinite());
      for (const Eigen::Quaterniond& q : wild.local[p]) CHECK(q.coeffs().allFinite());
    }
  } else {
    CHECK_FALSE(wild.failure.empty());
  }

  Scene bad = standing_scene(0.12);
  bad.people[1].target_local[5].coeffs().setConstant(std::numeric_limits<double>::quiet_NaN());
  CHECK_THROWS_AS(physics::optimise_frame(bad.people, bad.object, release_search(1)), std::invalid_argument);
  Scene no_object = standing_scene(0.12);
  no_object.object.position.pop_back();
  CHECK_THROWS_AS(physics::optimise_frame(no_object.people, no_object.object, release_search(1)),
                  std::invalid_argument);
}
