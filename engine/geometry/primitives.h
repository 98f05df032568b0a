// engine/geometry/primitives.h — closed triangle meshes made in code: boxes, cylinders and low tables, centred on
// their bounding box, Y up, counter-clockwise seen from outside, one vertex per position (watertight per part).
#pragma once

#include <vector>

#include "engine/geometry/mesh.h"

namespace stacom::geometry {

// A box of size (x, y, z) m, every face split into divisions × divisions quads.
TriMesh box_mesh(const Vec3& size, int divisions = 4);
// An upright cylinder (axis +Y) of `radius` and `height`, `segments` around, caps fanned from their centres.
TriMesh cylinder_mesh(double radius, double height, int segments = 32);
// A low table: a top slab of (x, top_thickness, z) and four square legs of side `leg` under its corners, the
// whole of height y; the parts touch without overlapping, so their volumes add up.
TriMesh table_mesh(const Vec3& size, double top_thickness, double leg);

// Several closed parts as one mesh (indices offset), each part moved by its offset.
TriMesh join_meshes(const std::vector<TriMesh>& parts, const std::vector<Vec3>& offsets);
// One vertex per position (positions closer than 1e-12 m are merged).
void merge_equal_vertices(TriMesh& mesh);

}  // namespace stacom::geometry
