// engine/pipeline/default_scene.cpp — the procedural box and the lift-and-carry trajectory (see default_scene.h
// for the definitions).
#include "engine/pipeline/default_scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/geometry/easing.h"

namespace stacom::pipeline {

using geometry::smoothstep;

geometry::TriMesh make_box_mesh(const BoxSize& size, int divisions) {
  if (divisions < 1) throw std::invalid_argument("make_box_mesh: divisions must be >= 1");
  geometry::TriMesh mesh;
  const double half[3] = {size.x / 2, size.y / 2, size.z / 2};
  // One face per (axis, sign): the face lies at coordinate `axis` = sign·half; (u, v) span the other two axes,
  // ordered so that u × v points outwards (then the quads' corners run counter-clockwise seen from outside).
  for (int axis = 0; axis < 3; ++axis)
    for (int sign = -1; sign <= 1; sign += 2) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;  // u × v = +axis for this cyclic order
      if (sign < 0) std::swap(u, v);
      const int32_t base = int32_t(mesh.vertices.size());
      for (int j = 0; j <= divisions; ++j)
        for (int i = 0; i <= divisions; ++i) {
          geometry::Vec3 p;
          p[axis] = sign * half[axis];
          p[u] = -half[u] + 2 * half[u] * i / divisions;
          p[v] = -half[v] + 2 * half[v] * j / divisions;
          mesh.vertices.push_back(p);
        }
      const int32_t row = divisions + 1;
      for (int j = 0; j < divisions; ++j)
        for (int i = 0; i < divisions; ++i) {
          const int32_t a = base + j * row + i, b = a + 1, c = a + row + 1, d = a + row;
          mesh.faces.push_back({a, b, c});
          mesh.faces.push_back({a, c, d});
        }
    }
  // The 6 faces share their border vertices' positions but not indices; merge equal positions so that the box
  // is watertight (one vertex per position), which the winding-number and edge checks expect.
  std::vector<int32_t> remap(mesh.vertices.size());
  std::vector<geometry::Vec3> unique;
  for (size_t k = 0; k < mesh.vertices.size(); ++k) {
    int32_t found = -1;
    for (size_t m = 0; m < unique.size() && found < 0; ++m)
      if (geometry::norm(unique[m] - mesh.vertices[k]) < 1e-12) found = int32_t(m);
    if (found < 0) {
      found = int32_t(unique.size());
      unique.push_back(mesh.vertices[k]);
    }
    remap[k] = found;
  }
  for (auto& f : mesh.faces)
    for (auto& index : f) index = remap[size_t(index)];
  mesh.vertices = std::move(unique);
  return mesh;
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
    const float m[16] = {float(c), 0, float(s), float(carry * kCarryDistance),
                         0,        1, 0,        float(height),
                         float(-s), 0, float(c), 0,
                         0,        0, 0,        1};
    std::copy(m, m + 16, poses.data() + t * 16);
  }
  return poses;
}

}  // namespace stacom::pipeline
