// engine/output/quaternion.cpp — see quaternion.h.
#include "engine/output/quaternion.h"

#include <algorithm>
#include <cmath>

namespace stacom::output {

std::array<float, 4> quaternion_from_matrix(const double* m) {
  // Shepperd's method: divide by the largest of the four candidate 4·q_i², which is never small.
  // m is row-major and acts on column vectors, so q_x ∝ m21 − m12, q_y ∝ m02 − m20, q_z ∝ m10 − m01.
  const double trace = m[0] + m[4] + m[8];
  double q[4];  // x, y, z, w
  if (trace >= m[0] && trace >= m[4] && trace >= m[8]) {
    const double s = std::sqrt(std::max(0.0, 1.0 + trace)) * 2.0;  // 4·w
    q[3] = 0.25 * s;
    q[0] = (m[7] - m[5]) / s;
    q[1] = (m[2] - m[6]) / s;
    q[2] = (m[3] - m[1]) / s;
  } else if (m[0] >= m[4] && m[0] >= m[8]) {
    const double s = std::sqrt(std::max(0.0, 1.0 + m[0] - m[4] - m[8])) * 2.0;  // 4·x
    q[3] = (m[7] - m[5]) / s;
    q[0] = 0.25 * s;
    q[1] = (m[1] + m[3]) / s;
    q[2] = (m[2] + m[6]) / s;
  } else if (m[4] >= m[8]) {
    const double s = std::sqrt(std::max(0.0, 1.0 + m[4] - m[0] - m[8])) * 2.0;  // 4·y
    q[3] = (m[2] - m[6]) / s;
    q[0] = (m[1] + m[3]) / s;
    q[1] = 0.25 * s;
    q[2] = (m[5] + m[7]) / s;
  } else {
    const double s = std::sqrt(std::max(0.0, 1.0 + m[8] - m[0] - m[4])) * 2.0;  // 4·z
    q[3] = (m[3] - m[1]) / s;
    q[0] = (m[2] + m[6]) / s;
    q[1] = (m[5] + m[7]) / s;
    q[2] = 0.25 * s;
  }
  const double sign = q[3] < 0 ? -1.0 : 1.0;
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  return {float(sign * q[0] / norm), float(sign * q[1] / norm), float(sign * q[2] / norm), float(sign * q[3] / norm)};
}

std::array<float, 4> quaternion_from_matrix(const float* rotation) {
  double m[9];
  for (int i = 0; i < 9; ++i) m[i] = rotation[i];
  return quaternion_from_matrix(m);  // the double overload
}

std::array<float, 4> quaternion_from_axis_angle(const float* axis_angle) {
  const double x = axis_angle[0], y = axis_angle[1], z = axis_angle[2];
  const double angle = std::sqrt(x * x + y * y + z * z);
  // sin(θ/2)/θ, by its Taylor series near 0 where the quotient loses precision.
  const double s = angle < 1e-6 ? 0.5 - angle * angle / 48.0 : std::sin(0.5 * angle) / angle;
  double q[4] = {x * s, y * s, z * s, std::cos(0.5 * angle)};
  const double sign = q[3] < 0 ? -1.0 : 1.0;  // angles beyond π: the same rotation with w ≥ 0
  return {float(sign * q[0]), float(sign * q[1]), float(sign * q[2]), float(sign * q[3])};
}

std::vector<float> quaternions_from_matrices(const float* rotations, int64_t count) {
  std::vector<float> out(size_t(count) * 4);
  for (int64_t i = 0; i < count; ++i) {
    const auto q = quaternion_from_matrix(rotations + i * 9);
    std::copy(q.begin(), q.end(), &out[size_t(i) * 4]);
  }
  return out;
}

std::vector<float> quaternions_from_axis_angles(const float* axis_angles, int64_t count) {
  std::vector<float> out(size_t(count) * 4);
  for (int64_t i = 0; i < count; ++i) {
    const auto q = quaternion_from_axis_angle(axis_angles + i * 3);
    std::copy(q.begin(), q.end(), &out[size_t(i) * 4]);
  }
  return out;
}

void make_track_continuous(std::vector<float>& track) {
  for (size_t k = 4; k + 3 < track.size(); k += 4) {
    const float dot = track[k] * track[k - 4] + track[k + 1] * track[k - 3] + track[k + 2] * track[k - 2] +
                      track[k + 3] * track[k - 1];
    if (dot < 0)
      for (int i = 0; i < 4; ++i) track[k + i] = -track[k + i];
  }
}

}  // namespace stacom::output
