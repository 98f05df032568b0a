// engine/geometry/easing.h — scalar easing curves for procedural motion and scores.
#pragma once

#include <algorithm>

namespace stacom::geometry {

// 0 below edge0, 1 above edge1, the cubic 3u² − 2u³ of u = (x − edge0) / (edge1 − edge0) between.
inline double smoothstep(double edge0, double edge1, double x) {
  const double u = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

// The quintic 6u⁵ − 15u⁴ + 10u³ of the same u: zero first and second derivatives at both edges. A step at
// edge0 when edge1 <= edge0.
inline double smootherstep(double edge0, double edge1, double x) {
  if (edge1 <= edge0) return x < edge0 ? 0.0 : 1.0;
  const double u = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return u * u * u * (u * (6 * u - 15) + 10);
}

}  // namespace stacom::geometry
