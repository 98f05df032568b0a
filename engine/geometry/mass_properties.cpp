// engine/geometry/mass_properties.cpp — see the header. For the tetrahedron (0, a, b, c) of signed
// volume V = a·(b×c)/6: ∫x dV = V (a + b + c)/4 and ∫x xᵀ dV = V/20 (aaᵀ + bbᵀ + ccᵀ + s sᵀ), s = a + b + c
// (the canonical-tetrahedron covariance, e.g. Blow and Binstock, "How to find the inertia tensor (or
// other mass properties) of a 3D solid body represented by a triangle mesh", 2004). Summed over the
// faces, the parts outside the solid cancel. The inertia about the centre is tr(C)·I − C with
// C = ∫(x − x̄)(x − x̄)ᵀ dm.
#include "engine/geometry/mass_properties.h"

#include <cmath>
#include <stdexcept>

#include "engine/geometry/convex_hull.h"

namespace stacom::geometry {

MassProperties mass_properties(const TriMesh& mesh, double density) {
  if (!(density > 0) || !std::isfinite(density))
    throw std::invalid_argument("mass_properties: density must be finite and > 0");
  // Translating to a point near the mesh first keeps the sums well conditioned far from the origin.
  const Aabb box = bounding_box(mesh.vertices);
  const Vec3 origin = (box.lo + box.hi) * 0.5;
  double volume = 0;
  Vec3 first_moment;
  double second[9] = {};  // ∫ x xᵀ dV about `origin`, row-major
  for (const auto& t : mesh.faces) {
    const Vec3 a = mesh.vertices[t[0]] - origin, b = mesh.vertices[t[1]] - origin, c = mesh.vertices[t[2]] - origin;
    const double v = dot(a, cross(b, c)) / 6.0;
    const Vec3 s = a + b + c;
    volume += v;
    first_moment += s * (v / 4.0);
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k)
        second[r * 3 + k] += v / 20.0 * (a[r] * a[k] + b[r] * b[k] + c[r] * c[k] + s[r] * s[k]);
  }
  if (!(volume > 0))
    throw std::invalid_argument("mass_properties: signed volume " + std::to_string(volume) +
                                " is not positive (open, inside-out or flat mesh)");
  MassProperties out;
  out.volume = volume;
  out.mass = density * volume;
  const Vec3 centre = first_moment * (1.0 / volume);  // relative to `origin`
  out.centre_of_mass = centre + origin;
  double central[9];  // ∫ (x − x̄)(x − x̄)ᵀ dm
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) central[r * 3 + k] = density * (second[r * 3 + k] - volume * centre[r] * centre[k]);
  const double trace = central[0] + central[4] + central[8];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) out.inertia[r * 3 + k] = (r == k ? trace : 0.0) - central[r * 3 + k];
  return out;
}

MassProperties object_mass_properties(const TriMesh& mesh, double density, std::vector<std::string>& warnings,
                                      const std::string& source) {
  const EdgeReport edges = edge_report(mesh);
  if (edges.watertight()) return mass_properties(mesh, density);
  warnings.push_back(source + ": not watertight (" + std::to_string(edges.boundary_edges) + " boundary, " +
                     std::to_string(edges.non_manifold_edges) + " non-manifold, " +
                     std::to_string(edges.inconsistently_oriented_edges) +
                     " inconsistently oriented edges): mass properties from its convex hull");
  MassProperties out = mass_properties(convex_hull(mesh.vertices), density);
  out.from_convex_hull = true;
  return out;
}

}  // namespace stacom::geometry
