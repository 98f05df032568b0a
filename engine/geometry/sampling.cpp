// engine/geometry/sampling.cpp — see sampling.h. The sampling order (face draws first, then the
// barycentric pairs) follows trimesh.sample.sample_surface (trimesh 3.21/4.4, MIT), read for the
// algorithm; the generator is ours (engine/random.h), so samples do not match numpy's bit for bit.
#include "engine/geometry/sampling.h"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace stacom::geometry {

SurfaceSamples sample_surface(const TriMesh& mesh, int64_t count, Rng& rng) {
  if (count <= 0) throw std::invalid_argument("sample_surface: count must be > 0, got " + std::to_string(count));
  if (mesh.faces.empty()) throw std::invalid_argument("sample_surface: the mesh has no faces");
  const int64_t face_count = int64_t(mesh.faces.size());
  // cumulative_area: (F,) running sum of face areas, in face order.
  std::vector<double> cumulative_area(face_count);
  double total = 0;
  for (int64_t f = 0; f < face_count; ++f) {
    total += triangle_area(mesh, f);
    cumulative_area[f] = total;
  }
  if (!(total > 0)) throw std::invalid_argument("sample_surface: the mesh has zero surface area");

  SurfaceSamples out;
  out.points = Tensor({count, 3});
  out.normals = Tensor({count, 3});
  out.faces.resize(count);
  // Face choice: the first face whose cumulative area exceeds u·total (numpy searchsorted, side right).
  for (int64_t i = 0; i < count; ++i) {
    const double target = rng.uniform() * total;
    const int64_t f =
        std::upper_bound(cumulative_area.begin(), cumulative_area.end(), target) - cumulative_area.begin();
    out.faces[i] = int32_t(std::min(f, face_count - 1));  // u·total < total, the clamp only guards rounding
  }
  for (int64_t i = 0; i < count; ++i) {
    double u = rng.uniform(), v = rng.uniform();
    // The square's upper triangle maps onto the lower one by the point reflection (u, v) → (1 − u, 1 − v).
    if (u + v > 1.0) {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    const auto& t = mesh.faces[out.faces[i]];
    const Vec3& a = mesh.vertices[t[0]];
    const Vec3 p = a + (mesh.vertices[t[1]] - a) * u + (mesh.vertices[t[2]] - a) * v;
    const Vec3 n = face_normal(mesh, out.faces[i]);
    for (int k = 0; k < 3; ++k) {
      out.points.at(i, k) = float(p[k]);
      out.normals.at(i, k) = float(n[k]);
    }
  }
  return out;
}

std::vector<int64_t> farthest_point_sampling(const Tensor& points, int64_t k, int64_t first) {
  if (points.ndim() != 2 || points.dim(1) != 3)
    throw std::invalid_argument("farthest_point_sampling: points must be (N, 3), got " + points.shape().str());
  const int64_t n = points.dim(0);
  if (k < 0 || k > n)
    throw std::invalid_argument("farthest_point_sampling: k = " + std::to_string(k) + " not in [0, " +
                                std::to_string(n) + "]");
  if (k == 0) return {};
  if (first < 0 || first >= n)
    throw std::invalid_argument("farthest_point_sampling: first = " + std::to_string(first) + " out of range");
  // nearest_chosen: (N,) squared distance from each point to the chosen set so far.
  std::vector<double> nearest_chosen(n, std::numeric_limits<double>::infinity());
  std::vector<int64_t> chosen;
  chosen.reserve(k);
  int64_t next = first;
  for (int64_t step = 0; step < k; ++step) {
    chosen.push_back(next);
    const double cx = points.at(next, 0), cy = points.at(next, 1), cz = points.at(next, 2);
    int64_t farthest = -1;
    double farthest_d2 = -1;
    for (int64_t i = 0; i < n; ++i) {
      const double dx = points.at(i, 0) - cx, dy = points.at(i, 1) - cy, dz = points.at(i, 2) - cz;
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 < nearest_chosen[i]) nearest_chosen[i] = d2;
      if (nearest_chosen[i] > farthest_d2) {  // strict: the lowest index wins ties
        farthest_d2 = nearest_chosen[i];
        farthest = i;
      }
    }
    // With duplicate points every remaining distance can be 0: then take the lowest unchosen index,
    // so the k indices stay distinct.
    if (farthest_d2 <= 0 && step + 1 < k) {
      std::vector<uint8_t> taken(n, 0);
      for (int64_t c : chosen) taken[c] = 1;
      farthest = 0;
      while (taken[farthest]) ++farthest;
    }
    next = farthest;
  }
  return chosen;
}

}  // namespace stacom::geometry
