// engine/geometry/mass_properties.h — volume, centre of mass and inertia tensor of a solid of uniform
// density bounded by a triangle mesh, for the physics object body.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/geometry/mesh.h"

namespace stacom::geometry {

struct MassProperties {
  double volume = 0;                // m³
  double mass = 0;                  // kg (density · volume)
  Vec3 centre_of_mass;              // m, mesh frame
  std::array<double, 9> inertia{};  // kg·m², about the centre of mass, axes of the mesh frame, row-major
  bool from_convex_hull = false;
};

// The divergence theorem over the triangles (a signed tetrahedron from the origin per face), exact for
// a closed, consistently oriented mesh. Throws std::invalid_argument when the signed volume is not
// positive (an open, inside-out or flat mesh) or the density is not positive.
MassProperties mass_properties(const TriMesh& closed_mesh, double density);

// What the physics body uses: the mesh itself when it is watertight (edge_report), otherwise its
// convex hull, with a warning saying so. An open mesh bounds no volume, and for the boxes, crates and
// furniture StaCOM carries the hull is the solid a grasp sees (the data README suggests it for box001).
MassProperties object_mass_properties(const TriMesh& mesh, double density, std::vector<std::string>& warnings,
                                      const std::string& source = "mesh");

}  // namespace stacom::geometry
