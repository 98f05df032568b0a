// engine/geometry/convex_hull.cpp — incremental quickhull: an initial tetrahedron, a conflict list of
// outside points per face, then repeatedly the farthest outside point of a face is added by deleting
// the faces it sees and coning the horizon to it. Algorithm from Barber, Dobkin and Huhdanpaa, "The
// Quickhull Algorithm for Convex Hulls" (ACM TOMS 1996); the data structures are ours: each face knows
// its neighbour across each of its three edges, which is all the horizon walk needs.
#include "engine/geometry/convex_hull.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace stacom::geometry {
namespace {

struct HullFace {
  int32_t v[3];                  // counter-clockwise seen from outside
  int32_t neighbour[3];          // neighbour[i]: the face across edge (v[i], v[(i + 1) % 3])
  Vec3 normal;                   // unit outward normal
  double offset;                 // plane: dot(normal, x) = offset
  std::vector<int32_t> outside;  // points strictly above this face (its conflict list)
  bool alive = true;
};

class Quickhull {
 public:
  Quickhull(const std::vector<Vec3>& points, double tolerance) : p_(points), eps_(tolerance) {}

  TriMesh run();

 private:
  double distance(const HullFace& f, int32_t point) const { return dot(f.normal, p_[point]) - f.offset; }
  int32_t add_face(int32_t a, int32_t b, int32_t c);
  void assign(const std::vector<int32_t>& candidates, const std::vector<int32_t>& faces);
  void add_point(int32_t face, int32_t eye);

  const std::vector<Vec3>& p_;
  double eps_;
  std::vector<HullFace> faces_;
};

int32_t Quickhull::add_face(int32_t a, int32_t b, int32_t c) {
  HullFace f;
  f.v[0] = a, f.v[1] = b, f.v[2] = c;
  f.neighbour[0] = f.neighbour[1] = f.neighbour[2] = -1;
  const Vec3 n = cross(p_[b] - p_[a], p_[c] - p_[a]);
  const double length = norm(n);
  f.normal = length > 0 ? n * (1.0 / length) : Vec3{};
  f.offset = dot(f.normal, p_[a]);
  faces_.push_back(std::move(f));
  return int32_t(faces_.size() - 1);
}

// Each candidate goes to the face it is farthest above (first such face on ties); points above none
// are inside the current hull and are dropped for good.
void Quickhull::assign(const std::vector<int32_t>& candidates, const std::vector<int32_t>& faces) {
  for (int32_t point : candidates) {
    int32_t best_face = -1;
    double best = eps_;
    for (int32_t f : faces) {
      const double d = distance(faces_[f], point);
      if (d > best) best = d, best_face = f;
    }
    if (best_face >= 0) faces_[best_face].outside.push_back(point);
  }
}

void Quickhull::add_point(int32_t start, int32_t eye) {
  // 1. The faces the eye sees, by a walk over neighbours from `start` (the visible set is connected).
  std::vector<int32_t> visible{start};
  std::vector<uint8_t> is_visible(faces_.size(), 0);
  is_visible[start] = 1;
  for (size_t i = 0; i < visible.size(); ++i)
    for (int32_t g : faces_[visible[i]].neighbour)
      if (!is_visible[g] && distance(faces_[g], eye) > eps_) {
        is_visible[g] = 1;
        visible.push_back(g);
      }
  // 2. Horizon edges: an edge of a visible face whose neighbour is not visible; cone each to the eye.
  //    The new face (a, b, eye) keeps the old face's orientation of edge a→b, so it points outward.
  std::vector<int32_t> created;
  std::unordered_map<int32_t, int32_t> face_starting_at, face_ending_at;  // horizon vertex → new face
  for (int32_t f : visible)
    for (int e = 0; e < 3; ++e) {
      const int32_t outer = faces_[f].neighbour[e];
      if (is_visible[outer]) continue;
      const int32_t a = faces_[f].v[e], b = faces_[f].v[(e + 1) % 3];
      const int32_t nf = add_face(a, b, eye);
      is_visible.push_back(0);
      faces_[nf].neighbour[0] = outer;
      // The outer face traverses this edge as b→a; that slot now names the new face.
      for (int k = 0; k < 3; ++k)
        if (faces_[outer].v[k] == b && faces_[outer].v[(k + 1) % 3] == a) faces_[outer].neighbour[k] = nf;
      if (!face_starting_at.emplace(a, nf).second || !face_ending_at.emplace(b, nf).second)
        throw std::runtime_error("convex_hull: inconsistent horizon (numerically degenerate input)");
      created.push_back(nf);
    }
  // 3. Neighbours among the new faces: across (b, eye) is the face starting at b, across (eye, a) the
  //    face ending at a.
  for (int32_t nf : created) {
    const auto next = face_starting_at.find(faces_[nf].v[1]);
    const auto previous = face_ending_at.find(faces_[nf].v[0]);
    if (next == face_starting_at.end() || previous == face_ending_at.end())
      throw std::runtime_error("convex_hull: open horizon (numerically degenerate input)");
    faces_[nf].neighbour[1] = next->second;
    faces_[nf].neighbour[2] = previous->second;
  }
  // 4. The visible faces go; their outside points move to the new faces (or are now inside).
  std::vector<int32_t> orphans;
  for (int32_t f : visible) {
    for (int32_t point : faces_[f].outside)
      if (point != eye) orphans.push_back(point);
    faces_[f].outside.clear();
    faces_[f].alive = false;
  }
  assign(orphans, created);
}

TriMesh Quickhull::run() {
  const int32_t n = int32_t(p_.size());
  // Initial tetrahedron: the farthest pair among the axis extremes, the point farthest from their
  // line, the point farthest from the plane of those three.
  int32_t extremes[6] = {0, 0, 0, 0, 0, 0};
  for (int32_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      if (p_[i][k] < p_[extremes[2 * k]][k]) extremes[2 * k] = i;
      if (p_[i][k] > p_[extremes[2 * k + 1]][k]) extremes[2 * k + 1] = i;
    }
  int32_t i0 = extremes[0], i1 = extremes[1];
  double best = -1;
  for (int a = 0; a < 6; ++a)
    for (int b = a + 1; b < 6; ++b)
      if (const double d = squared_norm(p_[extremes[a]] - p_[extremes[b]]); d > best)
        best = d, i0 = extremes[a], i1 = extremes[b];
  if (std::sqrt(best) <= eps_) throw std::invalid_argument("convex_hull: all points coincide");
  const Vec3 axis = (p_[i1] - p_[i0]) * (1.0 / norm(p_[i1] - p_[i0]));
  int32_t i2 = -1;
  best = eps_;
  for (int32_t i = 0; i < n; ++i)
    if (const double d = norm(cross(p_[i] - p_[i0], axis)); d > best) best = d, i2 = i;
  if (i2 < 0) throw std::invalid_argument("convex_hull: the points are collinear (no volume)");
  const Vec3 plane = cross(p_[i1] - p_[i0], p_[i2] - p_[i0]) * (1.0 / norm(cross(p_[i1] - p_[i0], p_[i2] - p_[i0])));
  int32_t i3 = -1;
  best = eps_;
  for (int32_t i = 0; i < n; ++i)
    if (const double d = std::fabs(dot(p_[i] - p_[i0], plane)); d > best) best = d, i3 = i;
  if (i3 < 0) throw std::invalid_argument("convex_hull: the points are coplanar (no volume)");
  // Orient so that i3 lies below the base (i0, i1, i2); then all four faces point outward.
  if (dot(p_[i3] - p_[i0], plane) > 0) std::swap(i1, i2);
  add_face(i0, i1, i2);
  add_face(i0, i3, i1);
  add_face(i1, i3, i2);
  add_face(i2, i3, i0);
  // Neighbours of the tetrahedron by matching reversed edges.
  for (int32_t f = 0; f < 4; ++f)
    for (int e = 0; e < 3; ++e) {
      const int32_t a = faces_[f].v[e], b = faces_[f].v[(e + 1) % 3];
      for (int32_t g = 0; g < 4; ++g)
        for (int k = 0; k < 3; ++k)
          if (faces_[g].v[k] == b && faces_[g].v[(k + 1) % 3] == a) faces_[f].neighbour[e] = g;
    }
  std::vector<int32_t> candidates;
  for (int32_t i = 0; i < n; ++i)
    if (i != i0 && i != i1 && i != i2 && i != i3) candidates.push_back(i);
  assign(candidates, {0, 1, 2, 3});

  // Main loop: the lowest-numbered live face with outside points, its farthest point.
  for (size_t f = 0; f < faces_.size(); ++f) {
    if (!faces_[f].alive || faces_[f].outside.empty()) continue;
    int32_t eye = faces_[f].outside[0];
    double farthest = distance(faces_[f], eye);
    for (int32_t point : faces_[f].outside)
      if (const double d = distance(faces_[f], point); d > farthest) farthest = d, eye = point;
    add_point(int32_t(f), eye);
  }

  // Compact: the live faces, and only the points they use.
  TriMesh hull;
  std::vector<int32_t> remap(p_.size(), -1);
  for (const HullFace& f : faces_) {
    if (!f.alive) continue;
    std::array<int32_t, 3> t;
    for (int k = 0; k < 3; ++k) {
      if (remap[f.v[k]] < 0) {
        remap[f.v[k]] = int32_t(hull.vertices.size());
        hull.vertices.push_back(p_[f.v[k]]);
      }
      t[k] = remap[f.v[k]];
    }
    hull.faces.push_back(t);
  }
  return hull;
}

}  // namespace

TriMesh convex_hull(const std::vector<Vec3>& points) {
  if (points.size() < 4)
    throw std::invalid_argument("convex_hull: needs at least 4 points, got " + std::to_string(points.size()));
  if (points.size() > size_t(INT32_MAX)) throw std::invalid_argument("convex_hull: too many points");
  for (const Vec3& p : points)
    if (!is_finite(p)) throw std::invalid_argument("convex_hull: non-finite point");
  const Aabb box = bounding_box(points);
  const double tolerance = 1e-10 * norm(box.extent());
  return Quickhull(points, tolerance).run();
}

}  // namespace stacom::geometry
