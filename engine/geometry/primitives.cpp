// engine/geometry/primitives.cpp — meshes made in code (see primitives.h).
#include "engine/geometry/primitives.h"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace stacom::geometry {

// Meshes built face by face repeat the positions their faces share; one vertex per position makes them
// watertight, which the winding-number and edge checks expect. Quadratic, for the small meshes made here.
void merge_equal_vertices(TriMesh& mesh) {
  std::vector<int32_t> remap(mesh.vertices.size());
  std::vector<Vec3> unique;
  for (size_t k = 0; k < mesh.vertices.size(); ++k) {
    int32_t found = -1;
    for (size_t m = 0; m < unique.size() && found < 0; ++m)
      if (norm(unique[m] - mesh.vertices[k]) < 1e-12) found = int32_t(m);
    if (found < 0) {
      found = int32_t(unique.size());
      unique.push_back(mesh.vertices[k]);
    }
    remap[k] = found;
  }
  for (auto& f : mesh.faces)
    for (auto& index : f) index = remap[size_t(index)];
  mesh.vertices = std::move(unique);
}

TriMesh box_mesh(const Vec3& size, int divisions) {
  if (divisions < 1) throw std::invalid_argument("box_mesh: divisions must be >= 1");
  TriMesh mesh;
  const double half[3] = {size.x / 2, size.y / 2, size.z / 2};
  // One face per (axis, sign): the face lies at coordinate `axis` = sign·half; (u, v) span the other two axes,
  // ordered so that u × v points outwards (then the quads' corners run counter-clockwise seen from outside).
  for (int axis = 0; axis < 3; ++axis)
    for (int sign = -1; sign <= 1; sign += 2) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;  // u × v = +axis for this cyclic order
      if (sign < 0) std::swap(u, v);
      const int32_t base = int32_t(mesh.vertices.size());
      for (int j = 0; j <= divisions; ++j)
        for (int i = 0; i <= divisions; ++i) {
          Vec3 p;
          p[axis] = sign * half[axis];
          p[u] = -half[u] + 2 * half[u] * i / divisions;
          p[v] = -half[v] + 2 * half[v] * j / divisions;
          mesh.vertices.push_back(p);
        }
      const int32_t row = divisions + 1;
      for (int j = 0; j < divisions; ++j)
        for (int i = 0; i < divisions; ++i) {
          const int32_t a = base + j * row + i, b = a + 1, c = a + row + 1, d = a + row;
          mesh.faces.push_back({a, b, c});
          mesh.faces.push_back({a, c, d});
        }
    }
  merge_equal_vertices(mesh);
  return mesh;
}

TriMesh cylinder_mesh(double radius, double height, int segments) {
  if (!(radius > 0) || !(height > 0) || segments < 3)
    throw std::invalid_argument("cylinder_mesh: radius and height must be > 0 and segments >= 3");
  constexpr double kPi = 3.14159265358979323846;
  TriMesh mesh;
  const double h = height / 2;
  for (int i = 0; i < segments; ++i) {  // ring vertices: 2i at the bottom, 2i + 1 at the top
    const double a = 2 * kPi * i / segments;
    mesh.vertices.push_back({radius * std::cos(a), -h, -radius * std::sin(a)});
    mesh.vertices.push_back({radius * std::cos(a), h, -radius * std::sin(a)});
  }
  const int32_t bottom = int32_t(mesh.vertices.size()), top = bottom + 1;
  mesh.vertices.push_back({0, -h, 0});
  mesh.vertices.push_back({0, h, 0});
  // Angle a runs counter-clockwise seen from +Y with z = −r·sin(a), so (i, i+1) goes counter-clockwise from above.
  for (int i = 0; i < segments; ++i) {
    const int32_t b0 = 2 * i, t0 = 2 * i + 1, b1 = 2 * ((i + 1) % segments), t1 = b1 + 1;
    mesh.faces.push_back({b0, b1, t1});
    mesh.faces.push_back({b0, t1, t0});
    mesh.faces.push_back({top, t0, t1});
    mesh.faces.push_back({bottom, b1, b0});
  }
  return mesh;
}

TriMesh join_meshes(const std::vector<TriMesh>& parts, const std::vector<Vec3>& offsets) {
  if (parts.size() != offsets.size()) throw std::invalid_argument("join_meshes: one offset per part");
  TriMesh out;
  for (size_t k = 0; k < parts.size(); ++k) {
    const int32_t base = int32_t(out.vertices.size());
    for (const Vec3& v : parts[k].vertices) out.vertices.push_back(v + offsets[k]);
    for (const auto& f : parts[k].faces) out.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  }
  return out;
}

TriMesh table_mesh(const Vec3& size, double top_thickness, double leg) {
  if (!(top_thickness > 0) || !(leg > 0) || top_thickness >= size.y || 2 * leg >= std::min(size.x, size.z))
    throw std::invalid_argument("table_mesh: the top and the legs must fit the table's size");
  const double leg_height = size.y - top_thickness;
  std::vector<TriMesh> parts = {box_mesh({size.x, top_thickness, size.z}, 2)};
  std::vector<Vec3> offsets = {{0, size.y / 2 - top_thickness / 2, 0}};
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sz = -1; sz <= 1; sz += 2) {
      parts.push_back(box_mesh({leg, leg_height, leg}, 1));
      offsets.push_back({sx * (size.x / 2 - leg / 2), -size.y / 2 + leg_height / 2, sz * (size.z / 2 - leg / 2)});
    }
  return join_meshes(parts, offsets);
}

}  // namespace stacom::geometry
