// tests/physics/test_humanoid.cpp — humanoids built from the body model: mass and segment lengths follow the betas,
// and under PD with the root kinematic a person holds a standing pose on the ground for 5 s.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/stability/humanoid_spec.h"
#include "physics/humanoid.h"
#include "physics/world.h"

using namespace stacom;

namespace {

physics::HumanoidSpec spec_for(float beta0) {
  float betas[10] = {};
  betas[0] = beta0;
  return stability::humanoid_spec(body::default_body_model(), betas, 10);
}

double leg_length(const physics::HumanoidSpec& s) {  // hip → knee → ankle, left
  return (s.segments[4].joint - s.segments[1].joint).norm() + (s.segments[7].joint - s.segments[4].joint).norm();
}

double lowest_point(const physics::HumanoidSpec& s) {
  double y = 1e9;
  for (const auto& g : s.segments) y = std::min({y, g.a.y() - g.radius, g.b.y() - g.radius});
  return y;
}

}  // namespace

TEST_CASE("humanoid: the stand-in body's segments, masses about 70 kg, following the betas") {
  const physics::HumanoidSpec mean = spec_for(0.f), big = spec_for(2.f), small = spec_for(-2.f);
  REQUIRE(mean.segments.size() == 22);
  CHECK(mean.segments[0].parent == -1);
  for (size_t s = 1; s < mean.segments.size(); ++s) CHECK(mean.segments[s].parent < int(s));
  MESSAGE("mass: beta0 = -2: " << small.total_mass() << " kg, 0: " << mean.total_mass()
                               << " kg, +2: " << big.total_mass() << " kg; leg " << leg_length(small) << " / "
                               << leg_length(mean) << " / " << leg_length(big) << " m");
  CHECK(mean.total_mass() > 55);
  CHECK(mean.total_mass() < 85);
  // The first shape component changes size: mass and leg length move with it, one way.
  CHECK((big.total_mass() - mean.total_mass()) * (mean.total_mass() - small.total_mass()) > 0);
  CHECK(std::fabs(big.total_mass() - small.total_mass()) > 1.0);
  CHECK((leg_length(big) - leg_length(mean)) * (leg_length(mean) - leg_length(small)) > 0);
  CHECK(std::fabs(leg_length(big) - leg_length(small)) > 0.01);
  for (const auto& g : mean.segments) {
    CHECK(g.radius > 0.0);
    CHECK(g.radius < 0.25);
    CHECK(g.mass > 0.05);
  }
}

TEST_CASE("humanoid: under PD with the root kinematic, a standing pose holds for 5 s") {
  const physics::HumanoidSpec spec = spec_for(0.f);
  physics::World world;
  const Eigen::Vector3d lift(0, -lowest_point(spec) + 0.002, 0);  // soles just above the ground
  physics::Humanoid person(world, spec, true, lift);
  // Standing: the rest pose with the arms down (the rest pose is a T-pose; SMPL-X's left arm points along +X).
  std::vector<Eigen::Quaterniond> pose(size_t(person.segments()), Eigen::Quaterniond::Identity());
  pose[16] = Eigen::AngleAxisd(-1.3, Eigen::Vector3d::UnitZ());
  pose[17] = Eigen::AngleAxisd(1.3, Eigen::Vector3d::UnitZ());
  person.set_targets(pose, person.joint_position(0));
  const auto run = [&](double seconds) {
    for (int step = 0; step < int(seconds * 240); ++step) {
      person.apply_control();
      world.step();
      REQUIRE(world.finite());
    }
  };
  run(1.0);  // the arms come down
  std::vector<Eigen::Vector3d> start;
  for (int s = 0; s < person.segments(); ++s) start.push_back(person.joint_position(s));
  run(5.0);
  double worst = 0;
  for (int s = 0; s < person.segments(); ++s)
    worst = std::max(worst, (person.joint_position(s) - start[size_t(s)]).norm());
  MESSAGE("over 5 s the joints move at most " << worst << " m");
  CHECK(worst < 0.01);
  // The pose the motors hold: every local rotation near its target. Under gravity the collars settle 0.06-0.08 rad
  // off and the ankles 0.02 rad, the same at 4 × the gains: QuickStep's 8 SOR iterations (world.h: what keeps
  // rollouts repeatable) do not converge on the stiff chain through the light collars; at 60 iterations they hold
  // within 0.021 rad and the ankles within 0.004 (measured; without gravity every joint is exact at 8).
  const std::vector<Eigen::Quaterniond> held = person.local_rotations();
  double worst_angle = 0;
  for (size_t s = 1; s < held.size(); ++s) {
    INFO(spec.segments[s].name);
    const double e = Eigen::AngleAxisd(pose[s] * held[s].conjugate()).angle();
    worst_angle = std::max(worst_angle, e);
    CHECK(e < 0.1);
  }
  MESSAGE("the joints hold their targets within " << worst_angle << " rad");
}

TEST_CASE("humanoid: a free root held by the residual root force stands; without it the humanoid does not") {
  for (bool residual : {true, false}) {
    const physics::HumanoidSpec spec = spec_for(0.f);
    physics::World world;
    physics::Humanoid person(world, spec, false, Eigen::Vector3d(0, -lowest_point(spec) + 0.002, 0));
    std::vector<Eigen::Quaterniond> pose(size_t(person.segments()), Eigen::Quaterniond::Identity());
    pose[16] = Eigen::AngleAxisd(-1.3, Eigen::Vector3d::UnitZ());
    pose[17] = Eigen::AngleAxisd(1.3, Eigen::Vector3d::UnitZ());
    const Eigen::Vector3d root = person.joint_position(0);
    person.set_pose(pose, root);
    if (residual) person.set_residual_root(2e4, 2e3);
    std::string failure;
    for (int step = 0; step < 3 * 240 && failure.empty(); ++step) {
      person.apply_control();
      world.step();
      failure = world.blow_up();
    }
    const double drift = failure.empty() ? (person.joint_position(0) - root).norm() : -1.0;
    MESSAGE(std::string(residual ? "residual" : "free")
            << ": after 3 s " << (failure.empty() ? "the root is " : failure)
            << (failure.empty() ? std::to_string(drift) + " m from its target" : ""));
    if (residual) {
      CHECK(failure.empty());
      CHECK(drift < 0.03);  // the stand-in's weight on a 2e4 N/m spring, partly carried by the legs
    } else {
      CHECK((!failure.empty() || drift > 0.1));  // it falls or spins up
    }
  }
  physics::World world;
  physics::Humanoid kinematic(world, spec_for(0.f), true);
  CHECK_THROWS_AS(kinematic.set_residual_root(1e4, 1e3), std::invalid_argument);
}

TEST_CASE("humanoid: PD tracks a bent pose") {
  const physics::HumanoidSpec spec = spec_for(0.f);
  physics::World world;
  physics::Humanoid person(world, spec, true, Eigen::Vector3d(0, -lowest_point(spec) + 0.5, 0));  // in the air
  std::vector<Eigen::Quaterniond> target(size_t(person.segments()), Eigen::Quaterniond::Identity());
  target[18] = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitY());  // left elbow
  target[4] = Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX());   // left knee
  person.set_targets(target, person.joint_position(0));
  for (int step = 0; step < 2 * 240; ++step) {
    person.apply_control();
    world.step();
  }
  const std::vector<Eigen::Quaterniond> now = person.local_rotations();
  for (int s : {4, 18}) {
    const double error = Eigen::AngleAxisd(target[size_t(s)] * now[size_t(s)].conjugate()).angle();
    const Eigen::AngleAxisd got(now[size_t(s)]);
    MESSAGE("segment " << s << ": " << error << " rad from its target after 2 s; holds " << got.angle() << " about "
                       << got.axis().transpose());
    CHECK(error < 0.1);
  }
}

TEST_CASE("humanoid: joint limits stop a joint driven past them; without limits it goes there") {
  // The left knee and elbow driven to 3.1 rad (past their limits, 2.7 and 2.8): they stop at their limits; the same
  // targets without limits are reached.
  for (bool limited : {true, false}) {
    float betas[10] = {};
    stability::HumanoidFit fit;
    fit.joint_limits = limited;
    const physics::HumanoidSpec spec = stability::humanoid_spec(body::default_body_model(), betas, 10, fit);
    physics::World world;
    physics::Humanoid person(world, spec, true, Eigen::Vector3d(0, -lowest_point(spec) + 0.8, 0));  // in the air
    std::vector<Eigen::Quaterniond> target(size_t(person.segments()), Eigen::Quaterniond::Identity());
    target[4] = Eigen::AngleAxisd(3.1, Eigen::Vector3d::UnitX());
    target[18] = Eigen::AngleAxisd(3.1, Eigen::Vector3d::UnitY());
    person.set_targets(target, person.joint_position(0));
    for (int step = 0; step < 2 * 240; ++step) {
      person.apply_control();
      world.step();
    }
    REQUIRE(world.blow_up().empty());
    const std::vector<Eigen::Quaterniond> now = person.local_rotations();
    const Eigen::AngleAxisd knee(now[4]), elbow(now[18]);
    const double knee_x = (knee.angle() * knee.axis()).x(), elbow_y = (elbow.angle() * elbow.axis()).y();
    MESSAGE(std::string(limited ? "limited" : "unlimited")
            << ": knee " << knee_x << " rad about x, elbow " << elbow_y << " rad about y");
    if (limited) {
      CHECK(knee_x < spec.segments[4].limit_hi.x() + 0.05);
      CHECK(knee_x > spec.segments[4].limit_hi.x() - 0.15);
      CHECK(elbow_y < spec.segments[18].limit_hi.y() + 0.05);
      CHECK(elbow_y > spec.segments[18].limit_hi.y() - 0.15);
    } else {
      CHECK(knee_x > 2.9);
      CHECK(elbow_y > 2.9);
    }
  }
}

TEST_CASE("humanoid: an exploding gain or a NaN target is caught, never a crash") {
  physics::HumanoidSpec spec = spec_for(0.f);
  for (auto& g : spec.segments) g.kp = 1e13, g.kd = 0;  // far past what 240 Hz can integrate
  physics::World world;
  physics::Humanoid person(world, spec, false, Eigen::Vector3d(0, -lowest_point(spec) + 0.3, 0));
  std::vector<Eigen::Quaterniond> bent(size_t(person.segments()), Eigen::Quaterniond::Identity());
  for (auto& q : bent) q = Eigen::AngleAxisd(1.5, Eigen::Vector3d(0.3, 0.8, 0.5).normalized());
  person.set_targets(bent, person.joint_position(0));
  std::string problem;
  for (int step = 0; step < 240 && problem.empty(); ++step) {
    person.apply_control();
    world.step();
    problem = world.blow_up();
  }
  MESSAGE("exploding gains: " << (problem.empty() ? std::string("no blow-up in 1 s") : problem));
  CHECK_FALSE(problem.empty());
  // A NaN target is refused before it reaches the world.
  std::vector<Eigen::Quaterniond> nan(size_t(person.segments()), Eigen::Quaterniond::Identity());
  nan[3] = Eigen::Quaterniond(std::nan(""), 0, 0, 0);
  CHECK_THROWS_AS(person.set_targets(nan, Eigen::Vector3d::Zero()), std::invalid_argument);
  // A healthy world reports nothing.
  physics::World calm;
  calm.add_box({0.5, 0.5, 0.5}, 5.0, {0, 0.25, 0});
  calm.steps(60);
  CHECK(calm.blow_up().empty());
}
