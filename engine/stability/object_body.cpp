// engine/stability/object_body.cpp — see object_body.h.
#include "engine/stability/object_body.h"

#include <stdexcept>

#include "engine/geometry/convex_hull.h"
#include "engine/geometry/mass_properties.h"

namespace stacom::stability {

ObjectBody object_body(const geometry::TriMesh& mesh, double mass, double density) {
  if (!(mass > 0) && !(density > 0)) throw std::invalid_argument("object_body: give a mass or a density");
  ObjectBody o;
  const geometry::MassProperties props =
      geometry::object_mass_properties(mesh, density > 0 && !(mass > 0) ? density : 1000.0, o.warnings, "object");
  const double scale = mass > 0 ? mass / props.mass : 1.0;
  o.mass = props.mass * scale;
  o.centre_of_mass = {props.centre_of_mass.x, props.centre_of_mass.y, props.centre_of_mass.z};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) o.inertia(r, c) = props.inertia[size_t(r * 3 + c)] * scale;
  const geometry::TriMesh hull = geometry::convex_hull(mesh.vertices);
  for (const auto& v : hull.vertices) o.hull_vertices.emplace_back(v.x, v.y, v.z);
  for (const auto& f : hull.faces) o.hull_triangles.push_back({f[0], f[1], f[2]});
  for (const auto& v : mesh.vertices) o.mesh_vertices.emplace_back(v.x, v.y, v.z);
  for (const auto& f : mesh.faces) o.mesh_triangles.push_back({f[0], f[1], f[2]});
  return o;
}

}  // namespace stacom::stability
