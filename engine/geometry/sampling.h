// engine/geometry/sampling.h — seeded area-weighted surface sampling and farthest-point sampling.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/geometry/mesh.h"
#include "engine/random.h"
#include "kernels/tensor.h"

namespace stacom::geometry {

struct SurfaceSamples {
  Tensor points;               // (N, 3) float32, object frame, metres
  Tensor normals;              // (N, 3) float32 unit face normals of the sampled faces (object frame)
  std::vector<int32_t> faces;  // (N,) index of the face each sample lies on
};

// N points uniform over the surface (a face is chosen with probability area/total, then a point uniform
// in it), by the algorithm trimesh's sample_surface uses: a uniform draw times the total area searched
// in the cumulative face areas, then barycentric (u, v) uniform in the unit square, reflected to
// (1 − u, 1 − v) when u + v > 1. Draws: 1 per sample for the face, then 2 per sample for (u, v), in
// sample order. The same mesh, count and Rng state give bitwise the same samples.
SurfaceSamples sample_surface(const TriMesh& mesh, int64_t count, Rng& rng);

// Greedy farthest-point sampling: starts at `first`, then repeatedly takes the point whose distance to
// the chosen set is largest (the lowest index on ties). points: (N, 3); returns k distinct indices.
// Distances in double; O(N·k).
std::vector<int64_t> farthest_point_sampling(const Tensor& points, int64_t k, int64_t first = 0);

}  // namespace stacom::geometry
