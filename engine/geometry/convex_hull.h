// engine/geometry/convex_hull.h — the 3-D convex hull of a point set (quickhull, Barber, Dobkin and
// Huhdanpaa 1996), for the mass properties of open meshes and for collision shapes.
#pragma once

#include <vector>

#include "engine/geometry/mesh.h"

namespace stacom::geometry {

// A closed, consistently oriented triangle mesh (outward normals) whose vertices are a subset of
// `points`. Points within a relative tolerance (1e-10 of the bounding-box diagonal) of a hull face
// count as on it, so near-coplanar input gives a few extra thin triangles rather than a failure.
// Throws std::invalid_argument for fewer than 4 points, non-finite points, or points that span no
// volume (all within the tolerance of a plane).
TriMesh convex_hull(const std::vector<Vec3>& points);

}  // namespace stacom::geometry
