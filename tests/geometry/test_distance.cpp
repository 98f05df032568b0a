// tests/geometry/test_distance.cpp — closest points, the BVH against brute force, winding numbers
// (exact and hierarchical), signed distance on box001, the convex hull, and mass properties.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <set>

#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mass_properties.h"
#include "engine/geometry/mesh_distance.h"
#include "engine/random.h"
#include "tests/test_support.h"

using namespace stacom;
using namespace stacom::geometry;

namespace {

// The axis-aligned box [lo, hi] as 8 vertices (index = x + 2y + 4z bits) and 12 outward triangles.
TriMesh make_box(const Vec3& lo, const Vec3& hi) {
  TriMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
  m.faces = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
             {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return m;
}

std::optional<TriMesh> box001() {
  const auto path = test::shared_data("stacom_test01/box001.obj");
  if (!path) return std::nullopt;
  return load_mesh(*path).mesh;
}

double brute_force_distance(const TriMesh& m, const Vec3& q) {
  double best = INFINITY;
  for (const auto& t : m.faces)
    best = std::min(
        best, squared_norm(closest_point_on_triangle(q, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]) - q));
  return std::sqrt(best);
}

// Distance from q to the surface of box [lo, hi] (inside: to the nearest face; outside: to the box).
double box_boundary_distance(const Aabb& b, const Vec3& q, bool inside) {
  if (inside) return std::min({q.x - b.lo.x, b.hi.x - q.x, q.y - b.lo.y, b.hi.y - q.y, q.z - b.lo.z, b.hi.z - q.z});
  const Vec3 d = max(max(b.lo - q, q - b.hi), Vec3{});
  return norm(d);
}

}  // namespace

TEST_CASE(
    "closest point on a triangle: never farther than a dense barycentric grid, never closer than it by more than its "
    "spacing") {
  Rng rng(3);
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 a{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const Vec3 b{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const Vec3 c{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    const Vec3 p{rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)};
    const Vec3 q = closest_point_on_triangle(p, a, b, c);
    const double ours = norm(q - p);
    // q lies in the triangle: its barycentric coordinates are in [0, 1] and it is in the plane.
    const Vec3 n = cross(b - a, c - a);
    const double area2 = squared_norm(n);
    const double wa = dot(cross(c - b, q - b), n) / area2, wb = dot(cross(a - c, q - c), n) / area2;
    CHECK(wa >= -1e-9);
    CHECK(wb >= -1e-9);
    CHECK(1 - wa - wb >= -1e-9);
    CHECK(std::fabs(dot(q - a, n)) <= 1e-9 * std::sqrt(area2));
    const int steps = 200;
    double grid = INFINITY;
    for (int i = 0; i <= steps; ++i)
      for (int j = 0; i + j <= steps; ++j) {
        const Vec3 g = a + (b - a) * (double(i) / steps) + (c - a) * (double(j) / steps);
        grid = std::min(grid, norm(g - p));
      }
    const double spacing = (norm(b - a) + norm(c - a)) / steps;
    CHECK(ours <= grid + 1e-12);
    CHECK(ours >= grid - spacing);
  }
}

TEST_CASE("bvh: closest distance equals the brute force over all triangles of box001") {
  const auto mesh = box001();
  if (!mesh) return;
  const MeshDistance distance(*mesh);
  Rng rng(17);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 q{rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6), rng.uniform(-0.7, 0.7)};
    const MeshDistance::Closest c = distance.closest(q);
    CHECK(c.distance == brute_force_distance(*mesh, q));
    CHECK(norm(c.point - q) == doctest::Approx(c.distance).epsilon(1e-12));
  }
}

TEST_CASE("winding number: exact 1 inside and 0 outside a closed box; hierarchical within tolerance of exact") {
  const TriMesh cube = make_box({0, 0, 0}, {1, 1, 1});
  const MeshDistance d(cube);
  CHECK(d.winding_number_exact({0.5, 0.5, 0.5}) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(d.winding_number_exact({0.9, 0.1, 0.2}) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(std::fabs(d.winding_number_exact({1.5, 0.5, 0.5})) < 1e-12);
  CHECK(std::fabs(d.winding_number_exact({-3, 7, 2})) < 1e-12);
  CHECK(d.signed_distance({0.5, 0.5, 0.25}) == doctest::Approx(-0.25).epsilon(1e-12));
  CHECK(d.signed_distance({2, 0.5, 0.5}) == doctest::Approx(1.0).epsilon(1e-12));

  const auto mesh = box001();
  if (!mesh) return;
  const MeshDistance distance(*mesh);
  Rng rng(23);
  double worst = 0;
  int sign_disagreements = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 q{rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6), rng.uniform(-0.7, 0.7)};
    const double exact = distance.winding_number_exact(q), fast = distance.winding_number(q);
    worst = std::max(worst, std::fabs(exact - fast));
    sign_disagreements += (exact >= 0.5) != (fast >= 0.5);
  }
  MESSAGE("box001: max |w_fast − w_exact| over 2000 points = " << worst);
  // Requirement: 50× inside the 0.5 margin the sign test needs (measured 4.8e-3 with β = 2).
  CHECK(worst < 1e-2);
  CHECK(sign_disagreements == 0);
}

TEST_CASE("signed distance on box001: negative inside, positive outside, magnitude the unsigned distance") {
  const auto mesh = box001();
  if (!mesh) return;
  const MeshDistance distance(*mesh);
  const Aabb box = bounding_box(mesh->vertices);  // extent 0.50 × 0.63 × 0.81 m
  const Vec3 centre = (box.lo + box.hi) * 0.5, half = box.extent() * 0.5;
  // Clearly inside: the centre and points at 60 % of the half-extent towards corners and faces.
  const std::vector<Vec3> inside = {centre, centre + Vec3{0.6 * half.x, 0.6 * half.y, 0.6 * half.z},
                                    centre - Vec3{0.6 * half.x, 0.6 * half.y, 0.6 * half.z},
                                    centre + Vec3{0.6 * half.x, -0.6 * half.y, 0}, centre + Vec3{0, 0, -0.8 * half.z}};
  // Clearly outside: beyond the bounding box on every side.
  const std::vector<Vec3> outside = {centre + Vec3{1.2 * half.x, 0, 0}, centre - Vec3{1.2 * half.x, 0, 0},
                                     centre + Vec3{0, 1.5 * half.y, 0}, centre - Vec3{0, 0, 1.1 * half.z},
                                     box.hi + Vec3{0.1, 0.1, 0.1},      box.lo - Vec3{1, 2, 3}};
  for (const Vec3& q : inside) {
    const double sd = distance.signed_distance(q);
    CHECK(sd < 0);
    CHECK(-sd == brute_force_distance(*mesh, q));
    // The surface lies in the box, so an inside point is no farther from it than from the box faces.
    CHECK(-sd <= box_boundary_distance(box, q, true) + 1e-12);
    CHECK(distance.winding_number(q) > 0.9);
  }
  for (const Vec3& q : outside) {
    const double sd = distance.signed_distance(q);
    CHECK(sd > 0);
    CHECK(sd == brute_force_distance(*mesh, q));
    CHECK(sd >= box_boundary_distance(box, q, false) - 1e-12);
    CHECK(std::fabs(distance.winding_number(q)) < 0.1);
  }
  // The batch entry point: same values as one at a time, and the same bits with 1 and 2 threads.
  Rng rng(31);
  const int64_t n = 3000;
  std::vector<float> queries(n * 3);  // (n, 3)
  for (float& v : queries) v = float(rng.uniform(-0.6, 0.6));
  std::vector<float> one(n), two(n);
  omp_set_num_threads(1);
  distance.signed_distances(queries.data(), n, one.data());
  omp_set_num_threads(2);
  distance.signed_distances(queries.data(), n, two.data());
  CHECK(one == two);
  for (int64_t i = 0; i < n; i += 97)
    CHECK(one[i] == float(distance.signed_distance({queries[i * 3], queries[i * 3 + 1], queries[i * 3 + 2]})));
}

TEST_CASE("convex hull: cube with interior points, random ball, box001; errors") {
  // The 8 corners of the unit cube and 300 interior points: the hull is the cube.
  std::vector<Vec3> points;
  for (int i = 0; i < 8; ++i) points.push_back({double(i & 1), double((i >> 1) & 1), double((i >> 2) & 1)});
  Rng rng(8);
  for (int i = 0; i < 300; ++i)
    points.push_back({rng.uniform(0.01, 0.99), rng.uniform(0.01, 0.99), rng.uniform(0.01, 0.99)});
  std::shuffle(points.begin(), points.end(), std::mt19937(4));
  const TriMesh cube = convex_hull(points);
  CHECK(cube.vertices.size() == 8);
  CHECK(cube.faces.size() == 12);
  CHECK(edge_report(cube).watertight());
  CHECK(mass_properties(cube, 1.0).volume == doctest::Approx(1.0).epsilon(1e-12));

  auto check_hull = [](const std::vector<Vec3>& pts, const TriMesh& hull) {
    CHECK(edge_report(hull).watertight());
    // Euler characteristic of a sphere: V − E + F = 2, with E = 3F/2 for a closed triangle mesh.
    CHECK(int64_t(hull.vertices.size()) - int64_t(hull.faces.size()) * 3 / 2 + int64_t(hull.faces.size()) == 2);
    double worst = -INFINITY;
    for (size_t f = 0; f < hull.faces.size(); ++f) {
      const Vec3 n = face_normal(hull, int64_t(f));
      const Vec3& a = hull.vertices[hull.faces[f][0]];
      for (const Vec3& p : pts) worst = std::max(worst, dot(p - a, n));
    }
    CHECK(worst < 1e-9);  // every input point is inside or on the hull
  };
  std::vector<Vec3> ball;
  while (ball.size() < 2000) {
    const Vec3 p{rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
    if (norm(p) <= 1) ball.push_back(p);
  }
  const TriMesh ball_hull = convex_hull(ball);
  check_hull(ball, ball_hull);
  const double ball_volume = mass_properties(ball_hull, 1.0).volume;
  CHECK(ball_volume < 4.0 / 3.0 * M_PI);
  CHECK(ball_volume > 0.85 * 4.0 / 3.0 * M_PI);

  if (const auto mesh = box001()) {
    const TriMesh hull = convex_hull(mesh->vertices);
    check_hull(mesh->vertices, hull);
    const Vec3 e = bounding_box(mesh->vertices).extent();
    const double v = mass_properties(hull, 1.0).volume;
    CHECK(v <= e.x * e.y * e.z);
    CHECK(v > 0.9 * e.x * e.y * e.z);  // a box with slightly rounded edges
  }

  CHECK_THROWS_AS(convex_hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}), std::invalid_argument);
  CHECK_THROWS_AS(convex_hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.2, 0}}), std::invalid_argument);
  CHECK_THROWS_AS(convex_hull({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}}), std::invalid_argument);
  CHECK_THROWS_AS(convex_hull({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, NAN}}), std::invalid_argument);
}

TEST_CASE("mass properties: unit cube and a translated, rotated box exactly") {
  const MassProperties unit = mass_properties(make_box({0, 0, 0}, {1, 1, 1}), 1.0);
  CHECK(unit.volume == doctest::Approx(1.0).epsilon(1e-14));
  CHECK(unit.mass == doctest::Approx(1.0).epsilon(1e-14));
  for (int k = 0; k < 3; ++k) CHECK(unit.centre_of_mass[k] == doctest::Approx(0.5).epsilon(1e-14));
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      CHECK(unit.inertia[r * 3 + k] == doctest::Approx(r == k ? 1.0 / 6.0 : 0.0).epsilon(1e-13));

  // A 0.50 × 0.63 × 0.81 m box of density 700 kg/m³ centred at (1, 2, 3): I_xx = m(b² + c²)/12, etc.
  const double a = 0.50, b = 0.63, c = 0.81, density = 700;
  TriMesh box = make_box({1 - a / 2, 2 - b / 2, 3 - c / 2}, {1 + a / 2, 2 + b / 2, 3 + c / 2});
  const MassProperties p = mass_properties(box, density);
  const double m = density * a * b * c;
  CHECK(p.mass == doctest::Approx(m).epsilon(1e-12));
  CHECK(p.centre_of_mass.x == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(p.centre_of_mass.y == doctest::Approx(2.0).epsilon(1e-12));
  CHECK(p.centre_of_mass.z == doctest::Approx(3.0).epsilon(1e-12));
  const double expected[3] = {m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      CHECK(p.inertia[r * 3 + k] == doctest::Approx(r == k ? expected[r] : 0.0).epsilon(1e-10).scale(m));

  // Rotated by R (30° about z, then 45° about x) about the origin: I' = R I Rᵀ, centre R·(1, 2, 3).
  const double cz = std::cos(M_PI / 6), sz = std::sin(M_PI / 6), cx = std::cos(M_PI / 4), sx = std::sin(M_PI / 4);
  const double rz[9] = {cz, -sz, 0, sz, cz, 0, 0, 0, 1}, rx[9] = {1, 0, 0, 0, cx, -sx, 0, sx, cx};
  double rot[9] = {};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) rot[r * 3 + k] += rx[r * 3 + j] * rz[j * 3 + k];
  for (Vec3& v : box.vertices) {
    const Vec3 w = v;
    for (int r = 0; r < 3; ++r) v[r] = rot[r * 3] * w.x + rot[r * 3 + 1] * w.y + rot[r * 3 + 2] * w.z;
  }
  const MassProperties q = mass_properties(box, density);
  const Vec3 centre{1, 2, 3};
  for (int r = 0; r < 3; ++r) {
    const double expected_centre = rot[r * 3] * centre.x + rot[r * 3 + 1] * centre.y + rot[r * 3 + 2] * centre.z;
    CHECK(q.centre_of_mass[r] == doctest::Approx(expected_centre).epsilon(1e-12));
    for (int k = 0; k < 3; ++k) {
      double e = 0;  // (R diag(expected) Rᵀ)_rk
      for (int j = 0; j < 3; ++j) e += rot[r * 3 + j] * expected[j] * rot[k * 3 + j];
      CHECK(q.inertia[r * 3 + k] == doctest::Approx(e).epsilon(1e-10).scale(m));
    }
  }

  // Inside-out: rejected.
  TriMesh flipped = make_box({0, 0, 0}, {1, 1, 1});
  for (auto& t : flipped.faces) std::swap(t[1], t[2]);
  CHECK_THROWS_AS(mass_properties(flipped, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(mass_properties(make_box({0, 0, 0}, {1, 1, 1}), 0.0), std::invalid_argument);
}

TEST_CASE("object mass properties: watertight mesh used as is; box001 through its hull with a warning") {
  std::vector<std::string> warnings;
  const MassProperties cube = object_mass_properties(make_box({0, 0, 0}, {2, 1, 1}), 1.0, warnings);
  CHECK(!cube.from_convex_hull);
  CHECK(warnings.empty());
  CHECK(cube.volume == doctest::Approx(2.0));
  const auto mesh = box001();
  if (!mesh) return;
  const MassProperties p = object_mass_properties(*mesh, 100.0, warnings, "box001.obj");
  CHECK(p.from_convex_hull);
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0].find("box001.obj: not watertight (1909 boundary") == 0);
  const Aabb box = bounding_box(mesh->vertices);
  const Vec3 middle = (box.lo + box.hi) * 0.5;
  CHECK(norm(p.centre_of_mass - middle) < 0.01);
  // Close to a solid box of the same extent: each principal moment within 10 %.
  const Vec3 e = box.extent();
  const double m = p.mass;
  CHECK(p.inertia[0] == doctest::Approx(m * (e.y * e.y + e.z * e.z) / 12).epsilon(0.1));
  CHECK(p.inertia[4] == doctest::Approx(m * (e.x * e.x + e.z * e.z) / 12).epsilon(0.1));
  CHECK(p.inertia[8] == doctest::Approx(m * (e.x * e.x + e.y * e.y) / 12).epsilon(0.1));
}
