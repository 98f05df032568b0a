// tests/geometry/test_mesh_io.cpp — OBJ and glTF loading: the syntax forms, the real meshes of
// ../shared/data, node transforms, and one test per loader error.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>

#include "engine/geometry/mass_properties.h"
#include "engine/geometry/mesh.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::geometry;

namespace {

std::string write_file(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = dir + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// The FormatError message of `fn`, or "" if it did not throw one.
template <class F>
std::string error_of(F&& fn) {
  try {
    fn();
  } catch (const wf::FormatError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

bool any_warning_contains(const std::vector<std::string>& warnings, const std::string& needle) {
  for (const auto& w : warnings)
    if (contains(w, needle)) return true;
  return false;
}

std::string base64(const uint8_t* data, size_t n) {
  static const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < n; i += 3) {
    const uint32_t b0 = data[i], b1 = i + 1 < n ? data[i + 1] : 0, b2 = i + 2 < n ? data[i + 2] : 0;
    const uint32_t triple = (b0 << 16) | (b1 << 8) | b2;
    out += alphabet[(triple >> 18) & 63];
    out += alphabet[(triple >> 12) & 63];
    out += i + 1 < n ? alphabet[(triple >> 6) & 63] : '=';
    out += i + 2 < n ? alphabet[triple & 63] : '=';
  }
  return out;
}

// A unit right tetrahedron, outward winding: the same solid the OBJ tests use.
const float kTetraPositions[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
const uint16_t kTetraIndices[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

// A .gltf with the tetrahedron in a data-URI buffer and the given "nodes"/"scenes" JSON.
std::string tetra_gltf(const std::string& nodes_and_scenes, const std::string& index_accessor_extra = "") {
  uint8_t buffer[72];
  std::memcpy(buffer, kTetraPositions, 48);
  std::memcpy(buffer + 48, kTetraIndices, 24);
  return R"({"asset": {"version": "2.0"},
  "buffers": [{"byteLength": 72, "uri": "data:application/octet-stream;base64,)" +
         base64(buffer, 72) + R"("}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,1]},
                {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR")" +
         index_accessor_extra + R"(}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
  )" + nodes_and_scenes +
         "}";
}

}  // namespace

TEST_CASE("obj: v, vn, vt, every corner form, negative indices, polygons fanned") {
  const std::string text =
      "# a unit square pyramid\n"
      "mtllib x.mtl\no pyramid\ng side\nusemtl wood\ns 1\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1 0.2 0.3 0.4\n"  // the last one with vertex colours
      "vt 0 0\nvt 1 0\nvt 1 1\n"
      "vn 0 0 -1\nvn 0 0 1\r\n"
      "f 1//1 4//1 3//1 2//1\n"  // the base: a quad (v//vn), fanned into 2 triangles
      "f 1/1/2 2/2/2 5/3/2\n"    // v/vt/vn
      "f -4/1 -3/2 -1/3\n"       // negative v/vt: 2 3 5
      "f 3 4 5\n"                // plain v
      "f 4 1 5\n";
  const LoadedMesh m = parse_obj(text, "pyramid.obj");
  CHECK(m.mesh.vertices.size() == 5);
  REQUIRE(m.mesh.faces.size() == 6);
  CHECK(m.mesh.faces[0] == std::array<int32_t, 3>{0, 3, 2});
  CHECK(m.mesh.faces[1] == std::array<int32_t, 3>{0, 2, 1});
  CHECK(m.mesh.faces[3] == std::array<int32_t, 3>{1, 2, 4});
  CHECK(m.mesh.vertices[4].z == 1.0);
  CHECK(any_warning_contains(m.warnings, "fan-triangulated"));
  // Normals only on some corners: ignored, with a warning.
  CHECK(m.mesh.vertex_normals.empty());
  CHECK(any_warning_contains(m.warnings, "normals ignored"));
  // A closed, outward pyramid: volume base·height/3.
  CHECK(edge_report(m.mesh).watertight());
  CHECK(mass_properties(m.mesh, 1.0).volume == doctest::Approx(1.0 / 3.0).epsilon(1e-12));
}

TEST_CASE("obj: faces may name vertices defined later in the file") {
  const LoadedMesh m = parse_obj("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", "forward.obj");
  CHECK(m.mesh.faces.size() == 1);
}

TEST_CASE("validate_and_clean: meshes built in code") {
  std::vector<std::string> warnings;
  TriMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 3}};
  CHECK(contains(error_of([&] { validate_and_clean(m, "code", warnings); }),
                 "code: face 0: vertex index 3 out of range [0, 3)"));
  m.faces = {{0, 1, 2}};
  m.vertices[1].y = NAN;
  CHECK(contains(error_of([&] { validate_and_clean(m, "code", warnings); }), "code: vertex 1: non-finite coordinate"));
  m.vertices[1].y = 0;
  m.vertex_normals = {{0, 0, 1}};
  CHECK(contains(error_of([&] { validate_and_clean(m, "code", warnings); }),
                 "code: vertex_normals: expected 3 normals, got 1"));
  m.vertex_normals.clear();
  validate_and_clean(m, "code", warnings);
  CHECK(warnings.empty());
}

TEST_CASE("obj: vertex normals averaged per vertex when every corner has one; scale option") {
  const std::string text = "v 0 0 0\nv 2 0 0\nv 0 2 0\nvn 0 0 2\nf 1//1 2//1 3//1\n";
  LoadOptions options;
  options.scale = 0.5;
  const LoadedMesh m = parse_obj(text, "tri.obj", options);
  REQUIRE(m.mesh.vertex_normals.size() == 3);
  CHECK(m.mesh.vertex_normals[1].z == doctest::Approx(1.0));
  CHECK(m.mesh.vertices[1].x == 1.0);
  CHECK(m.warnings.empty());
}

TEST_CASE("obj: degenerate faces dropped with a warning; unknown statements skipped with a warning") {
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\nf 1 2 4\nl 1 2\ncurv 0 1 1 2\n";
  const LoadedMesh m = parse_obj(text, "degenerate.obj");
  CHECK(m.mesh.faces.size() == 1);
  CHECK(any_warning_contains(m.warnings, "dropped 2 degenerate face(s) (1 with a repeated vertex, 1 with zero area)"));
  CHECK(any_warning_contains(m.warnings, "'l'"));
  CHECK(any_warning_contains(m.warnings, "'curv'"));
}

TEST_CASE("obj: every error names the file and the line") {
  const auto err = [](const std::string& text, const LoadOptions& options = {}) {
    return error_of([&] { parse_obj(text, "bad.obj", options); });
  };
  CHECK(contains(err(""), "bad.obj: vertices: the mesh has no vertices"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "bad.obj: faces: the mesh has no triangles"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
                 "bad.obj: line 4: vertex index 4 out of range (3 vertices)"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n"), "line 4: vertex index 0 out of range"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 2 3\n"), "line 4: vertex index -4 out of range"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2 3\n"), "line 4: texture index 2 out of range (0 vt)"));
  CHECK(
      contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//2 2 3\n"), "line 5: normal index 2 out of range (1 vn)"));
  CHECK(contains(err("v 0 0 0\nv 1 nan 0\n"), "line 2: non-finite coordinate 'nan'"));
  CHECK(contains(err("v 0 0 inf\n"), "line 1: non-finite coordinate 'inf'"));
  CHECK(contains(err("v 0 0 1e999\n"), "line 1: bad number '1e999'"));
  CHECK(contains(err("v 0 0\n"), "line 1: v needs 3 coordinates"));
  CHECK(contains(err("v 0 x 0\n"), "line 1: bad number 'x'"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nf 1 2\n"), "line 3: a face needs at least 3 corners"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n"), "line 4: bad face corner"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf a 2 3\n"), "line 4: bad vertex index"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"), "faces: every face is degenerate"));
  CHECK(contains(err("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 99999999999\n"),
                 "line 5: vertex index 99999999999 out of range"));
  CHECK(contains(err("v 0 0 0\nvt 0 0\nf 1/-2 1 1\n"), "line 3: texture index '-2' out of range"));
  LoadOptions negative_scale;
  negative_scale.scale = -1;
  CHECK(contains(err("v 0 0 0\n", negative_scale), "bad.obj: scale: must be finite and > 0"));
  CHECK(contains(error_of([] { load_obj("/nonexistent/dir/none.obj"); }), "cannot open for reading"));
  CHECK(contains(error_of([] { load_mesh("mesh.stl"); }), "expected .obj, .gltf or .glb"));
}

TEST_CASE("obj: the real meshes of ../shared/data") {
  const auto box = test::shared_data("stacom_test01/box001.obj");
  if (box) {
    const LoadedMesh m = load_mesh(*box);
    CHECK(m.mesh.vertices.size() == 3181);
    CHECK(m.mesh.faces.size() == 5000);
    CHECK(m.warnings.empty());
    // The data README: extent 0.50 × 0.63 × 0.81 m, 1909 boundary and 9 non-manifold edges.
    const Vec3 extent = bounding_box(m.mesh.vertices).extent();
    CHECK(extent.x == doctest::Approx(0.50).epsilon(0.01));
    CHECK(extent.y == doctest::Approx(0.63).epsilon(0.01));
    CHECK(extent.z == doctest::Approx(0.81).epsilon(0.01));
    const EdgeReport edges = edge_report(m.mesh);
    CHECK(edges.boundary_edges == 1909);
    CHECK(edges.non_manifold_edges == 9);
    CHECK(!edges.watertight());
  }
  const auto crate = test::shared_data("objects/crate.obj");
  if (crate) {
    LoadOptions centimetres;
    centimetres.scale = 0.01;
    const LoadedMesh m = load_mesh(*crate, centimetres);
    const Vec3 extent = bounding_box(m.mesh.vertices).extent();
    CHECK(extent.x == doctest::Approx(0.60).epsilon(0.01));  // "60 x 59 x 59 cm"
    CHECK(extent.y == doctest::Approx(0.59).epsilon(0.01));
    CHECK(extent.z == doctest::Approx(0.59).epsilon(0.01));
    CHECK(m.mesh.faces.size() == 864);  // 432 quads, fanned
    CHECK(any_warning_contains(m.warnings, "432 polygon(s)"));
  }
  const auto ammo = test::shared_data("objects/ammoBox.obj");
  if (ammo) {
    LoadOptions centimetres;
    centimetres.scale = 0.01;
    const Vec3 extent = bounding_box(load_mesh(*ammo, centimetres).mesh.vertices).extent();
    // "100 x 52 x 31 cm", in some axis order
    const double longest = std::max({extent.x, extent.y, extent.z});
    CHECK(longest == doctest::Approx(1.00).epsilon(0.02));
  }
}

TEST_CASE("gltf: node transforms (TRS and matrix, nested), default scene only, mirrored winding restored") {
  const std::string dir = test::temp_dir("gltf_nodes");
  // Scene 0: node 0 (T(1,2,3)·S(2)) → child node 1 (Rz 90°) with the mesh; node 2 (matrix: mirror x,
  // translate z −5) with the mesh. Node 3 holds the mesh too but is only in scene 1: not loaded.
  const double s = std::sqrt(0.5);
  const std::string nodes = R"("nodes": [
      {"translation": [1, 2, 3], "scale": [2, 2, 2], "children": [1]},
      {"rotation": [0, 0, )" +
                            std::to_string(s) + ", " + std::to_string(s) + R"(], "mesh": 0},
      {"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,-5,1], "mesh": 0},
      {"translation": [100, 0, 0], "mesh": 0}],
    "scene": 0, "scenes": [{"nodes": [0, 2]}, {"nodes": [3]}])";
  const std::string path = write_file(dir, "tetra.gltf", tetra_gltf(nodes));
  const LoadedMesh m = load_mesh(path);
  REQUIRE(m.mesh.vertices.size() == 8);
  REQUIRE(m.mesh.faces.size() == 8);
  for (int i = 0; i < 4; ++i) {
    const Vec3 p{kTetraPositions[i * 3], kTetraPositions[i * 3 + 1], kTetraPositions[i * 3 + 2]};
    // node 1 in world: (1, 2, 3) + 2·Rz(90°)·p, Rz(90°)(x, y, z) = (−y, x, z)
    const Vec3 expected_a{1 - 2 * p.y, 2 + 2 * p.x, 3 + 2 * p.z};
    const Vec3 expected_b{-p.x, p.y, p.z - 5};
    CHECK(norm(m.mesh.vertices[i] - expected_a) < 1e-6);
    CHECK(norm(m.mesh.vertices[4 + i] - expected_b) < 1e-12);
  }
  // Both copies stay outward-facing: volume 8/6 (scaled by 2) + 1/6 (mirrored, winding flipped back).
  CHECK(mass_properties(m.mesh, 1.0).volume == doctest::Approx(8.0 / 6.0 + 1.0 / 6.0).epsilon(1e-6));
}

TEST_CASE("gltf: the assimp BoxTextured.glb (binary, rotated root node, normals)") {
  const std::string path = "/usr/share/assimp/models/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb";
  if (!std::ifstream(path)) {
    MESSAGE("SKIP: " << path << " not found (apt-get install assimp-testmodels)");
    return;
  }
  const LoadedMesh m = load_mesh(path);
  CHECK(m.mesh.vertices.size() == 24);
  CHECK(m.mesh.faces.size() == 12);
  const Vec3 extent = bounding_box(m.mesh.vertices).extent();
  CHECK(extent.x == doctest::Approx(1.0));
  CHECK(extent.y == doctest::Approx(1.0));
  CHECK(extent.z == doctest::Approx(1.0));
  // The file's normals, carried through the node's rotation, agree with the outward face normals.
  REQUIRE(m.mesh.vertex_normals.size() == 24);
  for (size_t f = 0; f < m.mesh.faces.size(); ++f)
    for (int32_t v : m.mesh.faces[f]) CHECK(dot(m.mesh.vertex_normals[v], face_normal(m.mesh, int64_t(f))) > 0.999);
  // A cube of side 1 whose corners are split per face: not watertight by index, so the hull is used.
  std::vector<std::string> warnings;
  const MassProperties mp = object_mass_properties(m.mesh, 1.0, warnings, path);
  CHECK(mp.from_convex_hull);
  CHECK(mp.volume == doctest::Approx(1.0).epsilon(1e-9));
}

TEST_CASE("gltf: every loader error is a FormatError naming the file and field") {
  const std::string dir = test::temp_dir("gltf_errors");
  const std::string one_node = R"("nodes": [{"mesh": 0}], "scene": 0, "scenes": [{"nodes": [0]}])";
  auto load_text = [&](const std::string& name, const std::string& text) {
    const std::string path = write_file(dir, name, text);
    return error_of([&] { load_gltf(path); });
  };
  CHECK(contains(load_text("garbage.gltf", "{ not json"), "garbage.gltf: gltf:"));
  CHECK(contains(load_text("noscene.gltf", tetra_gltf(R"("nodes": [{"mesh": 0}])")), "scenes: the file has no scene"));
  CHECK(contains(load_text("badnode.gltf", tetra_gltf(R"("nodes": [{"mesh": 0}], "scenes": [{"nodes": [7]}])")),
                 "node index 7 out of range"));
  CHECK(contains(
      load_text(
          "cycle.gltf",
          tetra_gltf(R"("nodes": [{"children": [1]}, {"children": [0], "mesh": 0}], "scenes": [{"nodes": [0]}])")),
      "node reached twice"));
  CHECK(
      contains(load_text("badquat.gltf",
                         tetra_gltf(R"("nodes": [{"mesh": 0, "rotation": [0, 0, 0, 0]}], "scenes": [{"nodes": [0]}])")),
               "rotation: zero or non-finite quaternion"));
  // An index past the 4 vertices: patch index 3 → 9 in the buffer.
  {
    uint16_t indices[12];
    std::memcpy(indices, kTetraIndices, sizeof indices);
    indices[5] = 9;
    uint8_t buffer[72];
    std::memcpy(buffer, kTetraPositions, 48);
    std::memcpy(buffer + 48, indices, 24);
    std::string text = tetra_gltf(one_node);
    const size_t start = text.find("base64,") + 7;
    text.replace(start, text.find('"', start) - start, base64(buffer, 72));
    CHECK(
        contains(load_text("badindex.gltf", text), "primitives[0].indices: index 9 at position 5 out of range [0, 4)"));
  }
  // A NaN coordinate.
  {
    float positions[12];
    std::memcpy(positions, kTetraPositions, sizeof positions);
    positions[4] = std::nanf("");
    uint8_t buffer[72];
    std::memcpy(buffer, positions, 48);
    std::memcpy(buffer + 48, kTetraIndices, 24);
    std::string text = tetra_gltf(one_node);
    const size_t start = text.find("base64,") + 7;
    text.replace(start, text.find('"', start) - start, base64(buffer, 72));
    CHECK(contains(load_text("nan.gltf", text), "POSITION: non-finite value at element 1"));
  }
  // An accessor that claims more elements than its buffer view holds.
  {
    std::string text = tetra_gltf(one_node);
    const std::string from = R"("count": 4, "type": "VEC3")";
    text.replace(text.find(from), from.size(), R"("count": 400, "type": "VEC3")");
    CHECK(contains(load_text("overrun.gltf", text), "accessor extends past the end of its bufferView"));
  }
  // Index count not a multiple of 3.
  {
    std::string text = tetra_gltf(one_node);
    const std::string from = R"("count": 12, "type": "SCALAR")";
    text.replace(text.find(from), from.size(), R"("count": 11, "type": "SCALAR")");
    CHECK(contains(load_text("count.gltf", text), "not a multiple of 3"));
  }
  // No triangles at all (only a points primitive): skipped with a warning, then "no vertices".
  {
    std::string text = tetra_gltf(one_node);
    const std::string from = R"("mode": 4)";
    text.replace(text.find(from), from.size(), R"("mode": 0)");
    CHECK(contains(load_text("points.gltf", text), "the mesh has no vertices"));
  }
  CHECK(contains(error_of([] { load_gltf("/nonexistent/none.glb"); }), "cannot open for reading"));
  // A truncated GLB.
  {
    const std::string glb = "/usr/share/assimp/models/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb";
    std::ifstream in(glb, std::ios::binary);
    if (in) {
      std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      const std::string path = write_file(dir, "truncated.glb", bytes.substr(0, bytes.size() / 2));
      CHECK(contains(error_of([&] { load_gltf(path); }), "truncated.glb: glb:"));
    }
  }
}
