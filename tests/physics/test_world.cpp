// tests/physics/test_world.cpp — one ODE world: a box resting on the ground is held by m·g, save/restore repeats a
// rollout bit for bit, worlds stepping in several threads at once give the serial bits, and the ODE fact behind
// that (QuickStep draws from the process-wide seed only with more than 8 SOR iterations) measured.
#include <doctest/doctest.h>

#include <ode/ode.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "physics/world.h"

using namespace stacom::physics;

namespace {

// Three boxes dropped onto each other and the ground, tumbling: contacts between bodies and with the ground.
void build_pile(World& w, double tilt) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(tilt, Eigen::Vector3d(1, 0.3, 0.2).normalized()));
  w.add_box({0.6, 0.4, 0.5}, 5.0, {0, 0.5, 0});
  w.add_box({0.3, 0.3, 0.3}, 2.0, {0.1, 1.1, 0.05}, q);
  w.add_box({0.8, 0.1, 0.2}, 1.0, {-0.05, 1.6, 0.0}, q.conjugate());
}

std::vector<double> flat(const WorldState& s) {
  std::vector<double> out;
  for (const BodyState& b : s) {
    for (int i = 0; i < 3; ++i) out.push_back(b.position[i]);
    for (int i = 0; i < 4; ++i) out.push_back(b.orientation.coeffs()[i]);
    for (int i = 0; i < 3; ++i) out.push_back(b.linear[i]), out.push_back(b.angular[i]);
  }
  return out;
}

std::vector<double> pile_after(double tilt, int steps, const WorldOptions& options = {}) {
  World w(options);
  build_pile(w, tilt);
  w.steps(steps);
  return flat(w.save());
}

}  // namespace

TEST_CASE("world: a box resting on the ground is held by a contact force of m·g within 1 %") {
  World w;
  const double mass = 5.0;
  w.add_box({0.6, 0.45, 0.4}, mass, {0, 0.3, 0});
  w.steps(240);  // settle for 1 s
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < 120; ++i) {
    w.step();
    mean += w.ground_force() / 120.0;
  }
  MESSAGE("ground force " << mean.transpose() << " N, m·g = " << mass * 9.81 << " N");
  CHECK(std::fabs(mean.y() - mass * 9.81) < 0.01 * mass * 9.81);
  CHECK(std::hypot(mean.x(), mean.z()) < 0.01 * mass * 9.81);
  CHECK(std::fabs(w.body(0).position.y() - 0.225) < 0.005);  // resting on its 0.45 m side
  CHECK(w.finite());
}

TEST_CASE("world: save and restore repeat a rollout bit for bit") {
  World w;
  build_pile(w, 0.7);
  w.steps(30);
  const WorldState start = w.save();
  w.steps(200);
  const std::vector<double> first = flat(w.save());
  w.restore(start);
  w.steps(200);
  CHECK(flat(w.save()) == first);
  CHECK_THROWS_AS(w.restore(WorldState(2)), std::invalid_argument);
}

TEST_CASE("world: worlds stepping in 2 threads at once give the serial bits") {
  const int worlds = 6;
  std::vector<std::vector<double>> serial(worlds), parallel(worlds);
  for (int k = 0; k < worlds; ++k) serial[size_t(k)] = pile_after(0.2 * k, 300);
#pragma omp parallel for num_threads(2) schedule(dynamic, 1)
  for (int k = 0; k < worlds; ++k) parallel[size_t(k)] = pile_after(0.2 * k, 300);
  for (int k = 0; k < worlds; ++k) CHECK(parallel[size_t(k)] == serial[size_t(k)]);
}

TEST_CASE("world: QuickStep uses ODE's global seed only above 8 iterations (why the default is 8)") {
  WorldOptions eight, twenty;
  twenty.solver_iterations = 20;
  dRandSetSeed(1);
  const std::vector<double> a8 = pile_after(0.7, 300, eight), a20 = pile_after(0.7, 300, twenty);
  dRandSetSeed(12345);
  const std::vector<double> b8 = pile_after(0.7, 300, eight), b20 = pile_after(0.7, 300, twenty);
  CHECK(a8 == b8);    // the seed does not matter
  CHECK(a20 != b20);  // it does: rows are reshuffled with it at iterations 8 and 16
}
