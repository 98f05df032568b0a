// tests/synth/test_synth_objects.cpp — procedural objects and carry plans: sizes, closed meshes, masses, the
// split by object, determinism; trajectories that start and end at rest on the floor, stay above it, respect
// the speed and tilt limits and are smooth (no jumps in position, velocity or acceleration).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "engine/geometry/mass_properties.h"
#include "engine/geometry/primitives.h"
#include "engine/synth/carry_plan.h"
#include "engine/synth/objects.h"

using namespace stacom;
using namespace stacom::synth;

namespace {

// The object's vertices in world coordinates at frame f of a (T, 4, 4) trajectory.
double lowest_world_y(const SynthObject& o, const Tensor& poses, int64_t f) {
  const float* m = poses.data() + f * 16;
  double lowest = 1e300;
  for (const geometry::Vec3& v : o.mesh.vertices)
    lowest = std::min(lowest, m[4] * v.x + m[5] * v.y + m[6] * v.z + m[7]);
  return lowest;
}

}  // namespace

TEST_CASE("primitives: closed meshes whose volume is the solid's") {
  const geometry::TriMesh box = geometry::box_mesh({0.6, 0.35, 0.45});
  CHECK(geometry::edge_report(box).watertight());
  CHECK(geometry::mass_properties(box, 1.0).volume == doctest::Approx(0.6 * 0.35 * 0.45).epsilon(1e-9));
  const geometry::TriMesh cyl = geometry::cylinder_mesh(0.2, 0.8, 64);
  CHECK(geometry::edge_report(cyl).watertight());
  // A 64-gon's area is (64/2)·r²·sin(2π/64).
  const double polygon = 32 * 0.04 * std::sin(2 * 3.14159265358979323846 / 64);
  CHECK(geometry::mass_properties(cyl, 1.0).volume == doctest::Approx(polygon * 0.8).epsilon(1e-9));
  const geometry::TriMesh table = geometry::table_mesh({1.0, 0.5, 0.6}, 0.05, 0.05);
  const double v = 1.0 * 0.05 * 0.6 + 4 * 0.05 * 0.05 * 0.45;
  CHECK(geometry::mass_properties(table, 1.0).volume == doctest::Approx(v).epsilon(1e-9));
  CHECK_THROWS_AS(geometry::table_mesh({0.2, 0.5, 0.2}, 0.05, 0.15), std::invalid_argument);
}

TEST_CASE("objects: every kind in its size range, centred, with a plausible mass; the split is by object") {
  std::set<ObjectKind> kinds;
  int tests = 0;
  for (int64_t i = 0; i < 200; ++i) {
    const SynthObject o = catalogue_object(7, i);
    kinds.insert(o.kind);
    const double longest = std::max({o.extent.x, o.extent.y, o.extent.z});
    const double shortest = std::min({o.extent.x, o.extent.y, o.extent.z});
    CHECK(longest <= 2.0 + 1e-9);
    CHECK(longest >= 0.2 - 1e-9);
    CHECK(shortest > 0.02);
    CHECK(o.mass > 0.5);
    CHECK(o.mass <= 60.0);
    // centred on the bounding box
    double lo = 1e9, hi = -1e9;
    for (const auto& v : o.mesh.vertices) lo = std::min(lo, v.y), hi = std::max(hi, v.y);
    CHECK(lo == doctest::Approx(-hi));
    if (o.kind == ObjectKind::Plank) CHECK(o.carried_at_ends);
    if (o.kind == ObjectKind::Box) CHECK_FALSE(o.carried_at_ends);
    tests += split_of(i) == Split::Test;
  }
  CHECK(kinds.size() == size_t(kProceduralKinds));
  CHECK(tests > 20);  // about one in five
  CHECK(tests < 60);
  // Same (seed, index): the same object, bit for bit; another seed: another object.
  const SynthObject a = catalogue_object(7, 13), b = catalogue_object(7, 13), c = catalogue_object(8, 13);
  CHECK(a.id == b.id);
  REQUIRE(a.mesh.vertices.size() == b.mesh.vertices.size());
  for (size_t k = 0; k < a.mesh.vertices.size(); ++k) CHECK(a.mesh.vertices[k].x == b.mesh.vertices[k].x);
  CHECK(a.mass == b.mass);
  CHECK(a.mass != c.mass);
}

TEST_CASE("carry plans: at rest on the floor at both ends, above it throughout, within speed and tilt, smooth") {
  const double dt = 1.0 / kFps;
  for (int64_t i = 0; i < 40; ++i) {
    const SynthObject o = catalogue_object(3, i);
    const MotionType type = MotionType(i % kMotionTypes);
    Rng rng(11, uint64_t(i));
    const int64_t frames = i % 3 == 0 ? 240 : 128;
    const CarryPlan plan = random_plan(o, type, frames, rng);
    const Tensor poses = plan_trajectory(plan, o);
    REQUIRE(poses.shape() == Shape{frames, 4, 4});
    CAPTURE(o.id);
    CAPTURE(std::string(motion_type_name(type)));
    // Rest: upright with the bottom on the floor, before the lift and after the lowering.
    for (int64_t f : {int64_t(0), plan.lift_begin - 1, plan.lower_end, frames - 1}) {
      CHECK(std::fabs(lowest_world_y(o, poses, f)) < 1e-5);
      CHECK(poses.at(f, 1, 1) == doctest::Approx(1.0f));
    }
    double max_speed = 0, max_tilt = 0, max_accel = 0, max_jerk = 0;
    for (int64_t f = 0; f < frames; ++f) {
      CHECK(lowest_world_y(o, poses, f) >= -1e-5);
      max_tilt = std::max(max_tilt, std::acos(std::clamp(double(poses.at(f, 1, 1)), -1.0, 1.0)));
      if (f > 0) {
        const double vx = (poses.at(f, 0, 3) - poses.at(f - 1, 0, 3)) / dt;
        const double vz = (poses.at(f, 2, 3) - poses.at(f - 1, 2, 3)) / dt;
        max_speed = std::max(max_speed, std::hypot(vx, vz));
      }
      for (int c : {0, 1, 2}) {  // acceleration and jerk of the centre from the second and third differences
        if (f > 1) {
          const double d2 = poses.at(f, c, 3) - 2 * poses.at(f - 1, c, 3) + poses.at(f - 2, c, 3);
          max_accel = std::max(max_accel, std::fabs(d2) / (dt * dt));
        }
        if (f > 2) {
          const double d3 =
              poses.at(f, c, 3) - 3 * poses.at(f - 1, c, 3) + 3 * poses.at(f - 2, c, 3) - poses.at(f - 3, c, 3);
          max_jerk = std::max(max_jerk, std::fabs(d3) / (dt * dt * dt));
        }
      }
    }
    CHECK(max_speed <= kMaxCarrySpeed + 1e-3);
    CHECK(max_tilt <= kMaxTilt + 1e-4);
    // A lift of up to 1 m in 0.73 s with the quintic blend peaks at 5.8·1/0.73² ≈ 11 m/s² and 60·1/0.73³ ≈ 154 m/s³;
    // a jump of 0.5 m/s in one frame would show as 15 m/s² and 450 m/s³.
    CHECK(max_accel < 12.0);
    CHECK(max_jerk < 200.0);
    if (type == MotionType::CarryStraight || type == MotionType::CarryTurn) {
      const double moved =
          std::hypot(poses.at(frames - 1, 0, 3) - poses.at(0, 0, 3), poses.at(frames - 1, 2, 3) - poses.at(0, 2, 3));
      CHECK(moved > 0.2);
    }
    // The contact schedule: no contact while approaching or stepping back, contact while lifted.
    CHECK_FALSE(in_contact(plan, 0));
    CHECK(in_contact(plan, plan.lift_end));
    CHECK(phase_at(plan, plan.lift_end) == Phase::Carry);
    CHECK_FALSE(in_contact(plan, frames - 1));
    CHECK(phase_at(plan, frames - 1) == Phase::StepBack);
  }
}

TEST_CASE("carry plans: bad plans are refused with the field named") {
  const SynthObject o = catalogue_object(3, 0);
  Rng rng(1);
  CHECK_THROWS_AS(random_plan(o, MotionType::Lift, 100, rng), std::invalid_argument);
  CarryPlan p = random_plan(o, MotionType::CarryStraight, 128, rng);
  p.peak_speed = 2.0;
  CHECK_THROWS_WITH_AS(check_plan(p, o), doctest::Contains("peak_speed"), std::invalid_argument);
  p = random_plan(o, MotionType::CarryStraight, 128, rng);
  p.tilt_pitch = 0.7;
  CHECK_THROWS_WITH_AS(check_plan(p, o), doctest::Contains("tilts"), std::invalid_argument);
  p = random_plan(o, MotionType::CarryStraight, 128, rng);
  p.heading = std::nan("");
  CHECK_THROWS_WITH_AS(check_plan(p, o), doctest::Contains("not finite"), std::invalid_argument);
  p = random_plan(o, MotionType::CarryStraight, 128, rng);
  p.release = p.frames;
  CHECK_THROWS_WITH_AS(check_plan(p, o), doctest::Contains("phases"), std::invalid_argument);
}
