// tests/metrics/metric_cases.h — constructed inputs for the metric tests whose answers are known in closed
// form: an axis-aligned box mesh, rigid poses, and motions of the synthetic body standing on the floor.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/geometry/mesh.h"
#include "engine/metrics/evaluate.h"
#include "engine/output/motion_npz.h"

namespace stacom::test {

// The box [lo, hi]: corner i takes hi on axis a when bit a of i is set; two outward triangles per face.
inline geometry::TriMesh box_mesh(const geometry::Vec3& lo, const geometry::Vec3& hi) {
  geometry::TriMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
  // Per face: the four corners counter-clockwise seen from outside, split along one diagonal.
  const std::array<std::array<int32_t, 4>, 6> quads = {{{0, 4, 6, 2},
                                                        {1, 3, 7, 5},  // −x, +x
                                                        {0, 1, 5, 4},
                                                        {2, 6, 7, 3},  // −y, +y
                                                        {0, 2, 3, 1},
                                                        {4, 5, 7, 6}}};  // −z, +z
  for (const auto& q : quads) {
    m.faces.push_back({q[0], q[1], q[2]});
    m.faces.push_back({q[0], q[2], q[3]});
  }
  return m;
}

// A rigid world-from-object pose: rotation by `angle` about Y, then translation (row-major 4×4).
inline std::array<float, 16> pose_about_y(double angle, const geometry::Vec3& t) {
  const float c = float(std::cos(angle)), s = float(std::sin(angle));
  return {c, 0, s, float(t.x), 0, 1, 0, float(t.y), -s, 0, c, float(t.z), 0, 0, 0, 1};
}

// Height that puts the synthetic body's lowest foot vertex on y = 0 at rest (zero pose, zero betas).
inline float standing_height() {
  const body::BodyModel& m = body::default_body_model();
  float lowest = 1e9f;
  for (int v = 0; v < m.num_vertices; ++v) lowest = std::min(lowest, m.v_template[size_t(v) * 3 + 1]);
  return -lowest;
}

// S samples × T frames of two persons standing in the rest pose at x = ±1.5 m (person 0 at +1.5) on the floor,
// facing +Z; the object (identity pose) at the origin; joints filled from the body model so the file agrees
// with it; no planned contacts.
inline output::MotionFile standing_motion(int64_t samples, int64_t frames) {
  output::MotionFile m = output::MotionFile::zeros(samples, frames);
  const float h = standing_height();
  for (int64_t s = 0; s < samples; ++s)
    for (int64_t p = 0; p < 2; ++p)
      for (int64_t t = 0; t < frames; ++t) {
        float* tr = &m.transl[size_t(((s * 2 + p) * frames + t) * 3)];
        tr[0] = p == 0 ? 1.5f : -1.5f;
        tr[1] = h;
        tr[2] = 0.f;
      }
  for (int64_t t = 0; t < frames; ++t)
    for (int k = 0; k < 16; ++k) m.object_poses[size_t(t * 16 + k)] = (k % 5 == 0) ? 1.f : 0.f;
  return m;
}

// Fills motion.joints from the body model (so that the file is self-consistent after edits to the parameters).
inline void fill_joints(output::MotionFile& m) {
  for (int64_t s = 0; s < m.samples; ++s) {
    const metrics::PosedSample posed = metrics::pose_sample(body::default_body_model(), m, s);
    for (int64_t p = 0; p < 2; ++p)
      for (int64_t t = 0; t < m.frames; ++t)
        std::copy_n(posed.joints.data() + (t * 2 + p) * posed.joints_per_body * 3, output::kMotionJoints * 3,
                    m.joints.data() + ((s * 2 + p) * m.frames + t) * output::kMotionJoints * 3);
  }
}

}  // namespace stacom::test
