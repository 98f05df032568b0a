// engine/geometry/mesh_distance.cpp — the triangle BVH, closest points, winding numbers; see the header.
// The far-field terms: a Taylor expansion of the solid-angle kernel K(x) = (x − q)/|x − q|³ = −∇(1/|x − q|)
// about the node centre c, to second order as in Barill et al. 2018 §3 (derivation ours). With d = c − q
// and r = |d|:
//   J_ij  = ∂_j K_i     = δ_ij/r³ − 3 d_i d_j/r⁵
//   H_ijk = ∂_j∂_k K_i  = 15 d_i d_j d_k/r⁷ − 3 (δ_ij d_k + δ_ik d_j + δ_jk d_i)/r⁵
//   Σ_f ∫_f K·n dA ≈ d·N/r³ + Σ_ij J_ij F_ji + ½ Σ_ijk H_ijk S_ijk
// with N = Σ a_f n_f, F_ji = Σ a_f (x̄_f − c)_j n_i and S_ijk = Σ_f n_i ∫_f (x − c)_j (x − c)_k dA. Both
// moments are exact per triangle because n is constant on it: ∫_f (x − c) dA = a_f (x̄_f − c) and
// ∫_f (x − c)(x − c)ᵀ dA = a_f [(x̄_f − c)(x̄_f − c)ᵀ + (1/12) Σ_v (v − x̄_f)(v − x̄_f)ᵀ].
#include "engine/geometry/mesh_distance.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace stacom::geometry {

double solid_angle(const Vec3& a_in, const Vec3& b_in, const Vec3& c_in, const Vec3& q) {
  const Vec3 a = a_in - q, b = b_in - q, c = c_in - q;
  const double la = norm(a), lb = norm(b), lc = norm(c);
  const double numerator = dot(a, cross(b, c));
  const double denominator = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
  return 2.0 * std::atan2(numerator, denominator);
}

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  // Voronoi regions of the vertices, then of the edges, else the face interior.
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denominator = 1.0 / (va + vb + vc);
  return a + ab * (vb * denominator) + ac * (vc * denominator);
}

namespace {

double box_squared_distance(const Vec3& lo, const Vec3& hi, const Vec3& q) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double below = lo[k] - q[k], above = q[k] - hi[k];
    const double d = below > 0 ? below : (above > 0 ? above : 0.0);
    d2 += d * d;
  }
  return d2;
}

}  // namespace

MeshDistance::MeshDistance(const TriMesh& mesh, const MeshDistanceOptions& options) : mesh_(mesh), options_(options) {
  if (mesh_.faces.empty()) throw std::invalid_argument("MeshDistance: the mesh has no faces");
  if (options_.leaf_size < 1) throw std::invalid_argument("MeshDistance: leaf_size must be ≥ 1");
  if (!(options_.winding_beta > 0)) throw std::invalid_argument("MeshDistance: winding_beta must be > 0");
  const int64_t v_count = int64_t(mesh_.vertices.size());
  for (const auto& t : mesh_.faces)
    for (int32_t i : t)
      if (i < 0 || i >= v_count) throw std::invalid_argument("MeshDistance: face index out of range");
  order_.resize(mesh_.faces.size());
  for (size_t f = 0; f < order_.size(); ++f) order_[f] = int32_t(f);
  nodes_.reserve(2 * mesh_.faces.size() / size_t(options_.leaf_size) + 1);
  build(0, int32_t(order_.size()));
}

int32_t MeshDistance::build(int32_t first, int32_t count) {
  const int32_t index = int32_t(nodes_.size());
  nodes_.push_back(Node{});
  // Bounds, centroid bounds, and the expansion moments of the triangles [first, first + count).
  Vec3 lo{+INFINITY, +INFINITY, +INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  Vec3 centroid_lo = lo, centroid_hi = hi;
  Vec3 weighted_centre;
  double total_area = 0;
  Vec3 dipole;
  for (int32_t i = first; i < first + count; ++i) {
    const auto& t = mesh_.faces[order_[i]];
    const Vec3 &a = mesh_.vertices[t[0]], &b = mesh_.vertices[t[1]], &c = mesh_.vertices[t[2]];
    lo = min(lo, min(a, min(b, c)));
    hi = max(hi, max(a, max(b, c)));
    const Vec3 centroid = (a + b + c) * (1.0 / 3.0);
    centroid_lo = min(centroid_lo, centroid);
    centroid_hi = max(centroid_hi, centroid);
    const Vec3 area_normal = cross(b - a, c - a) * 0.5;  // a_f n_f
    const double area = norm(area_normal);
    weighted_centre += centroid * area;
    total_area += area;
    dipole += area_normal;
  }
  Node node;
  node.lo = lo;
  node.hi = hi;
  node.first = first;
  node.count = count;
  node.centre = total_area > 0 ? weighted_centre * (1.0 / total_area) : (lo + hi) * 0.5;
  node.dipole = dipole;
  for (int32_t i = first; i < first + count; ++i) {
    const auto& t = mesh_.faces[order_[i]];
    const Vec3 &a = mesh_.vertices[t[0]], &b = mesh_.vertices[t[1]], &c = mesh_.vertices[t[2]];
    const Vec3 centroid = (a + b + c) * (1.0 / 3.0);
    const Vec3 offset = centroid - node.centre;
    const Vec3 area_normal = cross(b - a, c - a) * 0.5;  // a_f n_f
    const double area = norm(area_normal);
    const Vec3 unit_normal = area > 0 ? area_normal * (1.0 / area) : Vec3{};
    const Vec3 ea = a - centroid, eb = b - centroid, ec = c - centroid;
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) node.first_moment[j * 3 + i] += offset[j] * area_normal[i];
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        // ∫_f (x − c)_j (x − c)_k dA
        const double moment = area * (offset[j] * offset[k] + (ea[j] * ea[k] + eb[j] * eb[k] + ec[j] * ec[k]) / 12.0);
        for (int i = 0; i < 3; ++i) node.second_moment[(i * 3 + j) * 3 + k] += unit_normal[i] * moment;
      }
    for (int k = 0; k < 3; ++k) node.radius = std::max(node.radius, norm(mesh_.vertices[t[k]] - node.centre));
  }

  if (count > options_.leaf_size) {
    // Split at the median centroid along the longest axis of the centroid bounds.
    const Vec3 extent = centroid_hi - centroid_lo;
    const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    const int32_t half = count / 2;
    auto key = [&](int32_t f) {
      const auto& t = mesh_.faces[f];
      return mesh_.vertices[t[0]][axis] + mesh_.vertices[t[1]][axis] + mesh_.vertices[t[2]][axis];
    };
    // Ties broken by face index, so the tree is a pure function of the mesh.
    std::nth_element(order_.begin() + first, order_.begin() + first + half, order_.begin() + first + count,
                     [&](int32_t x, int32_t y) {
                       const double kx = key(x), ky = key(y);
                       return kx < ky || (kx == ky && x < y);
                     });
    build(first, half);
    node.right = build(first + half, count - half);
  }
  nodes_[index] = node;
  return index;
}

MeshDistance::Closest MeshDistance::closest(const Vec3& q) const {
  Closest best;
  double best_d2 = std::numeric_limits<double>::infinity();
  // stack: (node, squared distance from q to its box), nearer child popped first.
  std::pair<int32_t, double> stack[128];
  int top = 0;
  stack[top++] = {0, box_squared_distance(nodes_[0].lo, nodes_[0].hi, q)};
  while (top > 0) {
    const auto [index, box_d2] = stack[--top];
    if (box_d2 >= best_d2) continue;
    const Node& node = nodes_[index];
    if (node.right < 0) {
      for (int32_t i = node.first; i < node.first + node.count; ++i) {
        const auto& t = mesh_.faces[order_[i]];
        const Vec3 p = closest_point_on_triangle(q, mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
        const double d2 = squared_norm(p - q);
        // Equal distances: the lower face index, so the answer does not depend on the tree layout.
        if (d2 < best_d2 || (d2 == best_d2 && order_[i] < best.face)) {
          best_d2 = d2;
          best.point = p;
          best.face = order_[i];
        }
      }
      continue;
    }
    const int32_t left = index + 1, right = node.right;
    const double dl = box_squared_distance(nodes_[left].lo, nodes_[left].hi, q);
    const double dr = box_squared_distance(nodes_[right].lo, nodes_[right].hi, q);
    if (top + 2 > 128) throw std::logic_error("MeshDistance: BVH deeper than the traversal stack");
    if (dl <= dr) {
      stack[top++] = {right, dr};
      stack[top++] = {left, dl};
    } else {
      stack[top++] = {left, dl};
      stack[top++] = {right, dr};
    }
  }
  best.distance = std::sqrt(best_d2);
  return best;
}

double MeshDistance::winding_node(int32_t index, const Vec3& q) const {
  const Node& node = nodes_[index];
  const Vec3 d = node.centre - q;
  const double r2 = squared_norm(d);
  if (r2 > options_.winding_beta * options_.winding_beta * node.radius * node.radius) {
    const double r = std::sqrt(r2), r3 = r2 * r, r5 = r3 * r2, r7 = r5 * r2;
    // Σ J_ij F_ji = tr(F)/r³ − 3 dᵀF d/r⁵
    const double* f = node.first_moment;
    double dfd = 0;
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) dfd += d[j] * f[j * 3 + i] * d[i];
    const double first_order = (f[0] + f[4] + f[8]) / r3 - 3.0 * dfd / r5;
    // ½ Σ H_ijk S_ijk = ½ [15 Σ d_i d_j d_k S_ijk/r⁷ − 3 (2 Σ_ik S_iik d_k + Σ_i d_i Σ_j S_ijj)/r⁵]
    const double* s = node.second_moment;
    double ddd = 0, contracted = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double sd = 0;  // Σ_k S_ijk d_k
        for (int k = 0; k < 3; ++k) sd += s[(i * 3 + j) * 3 + k] * d[k];
        ddd += d[i] * d[j] * sd;
      }
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) contracted += 2.0 * s[(i * 3 + i) * 3 + k] * d[k] + d[i] * s[(i * 3 + k) * 3 + k];
    const double second_order = 0.5 * (15.0 * ddd / r7 - 3.0 * contracted / r5);
    return dot(d, node.dipole) / r3 + first_order + second_order;
  }
  if (node.right < 0) {
    double sum = 0;
    for (int32_t i = node.first; i < node.first + node.count; ++i) {
      const auto& t = mesh_.faces[order_[i]];
      sum += solid_angle(mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]], q);
    }
    return sum;
  }
  return winding_node(index + 1, q) + winding_node(node.right, q);
}

double MeshDistance::winding_number(const Vec3& q) const { return winding_node(0, q) / (4.0 * M_PI); }

double MeshDistance::winding_number_exact(const Vec3& q) const {
  double sum = 0;
  for (const auto& t : mesh_.faces)
    sum += solid_angle(mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]], q);
  return sum / (4.0 * M_PI);
}

double MeshDistance::signed_distance(const Vec3& q) const {
  const double distance = closest(q).distance;
  return winding_number(q) >= 0.5 ? -distance : distance;
}

void MeshDistance::signed_distances(const float* queries, int64_t n, float* out) const {
#pragma omp parallel for schedule(dynamic, 64)
  for (int64_t i = 0; i < n; ++i)
    out[i] = float(signed_distance(Vec3{queries[i * 3], queries[i * 3 + 1], queries[i * 3 + 2]}));
}

void MeshDistance::unsigned_distances(const float* queries, int64_t n, float* out) const {
#pragma omp parallel for schedule(dynamic, 64)
  for (int64_t i = 0; i < n; ++i)
    out[i] = float(unsigned_distance(Vec3{queries[i * 3], queries[i * 3 + 1], queries[i * 3 + 2]}));
}

}  // namespace stacom::geometry
