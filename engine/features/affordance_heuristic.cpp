// engine/features/affordance_heuristic.cpp — see affordance_heuristic.h for the definition.
#include "engine/features/affordance_heuristic.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/geometry/easing.h"

namespace stacom::features {

using geometry::smoothstep;

Tensor heuristic_affordance(const Tensor& points, const Tensor& normals, const Tensor& obj_pose) {
  const int64_t n = points.dim(0);
  // up: world +Y in the object frame at the first valid (non-zero) pose: the second row of R is R^T·ŷ.
  double up[3] = {0, 1, 0};
  for (int64_t t = 0; t < obj_pose.dim(0); ++t) {
    const float* m = obj_pose.data() + t * 16;
    if (m[15] == 0.f) continue;  // a padding frame (all zeros)
    up[0] = m[4];
    up[1] = m[5];
    up[2] = m[6];
    break;
  }
  std::vector<double> height(static_cast<size_t>(n));
  double lo = 1e300, hi = -1e300;
  for (int64_t i = 0; i < n; ++i) {
    const float* p = points.data() + i * 3;
    height[size_t(i)] = p[0] * up[0] + p[1] * up[1] + p[2] * up[2];
    lo = std::min(lo, height[size_t(i)]);
    hi = std::max(hi, height[size_t(i)]);
  }
  Tensor score({n});  // score: (N,)
  for (int64_t i = 0; i < n; ++i) {
    const float* q = normals.data() + i * 3;
    const double h = hi - lo > 1e-9 ? (height[size_t(i)] - lo) / (hi - lo) : 0.0;
    const double side = 1.0 - std::min(1.0, std::fabs(q[0] * up[0] + q[1] * up[1] + q[2] * up[2]));
    score.data()[i] = float(0.05 + 0.95 * side * smoothstep(0.4, 1.0, h));
  }
  return score;
}

}  // namespace stacom::features
