// physics/world.h — one ODE world of the stability stage: its own world, collision space, contact group and
// threading implementation (so that worlds step in several threads at once), a ground plane, rigid bodies,
// 240 Hz QuickStep, save/restore of the whole state, and the ground's contact force.
//
// Repeatability: QuickStep shuffles its constraint rows with ODE's one process-wide random seed (quickstep.cpp,
// REORDERING_METHOD__RANDOMLY) at SOR iterations 8, 16, …, so worlds stepping at once with 9 or more iterations
// would draw from one generator in an order the threads decide. With at most 8 iterations (the default here) it
// never draws: a world's result then does not depend on the seed, on other worlds or on the thread count
// (tests/physics/test_world.cpp measures both sides of this). The price is accuracy on stiff chains: a standing
// humanoid's light collars settle 0.08 rad off their PD targets at 8 iterations and 0.021 rad at 60
// (tests/physics/test_humanoid.cpp); a rollout that needs more can run more iterations serially.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace stacom::physics {

struct WorldOptions {
  double dt = 1.0 / 240;                         // s
  Eigen::Vector3d gravity{0.0, -9.81, 0.0};      // m/s², Y up
  double ground_height = 0.0;                    // the ground plane y = ground_height
  double friction = 1.0;                         // Coulomb μ of every contact (ODE's friction pyramid)
  double contact_erp = 0.2, contact_cfm = 1e-5;  // contact softness
  // The fastest a contact pushes overlapping bodies apart (m/s; ODE's default is unbounded, and its push grows as
  // ERP·depth/dt: at 960 Hz an object given 2.6 cm inside the ground was launched 0.3 m).
  double max_correcting_velocity = 1.0;
  int max_contacts = 8;       // per pair of geometries
  int solver_iterations = 8;  // QuickStep SOR iterations (≤ 8: no use of ODE's global seed)
};

struct BodyState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d linear = Eigen::Vector3d::Zero(), angular = Eigen::Vector3d::Zero();
};
using WorldState = std::vector<BodyState>;  // every body, in the order they were added (frame origins)

class World {
 public:
  explicit World(const WorldOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // A dynamic box of `size` (full edge lengths, m) and `mass` (kg), uniform density. Returns its index.
  int add_box(const Eigen::Vector3d& size, double mass, const Eigen::Vector3d& position,
              const Eigen::Quaterniond& orientation = Eigen::Quaterniond::Identity());

  // A dynamic convex body: `vertices` and outward `triangles` of a convex hull in the body's own frame, its mass
  // (kg), centre of mass and inertia about it (that frame's axes), posed with its frame's origin at `position`.
  // Returns its index; body() and save() report the frame's origin (not the centre of mass).
  int add_convex(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& triangles,
                 double mass, const Eigen::Vector3d& centre_of_mass, const Eigen::Matrix3d& inertia,
                 const Eigen::Vector3d& position,
                 const Eigen::Quaterniond& orientation = Eigen::Quaterniond::Identity());

  // The same body colliding with the triangle mesh itself (ODE's trimesh: concave and open meshes too) instead of a
  // convex hull; `vertices` and `triangles` in the body's own frame. Returns its index.
  int add_trimesh(const std::vector<Eigen::Vector3d>& vertices, const std::vector<std::array<int, 3>>& triangles,
                  double mass, const Eigen::Vector3d& centre_of_mass, const Eigen::Matrix3d& inertia,
                  const Eigen::Vector3d& position,
                  const Eigen::Quaterniond& orientation = Eigen::Quaterniond::Identity());

  void step();                            // one dt: collisions, then QuickStep
  void steps(int count);                  // `count` steps
  WorldState save() const;                // the state of every body
  void restore(const WorldState& state);  // throws std::invalid_argument for another number of bodies
  BodyState body(int index) const;
  int bodies() const;
  // The total force the ground's contacts exerted during the last step (N, world frame).
  Eigen::Vector3d ground_force() const;
  // One body (the carried object) whose contacts are summed each step: the force they exerted on it during the
  // last step (N; the ground's included) and the deepest contact with another body (m; the ground's not).
  void watch(int body);
  Eigen::Vector3d watched_force() const;
  double watched_depth() const;
  // The torque the watched body's contacts exerted about its centre of mass during the last step (N·m, world axes).
  Eigen::Vector3d watched_torque() const;
  // How deep other bodies are in `body` now (m): the sum over every other geometry (the ground's not) of its deepest
  // contact with it — the release's per-link penetration, summed over the links.
  double penetration(int body) const;
  bool finite() const;  // every body's state is finite
  // A rollout's health: finite, no body faster than max_speed (m/s) or spinning faster than max_spin (rad/s), and
  // none (its frame origin) further than max_depth below the ground. Returns the first problem, or empty.
  std::string blow_up(double max_speed = 50.0, double max_spin = 200.0, double max_depth = 0.5) const;
  const WorldOptions& options() const;

 private:
  friend class Humanoid;  // physics/humanoid.h builds its bodies and motors in this world
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stacom::physics
