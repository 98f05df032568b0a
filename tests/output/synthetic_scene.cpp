// tests/output/synthetic_scene.cpp — see synthetic_scene.h.
#include "tests/output/synthetic_scene.h"

#include <cmath>
#include <string>

namespace stacom::test {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A box along one axis between two points, cut into `segments` rings of 4 vertices so that skinning can
// bend it. Appends vertices (3 floats each) and outward-facing triangles; returns the first ring's index.
struct BoxBuilder {
  std::vector<float>& vertices;
  std::vector<uint32_t>& triangles;

  uint32_t add(std::array<double, 3> a, std::array<double, 3> b, double half_u, double half_v, int segments) {
    // u, v: the two axes perpendicular to the box's axis (the boxes here are axis-aligned).
    const int axis = std::fabs(b[0] - a[0]) > 1e-9 ? 0 : (std::fabs(b[1] - a[1]) > 1e-9 ? 1 : 2);
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const uint32_t first = uint32_t(vertices.size() / 3);
    const double corner_u[4] = {-half_u, half_u, half_u, -half_u};
    const double corner_v[4] = {-half_v, -half_v, half_v, half_v};
    for (int s = 0; s <= segments; ++s) {
      const double f = double(s) / segments;
      for (int c = 0; c < 4; ++c) {
        std::array<double, 3> p{a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f};
        p[u] += corner_u[c];
        p[v] += corner_v[c];
        for (double x : p) vertices.push_back(float(x));
      }
    }
    const std::array<double, 3> centre{(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2};
    auto tri = [&](uint32_t i0, uint32_t i1, uint32_t i2) {
      // Orient outwards: on a convex box the face centroid lies on the outer side of the box centre.
      const float* p0 = &vertices[i0 * 3];
      const float* p1 = &vertices[i1 * 3];
      const float* p2 = &vertices[i2 * 3];
      double e1[3], e2[3], n[3], out[3];
      for (int i = 0; i < 3; ++i) {
        e1[i] = p1[i] - p0[i];
        e2[i] = p2[i] - p0[i];
        out[i] = (p0[i] + p1[i] + p2[i]) / 3.0 - centre[i];
      }
      n[0] = e1[1] * e2[2] - e1[2] * e2[1];
      n[1] = e1[2] * e2[0] - e1[0] * e2[2];
      n[2] = e1[0] * e2[1] - e1[1] * e2[0];
      if (n[0] * out[0] + n[1] * out[1] + n[2] * out[2] < 0) std::swap(i1, i2);
      triangles.insert(triangles.end(), {i0, i1, i2});
    };
    for (int s = 0; s < segments; ++s)
      for (int c = 0; c < 4; ++c) {
        const uint32_t a0 = first + s * 4 + c, a1 = first + s * 4 + (c + 1) % 4;
        const uint32_t b0 = a0 + 4, b1 = a1 + 4;
        tri(a0, a1, b1);
        tri(a0, b1, b0);
      }
    const uint32_t last = first + segments * 4;
    tri(first, first + 1, first + 2);
    tri(first, first + 2, first + 3);
    tri(last, last + 1, last + 2);
    tri(last, last + 2, last + 3);
    return first;
  }
};

std::array<float, 4> axis_rotation(int axis, double angle) {
  std::array<float, 4> q{0.f, 0.f, 0.f, float(std::cos(angle / 2))};
  q[axis] = float(std::sin(angle / 2));
  return q;
}

// Hamilton product a·b of (x, y, z, w) quaternions.
std::array<float, 4> multiply(const std::array<float, 4>& a, const std::array<float, 4>& b) {
  return {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1], a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
          a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3], a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
}

constexpr int kJoints = 7;  // pelvis, spine, head, left_arm, right_arm, left_leg, right_leg

void make_person(int index, double base_x, double phase, int64_t frames, output::SkinnedBody& body,
                 std::vector<float>& dense) {
  body.name = "person" + std::to_string(index);
  body.parents = {-1, 0, 1, 1, 1, 0, 0};
  body.joint_names = {"pelvis", "spine", "head", "left_arm", "right_arm", "left_leg", "right_leg"};
  const double bx = base_x;
  const double joints[kJoints][3] = {{bx, 0.90, 0},        {bx, 1.05, 0},        {bx, 1.45, 0},
                                     {bx + 0.18, 1.38, 0}, {bx - 0.18, 1.38, 0}, {bx + 0.09, 0.88, 0},
                                     {bx - 0.09, 0.88, 0}};
  for (const auto& j : joints)
    for (double x : j) body.rest_joints.push_back(float(x));

  BoxBuilder boxes{body.rest_vertices, body.triangles};
  std::vector<std::vector<std::pair<int, float>>> influences;  // per vertex: (joint, weight), unnormalised
  auto add_box = [&](int joint, int parent, std::array<double, 3> a, std::array<double, 3> b, double hu, double hv,
                     int segments, bool five_way_top) {
    boxes.add(a, b, hu, hv, segments);
    for (int s = 0; s <= segments; ++s)
      for (int c = 0; c < 4; ++c) {
        if (s == 0 && parent >= 0)
          influences.push_back({{joint, 0.5f}, {parent, 0.5f}});  // blend across the joint
        else if (s == segments && five_way_top)
          // Five influences: top-4 must drop the smallest (head 0.04) and renormalise.
          influences.push_back({{joint, 0.6f}, {0, 0.2f}, {3, 0.09f}, {4, 0.07f}, {2, 0.04f}});
        else
          influences.push_back({{joint, 1.f}});
      }
  };
  add_box(0, -1, {bx, 0.80, 0}, {bx, 1.05, 0}, 0.15, 0.09, 1, false);
  add_box(1, 0, {bx, 1.05, 0}, {bx, 1.42, 0}, 0.16, 0.10, 3, true);
  add_box(2, 1, {bx, 1.45, 0}, {bx, 1.70, 0}, 0.09, 0.10, 1, false);
  add_box(3, 1, {bx + 0.18, 1.38, 0}, {bx + 0.68, 1.38, 0}, 0.045, 0.045, 4, false);
  add_box(4, 1, {bx - 0.18, 1.38, 0}, {bx - 0.68, 1.38, 0}, 0.045, 0.045, 4, false);
  add_box(5, 0, {bx + 0.09, 0.88, 0}, {bx + 0.09, 0.02, 0}, 0.06, 0.06, 3, false);
  add_box(6, 0, {bx - 0.09, 0.88, 0}, {bx - 0.09, 0.02, 0}, 0.06, 0.06, 3, false);

  const size_t vertex_count = body.rest_vertices.size() / 3;
  dense.assign(vertex_count * kJoints, 0.f);  // dense: (V, J)
  for (size_t v = 0; v < vertex_count; ++v)
    for (auto [j, w] : influences[v]) dense[v * kJoints + j] += w;
  body.influences = output::top4_influences(dense.data(), int64_t(vertex_count), kJoints);

  // Motion: a walk with swinging legs, arms raised to the box, a slight yaw and bend.
  body.local_rotations.resize(size_t(frames) * kJoints * 4);
  body.root_translation.resize(size_t(frames) * 3);
  for (int64_t t = 0; t < frames; ++t) {
    const double s = frames > 1 ? double(t) / double(frames - 1) : 0.0;
    const double w = 2 * kPi * s + phase;
    std::array<std::array<float, 4>, kJoints> q;
    q[0] = multiply(axis_rotation(1, 0.25 * std::sin(w)), axis_rotation(0, 0.05 * std::cos(w)));
    q[1] = axis_rotation(0, 0.2 * std::sin(2 * w));
    q[2] = axis_rotation(1, -0.3 * std::sin(w));
    q[3] = axis_rotation(2, 0.35 + 0.25 * std::sin(3 * w));
    q[4] = axis_rotation(2, -0.35 - 0.25 * std::sin(3 * w));
    q[5] = axis_rotation(0, 0.5 * std::sin(4 * w));
    q[6] = axis_rotation(0, -0.5 * std::sin(4 * w));
    for (int j = 0; j < kJoints; ++j)
      for (int i = 0; i < 4; ++i) body.local_rotations[(size_t(t) * kJoints + j) * 4 + i] = q[j][i];
    body.root_translation[size_t(t) * 3 + 0] = float(1.5 * s);
    body.root_translation[size_t(t) * 3 + 1] = float(0.02 * std::sin(4 * w));
    body.root_translation[size_t(t) * 3 + 2] = float(0.05 * std::sin(w));
  }
}

}  // namespace

SyntheticScene make_synthetic_scene(int64_t frames) {
  SyntheticScene out;
  out.scene.frames = frames;
  out.scene.generator = "stacom.cpp tests";
  out.scene.people.resize(2);
  out.dense_weights.resize(2);
  make_person(0, -0.95, 0.0, frames, out.scene.people[0], out.dense_weights[0]);
  make_person(1, 0.95, 1.3, frames, out.scene.people[1], out.dense_weights[1]);

  output::AnimatedObject& object = out.scene.object;
  object.name = "box";
  BoxBuilder cube{object.vertices, object.triangles};
  cube.add({-0.2, 0, 0}, {0.2, 0, 0}, 0.2, 0.2, /*segments=*/1);
  object.poses.resize(size_t(frames) * 16);
  for (int64_t t = 0; t < frames; ++t) {
    const double s = frames > 1 ? double(t) / double(frames - 1) : 0.0;
    const double yaw = 0.6 * s, c = std::cos(yaw), sn = std::sin(yaw);
    const double pose[16] = {c, 0, sn, 1.5 * s, 0, 1, 0, 1.15 + 0.15 * std::sin(kPi * s), -sn, 0, c, 0.0, 0, 0, 0, 1};
    for (int i = 0; i < 16; ++i) object.poses[size_t(t) * 16 + i] = float(pose[i]);
  }
  return out;
}

std::array<double, 9> matrix_from_quaternion(const float* q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
          2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
          2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
}

namespace {
// Global rotations (J, 9) and translations (J, 3) of every joint at frame t.
void forward_kinematics(const output::SkinnedBody& body, int64_t t, std::vector<std::array<double, 9>>& rotation,
                        std::vector<std::array<double, 3>>& translation) {
  const size_t joint_count = body.parents.size();
  rotation.resize(joint_count);
  translation.resize(joint_count);
  for (size_t j = 0; j < joint_count; ++j) {
    const auto local = matrix_from_quaternion(&body.local_rotations[(size_t(t) * joint_count + j) * 4]);
    double offset[3];
    for (int i = 0; i < 3; ++i) {
      offset[i] = body.rest_joints[j * 3 + i];
      if (j == 0)
        offset[i] += body.root_translation[size_t(t) * 3 + i];
      else
        offset[i] -= body.rest_joints[size_t(body.parents[j]) * 3 + i];
    }
    if (j == 0) {
      rotation[0] = local;
      translation[0] = {offset[0], offset[1], offset[2]};
      continue;
    }
    const auto& pr = rotation[size_t(body.parents[j])];
    const auto& pt = translation[size_t(body.parents[j])];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        rotation[j][r * 3 + c] = pr[r * 3] * local[c] + pr[r * 3 + 1] * local[3 + c] + pr[r * 3 + 2] * local[6 + c];
      translation[j][r] = pt[r] + pr[r * 3] * offset[0] + pr[r * 3 + 1] * offset[1] + pr[r * 3 + 2] * offset[2];
    }
  }
}
}  // namespace

std::vector<float> skin_body(const output::SkinnedBody& body, int64_t t) {
  std::vector<std::array<double, 9>> rotation;
  std::vector<std::array<double, 3>> translation;
  forward_kinematics(body, t, rotation, translation);
  const size_t vertex_count = body.rest_vertices.size() / 3;
  std::vector<float> out(vertex_count * 3);
  for (size_t v = 0; v < vertex_count; ++v) {
    double p[3] = {0, 0, 0};
    for (int k = 0; k < 4; ++k) {
      const double w = body.influences.weights[v * 4 + k];
      if (w == 0) continue;
      const size_t j = body.influences.joints[v * 4 + k];
      double local[3];
      for (int i = 0; i < 3; ++i) local[i] = double(body.rest_vertices[v * 3 + i]) - body.rest_joints[j * 3 + i];
      for (int r = 0; r < 3; ++r)
        p[r] += w * (rotation[j][r * 3] * local[0] + rotation[j][r * 3 + 1] * local[1] +
                     rotation[j][r * 3 + 2] * local[2] + translation[j][r]);
    }
    for (int i = 0; i < 3; ++i) out[v * 3 + i] = float(p[i]);
  }
  return out;
}

std::vector<float> body_joints(const output::SkinnedBody& body, int64_t t) {
  std::vector<std::array<double, 9>> rotation;
  std::vector<std::array<double, 3>> translation;
  forward_kinematics(body, t, rotation, translation);
  std::vector<float> out;
  for (const auto& tr : translation)
    for (double x : tr) out.push_back(float(x));
  return out;
}

std::vector<float> object_world_vertices(const output::AnimatedObject& object, int64_t t) {
  const float* m = &object.poses[size_t(t) * 16];
  std::vector<float> out(object.vertices.size());
  for (size_t v = 0; v < object.vertices.size() / 3; ++v) {
    const float* p = &object.vertices[v * 3];
    for (int r = 0; r < 3; ++r)
      out[v * 3 + r] =
          float(double(m[r * 4]) * p[0] + double(m[r * 4 + 1]) * p[1] + double(m[r * 4 + 2]) * p[2] + m[r * 4 + 3]);
  }
  return out;
}

}  // namespace stacom::test
