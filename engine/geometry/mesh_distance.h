// engine/geometry/mesh_distance.h — point-to-mesh distance and signed distance over a bounding volume
// hierarchy of the triangles, the sign from the generalised winding number.
//
// Sign: a point is inside when its generalised winding number w(q) = Σ Ω_f(q) / 4π (Jacobson, Kavan and
// Sorkine-Hornung 2013) is ≥ 0.5. It needs no watertight mesh: box001.obj has 1909 boundary edges and
// pseudo-normal signs fail on it, while w stays near 1 inside and near 0 outside. w is evaluated
// hierarchically (Barill, Dickson, Schmidt, Levin and Jacobson 2018, "Fast Winding Numbers"): a BVH node
// far from q (|q − c| > β·r) contributes the first three terms of the Taylor expansion of its solid
// angle about its area-weighted centre c; near nodes recurse down to exact solid angles at the leaves.
// Sums run in a fixed traversal order, one query per thread: results do not depend on threads.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/geometry/mesh.h"

namespace stacom::geometry {

struct MeshDistanceOptions {
  int leaf_size = 4;  // triangles per BVH leaf
  // Far-field expansion used at distances above β × node radius. Larger is more accurate and slower;
  // the error falls about as β⁻³ (measured on box001: see tests/geometry/test_distance.cpp).
  double winding_beta = 2.0;
};

class MeshDistance {
 public:
  explicit MeshDistance(const TriMesh& mesh, const MeshDistanceOptions& options = {});

  struct Closest {
    double distance = 0;  // Euclidean, ≥ 0
    Vec3 point;           // the closest point on the surface
    int32_t face = -1;
  };
  Closest closest(const Vec3& q) const;
  double unsigned_distance(const Vec3& q) const { return closest(q).distance; }
  double winding_number(const Vec3& q) const;        // hierarchical approximation
  double winding_number_exact(const Vec3& q) const;  // Σ over every triangle, O(F)
  // Negative inside (winding number ≥ 0.5), positive outside.
  double signed_distance(const Vec3& q) const;
  // queries: (n, 3) → out (n,); parallel over queries.
  void signed_distances(const float* queries, int64_t n, float* out) const;
  void unsigned_distances(const float* queries, int64_t n, float* out) const;

  const TriMesh& mesh() const { return mesh_; }
  int64_t node_count() const { return int64_t(nodes_.size()); }

 private:
  struct Node {
    Vec3 lo, hi;                   // bounding box of the node's triangles
    int32_t first = 0, count = 0;  // leaf: triangles order_[first, first + count)
    int32_t right = -1;            // interior: right child (the left child is the next node); -1 for a leaf
    // Far-field expansion of Σ Ω about `centre` (see mesh_distance.cpp): the moments
    // dipole = Σ a_f n_f, first_moment[j·3 + i] = Σ a_f (x̄_f − c)_j n_i, and
    // second_moment[(i·3 + j)·3 + k] = Σ n_i ∫_f (x − c)_j (x − c)_k dA, with x̄_f the triangle centroid.
    Vec3 centre;
    Vec3 dipole;
    double first_moment[9] = {};
    double second_moment[27] = {};
    double radius = 0;  // max distance from centre to a vertex of the node
  };
  int32_t build(int32_t first, int32_t count);
  double winding_node(int32_t node, const Vec3& q) const;

  TriMesh mesh_;
  MeshDistanceOptions options_;
  std::vector<int32_t> order_;  // (F,) triangle indices, grouped by leaf
  std::vector<Node> nodes_;
};

// The exact solid angle of triangle (a, b, c) seen from q, positive when q is on the side its
// counter-clockwise normal points away from (Van Oosterom and Strackee 1983).
double solid_angle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& q);
// The closest point to p on triangle (a, b, c) (Ericson, Real-Time Collision Detection §5.1.5).
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace stacom::geometry
