// engine/pipeline/default_scene.cpp — the procedural box and the lift-and-carry trajectory (see default_scene.h
// for the definitions).
#include "engine/pipeline/default_scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/geometry/easing.h"
#include "engine/geometry/primitives.h"

namespace stacom::pipeline {

using geometry::smoothstep;

geometry::TriMesh make_box_mesh(const BoxSize& size, int divisions) {
  return geometry::box_mesh({size.x, size.y, size.z}, divisions);
}

Tensor lift_and_carry_trajectory(const BoxSize& size, int64_t frames) {
  if (frames < 49) throw std::invalid_argument("lift_and_carry_trajectory: needs at least 49 frames");
  constexpr double kLiftedHeight = 0.90, kCarryDistance = 1.6, kTurnDegrees = 15.0;
  constexpr double kPi = 3.14159265358979323846;
  Tensor poses({frames, 4, 4});  // poses: (T, 4, 4) world-from-object
  for (int64_t t = 0; t < frames; ++t) {
    const double lift = smoothstep(24, 47, double(t));
    const double carry = smoothstep(48, double(frames - 1), double(t));
    const double height = size.y / 2 + lift * (kLiftedHeight - size.y / 2);
    const double yaw = carry * kTurnDegrees * kPi / 180.0;
    const double c = std::cos(yaw), s = std::sin(yaw);
    const float m[16] = {
        float(c), 0, float(s), float(carry * kCarryDistance), 0, 1, 0, float(height), float(-s), 0, float(c), 0, 0,
        0,        0, 1};
    std::copy(m, m + 16, poses.data() + t * 16);
  }
  return poses;
}

}  // namespace stacom::pipeline
