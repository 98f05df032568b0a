// engine/geometry/mesh.h — triangle meshes: the in-memory type and the OBJ / glTF 2.0 loaders.
//
// Loaders validate everything they read and throw wf::FormatError ("<file>: <field>: <problem>",
// the field being an OBJ line number or a glTF mesh/primitive/accessor) for what cannot be repaired:
// no triangles, indices out of range, non-finite coordinates, unsupported glTF encodings. What can be
// repaired safely is repaired and reported in LoadedMesh::warnings (the library never prints):
//   - faces with a repeated vertex index or zero area are dropped (they have no area, so sampling,
//     distances, winding numbers and volume are unchanged);
//   - OBJ polygons with more than 3 corners are fan-triangulated from their first corner (exact for
//     convex polygons, which is what exporters write);
//   - unknown OBJ statements, lines/points and non-triangle glTF primitives are skipped.
// Units: metres. LoadOptions::scale multiplies every coordinate (0.01 for the centimetre OBJs of
// ../shared/data/objects); glTF is metres by specification.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/geometry/vec3.h"

namespace stacom::geometry {

struct TriMesh {
  std::vector<Vec3> vertices;                 // (V, 3) metres
  std::vector<std::array<int32_t, 3>> faces;  // (F, 3) vertex indices, counter-clockwise seen from outside
  // (V, 3) unit normals from the file when it has them (OBJ: mean of the corner normals that refer to
  // the vertex; glTF: NORMAL), else empty. Sampling uses face normals, as the release does.
  std::vector<Vec3> vertex_normals;
};

struct LoadOptions {
  double scale = 1.0;  // multiplies every coordinate; must be finite and > 0
};

struct LoadedMesh {
  TriMesh mesh;
  std::vector<std::string> warnings;  // one line each, naming the file
};

// OBJ: v, vn, vt, f with v, v/vt, v/vt/vn and v//vn corners, negative (relative) indices; o, g, s,
// usemtl and mtllib are ignored (groups and materials do not matter for geometry).
LoadedMesh load_obj(const std::string& path, const LoadOptions& options = {});
LoadedMesh parse_obj(const std::string& text, const std::string& name, const LoadOptions& options = {});

// glTF 2.0 (.gltf with external or data-URI buffers, .glb): every triangle primitive of every node of
// the default scene (scene 0 when none is marked default), with the node transforms applied
// (parent · local; matrix or TRS). Primitives of mode TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN are
// used; a negative-determinant transform flips the winding back, as the specification requires.
LoadedMesh load_gltf(const std::string& path, const LoadOptions& options = {});

// By extension: .obj, .gltf, .glb (case-insensitive).
LoadedMesh load_mesh(const std::string& path, const LoadOptions& options = {});

// Checks shared by every loader and by meshes built in code: at least one face, finite vertices,
// indices in range; drops degenerate faces with a warning. Throws wf::FormatError naming `source`.
void validate_and_clean(TriMesh& mesh, const std::string& source, std::vector<std::string>& warnings);

// Per-mesh facts.
struct Aabb {
  Vec3 lo, hi;
  Vec3 extent() const { return hi - lo; }
};
Aabb bounding_box(const std::vector<Vec3>& points);
double triangle_area(const TriMesh& mesh, int64_t face);
Vec3 face_normal(const TriMesh& mesh, int64_t face);  // unit; zero for a zero-area face
double surface_area(const TriMesh& mesh);
// Edges used by exactly one face (holes), and by more than two faces (non-manifold).
struct EdgeReport {
  int64_t boundary_edges = 0;
  int64_t non_manifold_edges = 0;
  int64_t inconsistently_oriented_edges = 0;  // two faces traverse the edge in the same direction
  bool watertight() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && inconsistently_oriented_edges == 0;
  }
};
EdgeReport edge_report(const TriMesh& mesh);

}  // namespace stacom::geometry
