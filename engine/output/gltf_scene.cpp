// engine/output/gltf_scene.cpp — see gltf_scene.h. The JSON and the binary chunk are written by hand
// (nlohmann_json) rather than through tinygltf, to control every accessor, alignment and min/max exactly.
//
// Facts from the glTF 2.0 specification (Khronos, registry.khronos.org/glTF/specs/2.0):
//   - GLB: 12-byte header (magic "glTF", version 2, total length), then chunks (length, type, data), the
//     JSON chunk first padded with spaces, the BIN chunk padded with zeros, both to 4 bytes (§4.4);
//   - an accessor's offset must be a multiple of its component size, and vertex attributes' offsets and
//     strides a multiple of 4 (§3.6.2.4); POSITION accessors and animation inputs need min/max (§3.7.2.1,
//     §3.11); matrices are column-major (§3.6.2.2); rotations are unit quaternions (x, y, z, w) and LINEAR
//     rotation sampling is a slerp (§3.11, appendix);
//   - JOINTS_0 is UNSIGNED_BYTE or UNSIGNED_SHORT, WEIGHTS_0 FLOAT with each vertex's weights summing to 1
//     (§3.7.3.3); an UNSIGNED_SHORT index buffer must not hold 65535 (primitive restart, §3.7.2.1);
//   - a skinned mesh's node transform is ignored, only the skeleton's joints place it (§3.7.3.1);
//   - without a NORMAL attribute viewers compute flat normals (§3.7.2.1), which is what a box wants.
#include "engine/output/gltf_scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "engine/geometry/nearest_rotation.h"
#include "engine/output/atomic_file.h"
#include "engine/output/palette.h"

namespace stacom::output {
namespace {

using nlohmann::json;

// glTF enumerations (spec §5.1, accessor.componentType; bufferView.target).
constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kFloat = 5126;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kTriangles = 4;

[[noreturn]] void fail(const std::string& where, const std::string& field, const std::string& problem) {
  throw std::invalid_argument("scene.glb: " + where + ": " + field + ": " + problem);
}

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// ---------------------------------------------------------------------------------------------------
// Object poses
// ---------------------------------------------------------------------------------------------------

// The rotation nearest to the 3×3 block of a 4×4 pose (geometry::nearest_rotation), and how far the block
// was from orthonormal: max |MᵀM − I|.
double pose_rotation(const float* pose4x4, double rotation[9]) {
  double m[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[r * 3 + c] = pose4x4[r * 4 + c];
  geometry::nearest_rotation(m, rotation);
  return geometry::orthonormality_error(m);
}

// ---------------------------------------------------------------------------------------------------
// Binary chunk and accessors
// ---------------------------------------------------------------------------------------------------

class GlbBuilder {
 public:
  json doc = json::object();

  GlbBuilder() {
    for (const char* key : {"accessors", "bufferViews", "meshes", "materials", "nodes", "skins", "animations"})
      doc[key] = json::array();
  }

  // Appends a buffer view holding `bytes` bytes, starting on a 4-byte boundary (which satisfies every
  // component size and the vertex-attribute rule). target 0 means none (animation data, matrices).
  int add_view(const void* data, size_t bytes, int target) {
    while (bin.size() % 4 != 0) bin.push_back(0);
    json view = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}};
    if (target != 0) view["target"] = target;
    const auto* p = static_cast<const uint8_t*>(data);
    bin.insert(bin.end(), p, p + bytes);
    doc["bufferViews"].push_back(view);
    return int(doc["bufferViews"].size()) - 1;
  }

  // A float accessor of `count` elements of `components` floats (VEC3, VEC4, MAT4, SCALAR); with_bounds
  // adds the exact per-component min/max that the spec requires for positions and animation inputs.
  int add_float_accessor(const std::vector<float>& values, int components, const char* type, int target,
                         bool with_bounds) {
    const size_t count = values.size() / size_t(components);
    const int view = add_view(values.data(), values.size() * sizeof(float), target);
    json acc = {{"bufferView", view}, {"componentType", kFloat}, {"count", count}, {"type", type}};
    if (with_bounds) {
      std::vector<float> lo(components, std::numeric_limits<float>::infinity());
      std::vector<float> hi(components, -std::numeric_limits<float>::infinity());
      for (size_t i = 0; i < count; ++i)
        for (int c = 0; c < components; ++c) {
          lo[c] = std::min(lo[c], values[i * components + c]);
          hi[c] = std::max(hi[c], values[i * components + c]);
        }
      // float → double is exact, and the JSON writer prints doubles so that they read back bit for bit.
      acc["min"] = std::vector<double>(lo.begin(), lo.end());
      acc["max"] = std::vector<double>(hi.begin(), hi.end());
    }
    return push_accessor(acc);
  }

  template <class Int>
  int add_int_accessor(const std::vector<Int>& values, int component_type, const char* type, int components,
                       int target) {
    const int view = add_view(values.data(), values.size() * sizeof(Int), target);
    json acc = {{"bufferView", view},
                {"componentType", component_type},
                {"count", values.size() / size_t(components)},
                {"type", type}};
    return push_accessor(acc);
  }

  std::vector<uint8_t> finish() {
    while (bin.size() % 4 != 0) bin.push_back(0);
    doc["buffers"] = json::array({json{{"byteLength", bin.size()}}});
    // Drop empty top-level arrays: the spec requires arrays, when present, to be non-empty.
    for (auto it = doc.begin(); it != doc.end();) {
      if (it->is_array() && it->empty())
        it = doc.erase(it);
      else
        ++it;
    }
    std::string text = doc.dump();
    while (text.size() % 4 != 0) text.push_back(' ');

    std::vector<uint8_t> out;
    const uint64_t total64 = uint64_t(12 + 8 + text.size() + 8 + bin.size());
    if (total64 > 0xFFFFFFFFull)  // the GLB header stores the length in 32 bits
      fail("scene", "size", "the GLB would be " + std::to_string(total64) + " bytes, more than GLB's 4 GiB limit");
    const uint32_t total = uint32_t(total64);
    auto put_u32 = [&out](uint32_t v) {
      for (int i = 0; i < 4; ++i) out.push_back(uint8_t(v >> (8 * i)));  // little-endian
    };
    out.reserve(total);
    put_u32(0x46546C67u);  // "glTF"
    put_u32(2u);
    put_u32(total);
    put_u32(uint32_t(text.size()));
    put_u32(0x4E4F534Au);  // "JSON"
    out.insert(out.end(), text.begin(), text.end());
    put_u32(uint32_t(bin.size()));
    put_u32(0x004E4942u);  // "BIN\0"
    out.insert(out.end(), bin.begin(), bin.end());
    return out;
  }

 private:
  std::vector<uint8_t> bin;
  int push_accessor(const json& acc) {
    doc["accessors"].push_back(acc);
    return int(doc["accessors"].size()) - 1;
  }
};

// Triangle indices as the narrowest type the spec allows for this vertex count.
int add_indices(GlbBuilder& glb, const std::vector<uint32_t>& triangles, int64_t vertex_count) {
  if (vertex_count <= 65535) {  // largest index ≤ 65534: never the restart value 65535
    std::vector<uint16_t> narrow(triangles.begin(), triangles.end());
    return glb.add_int_accessor(narrow, kUnsignedShort, "SCALAR", 1, kElementArrayBuffer);
  }
  return glb.add_int_accessor(triangles, kUnsignedInt, "SCALAR", 1, kElementArrayBuffer);
}

int add_material(GlbBuilder& glb, const std::string& name, const Rgb& colour, bool double_sided) {
  json material = {{"name", name},
                   {"pbrMetallicRoughness",
                    {{"baseColorFactor", {colour[0], colour[1], colour[2], 1.0}},
                     {"metallicFactor", 0.0},
                     {"roughnessFactor", 0.8}}}};
  if (double_sided) material["doubleSided"] = true;
  glb.doc["materials"].push_back(material);
  return int(glb.doc["materials"].size()) - 1;
}

int add_node(GlbBuilder& glb, json node) {
  glb.doc["nodes"].push_back(std::move(node));
  return int(glb.doc["nodes"].size()) - 1;
}

// Area-weighted vertex normals of the rest mesh; a vertex on no (or only degenerate) triangles gets +Y so
// that every normal is a unit vector as the spec requires. normals: (V, 3).
std::vector<float> rest_normals(const std::vector<float>& vertices, const std::vector<uint32_t>& triangles) {
  const size_t vertex_count = vertices.size() / 3;
  std::vector<double> sum(vertex_count * 3, 0.0);  // sum: (V, 3) of unnormalised face normals
  for (size_t f = 0; f + 2 < triangles.size(); f += 3) {
    const float* a = &vertices[triangles[f] * 3];
    const float* b = &vertices[triangles[f + 1] * 3];
    const float* c = &vertices[triangles[f + 2] * 3];
    const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 3; ++i) sum[triangles[f + k] * 3 + i] += n[i];
  }
  std::vector<float> normals(vertex_count * 3);
  for (size_t v = 0; v < vertex_count; ++v) {
    const double len =
        std::sqrt(sum[v * 3] * sum[v * 3] + sum[v * 3 + 1] * sum[v * 3 + 1] + sum[v * 3 + 2] * sum[v * 3 + 2]);
    for (int i = 0; i < 3; ++i) normals[v * 3 + i] = len > 1e-20 ? float(sum[v * 3 + i] / len) : (i == 1 ? 1.f : 0.f);
  }
  return normals;
}

// ---------------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------------

void check_mesh(const std::string& who, const std::vector<float>& vertices, const std::vector<uint32_t>& triangles,
                const char* vertex_field) {
  if (vertices.empty() || vertices.size() % 3 != 0)
    fail(who, vertex_field, "expected (V, 3) with V ≥ 1, got " + std::to_string(vertices.size()) + " floats");
  if (triangles.empty() || triangles.size() % 3 != 0)
    fail(who, "triangles", "expected (F, 3) with F ≥ 1, got " + std::to_string(triangles.size()) + " indices");
  if (vertices.size() / 3 > uint64_t(std::numeric_limits<uint32_t>::max()))
    fail(who, vertex_field, "more than 2^32 − 1 vertices");
  if (!all_finite(vertices)) fail(who, vertex_field, "holds a NaN or an infinity");
  const uint64_t vertex_count = vertices.size() / 3;
  for (size_t i = 0; i < triangles.size(); ++i)
    if (triangles[i] >= vertex_count)
      fail(who, "triangles",
           "index " + std::to_string(triangles[i]) + " at " + std::to_string(i) + " is out of range for " +
               std::to_string(vertex_count) + " vertices");
}

void check_body(const SkinnedBody& body, int64_t frames) {
  const std::string who = body.name.empty() ? std::string("person") : body.name;
  if (body.name.empty()) fail(who, "name", "must not be empty");
  check_mesh(who, body.rest_vertices, body.triangles, "rest_vertices");
  const size_t vertex_count = body.rest_vertices.size() / 3;
  const size_t joint_count = body.parents.size();
  if (joint_count == 0) fail(who, "parents", "expected (J,) with J ≥ 1, got 0 joints");
  if (joint_count > 65536) fail(who, "parents", "more than 65536 joints cannot be indexed by JOINTS_0");
  if (body.parents[0] != -1)
    fail(who, "parents", "parents[0] must be -1 (the root), got " + std::to_string(body.parents[0]));
  for (size_t j = 1; j < joint_count; ++j)
    if (body.parents[j] < 0 || size_t(body.parents[j]) >= j)
      fail(who, "parents",
           "parents[" + std::to_string(j) + "] = " + std::to_string(body.parents[j]) +
               ": expected a parent index in [0, " + std::to_string(j) + ") (joints in tree order, one root)");
  if (body.rest_joints.size() != joint_count * 3)
    fail(who, "rest_joints",
         "expected (" + std::to_string(joint_count) + ", 3), got " + std::to_string(body.rest_joints.size()) +
             " floats");
  if (!all_finite(body.rest_joints)) fail(who, "rest_joints", "holds a NaN or an infinity");
  if (body.joint_names.size() != joint_count)
    fail(who, "joint_names",
         "expected " + std::to_string(joint_count) + " names, got " + std::to_string(body.joint_names.size()));
  std::set<std::string> seen;
  for (const auto& n : body.joint_names) {
    if (n.empty()) fail(who, "joint_names", "a joint name is empty");
    if (!seen.insert(n).second) fail(who, "joint_names", "the name '" + n + "' appears twice");
  }
  if (body.influences.joints.size() != vertex_count * 4 || body.influences.weights.size() != vertex_count * 4)
    fail(who, "influences",
         "expected joints and weights of (" + std::to_string(vertex_count) + ", 4), got " +
             std::to_string(body.influences.joints.size()) + " and " + std::to_string(body.influences.weights.size()) +
             " values");
  for (size_t v = 0; v < vertex_count; ++v) {
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      const float w = body.influences.weights[v * 4 + k];
      const uint16_t j = body.influences.joints[v * 4 + k];
      if (!std::isfinite(w) || w < 0)
        fail(who, "influences.weights", "vertex " + std::to_string(v) + " has a negative or non-finite weight");
      if (j >= joint_count)
        fail(
            who, "influences.joints",
            "vertex " + std::to_string(v) + " names joint " + std::to_string(j) + " of " + std::to_string(joint_count));
      for (int m = 0; m < k; ++m)
        if (w > 0 && body.influences.weights[v * 4 + m] > 0 && body.influences.joints[v * 4 + m] == j)
          fail(who, "influences.joints",
               "vertex " + std::to_string(v) + " names joint " + std::to_string(j) + " twice");
      sum += w;
    }
    if (std::fabs(sum - 1.0) > 1e-5)
      fail(who, "influences.weights",
           "vertex " + std::to_string(v) + " weights sum to " + std::to_string(sum) + ", expected 1");
  }
  if (body.local_rotations.size() != size_t(frames) * joint_count * 4)
    fail(who, "local_rotations",
         "expected (" + std::to_string(frames) + ", " + std::to_string(joint_count) + ", 4), got " +
             std::to_string(body.local_rotations.size()) + " floats");
  if (!all_finite(body.local_rotations)) fail(who, "local_rotations", "holds a NaN or an infinity");
  for (size_t q = 0; q < body.local_rotations.size() / 4; ++q) {
    const float* r = &body.local_rotations[q * 4];
    const double norm =
        std::sqrt(double(r[0]) * r[0] + double(r[1]) * r[1] + double(r[2]) * r[2] + double(r[3]) * r[3]);
    if (std::fabs(norm - 1.0) > 1e-3)
      fail(who, "local_rotations",
           "quaternion of frame " + std::to_string(q / joint_count) + ", joint " + std::to_string(q % joint_count) +
               " has norm " + std::to_string(norm) + ", expected 1");
  }
  if (body.root_translation.size() != size_t(frames) * 3)
    fail(who, "root_translation",
         "expected (" + std::to_string(frames) + ", 3), got " + std::to_string(body.root_translation.size()) +
             " floats");
  if (!all_finite(body.root_translation)) fail(who, "root_translation", "holds a NaN or an infinity");
}

// Per-frame object translation (T, 3) and rotation (T, 4), with all-zero padding frames holding a pose.
void object_tracks(const AnimatedObject& object, int64_t frames, std::vector<float>& translation,
                   std::vector<float>& rotation) {
  const std::string who = object.name.empty() ? std::string("object") : object.name;
  if (object.poses.size() != size_t(frames) * 16)
    fail(who, "poses",
         "expected (" + std::to_string(frames) + ", 4, 4), got " + std::to_string(object.poses.size()) + " floats");
  if (!all_finite(object.poses)) fail(who, "poses", "holds a NaN or an infinity");
  translation.assign(size_t(frames) * 3, 0.f);
  rotation.assign(size_t(frames) * 4, 0.f);
  std::vector<char> is_padding(static_cast<size_t>(frames));
  int64_t first_valid = -1;
  for (int64_t t = 0; t < frames; ++t) {
    const float* m = &object.poses[size_t(t) * 16];
    is_padding[t] = std::all_of(m, m + 16, [](float x) { return x == 0.f; });
    if (is_padding[t]) continue;
    if (first_valid < 0) first_valid = t;
    if (m[12] != 0.f || m[13] != 0.f || m[14] != 0.f || m[15] != 1.f)
      fail(who, "poses", "frame " + std::to_string(t) + ": the last row must be (0, 0, 0, 1)");
    double r[9];
    const double error = pose_rotation(m, r);
    if (error > 0.1)
      fail(who, "poses",
           "frame " + std::to_string(t) + ": the rotation block is " + std::to_string(error) +
               " from orthonormal (at most 0.1 is re-orthonormalised)");
    const auto q = quaternion_from_matrix(r);
    std::copy(q.begin(), q.end(), &rotation[size_t(t) * 4]);
    for (int i = 0; i < 3; ++i) translation[size_t(t) * 3 + i] = m[i * 4 + 3];
  }
  if (first_valid < 0) fail(who, "poses", "every frame is an all-zero (padding) matrix");
  for (int64_t t = 0; t < frames; ++t) {
    if (!is_padding[t]) continue;
    const int64_t source = t < first_valid ? first_valid : t - 1;  // earlier frames are already filled
    std::copy_n(&translation[size_t(source) * 3], 3, &translation[size_t(t) * 3]);
    std::copy_n(&rotation[size_t(source) * 4], 4, &rotation[size_t(t) * 4]);
  }
  make_track_continuous(rotation);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// Public helpers
// ---------------------------------------------------------------------------------------------------

SkinInfluences top4_influences(const float* dense_weights, int64_t vertex_count, int64_t joint_count) {
  if (vertex_count < 0 || joint_count <= 0) throw std::invalid_argument("top4_influences: expected V ≥ 0 and J ≥ 1");
  if (joint_count > 65536) throw std::invalid_argument("top4_influences: more than 65536 joints");
  SkinInfluences out;
  out.joints.assign(size_t(vertex_count) * 4, 0);
  out.weights.assign(size_t(vertex_count) * 4, 0.f);
  for (int64_t v = 0; v < vertex_count; ++v) {
    const float* row = dense_weights + v * joint_count;  // row: (J,)
    int64_t best[4] = {-1, -1, -1, -1};
    for (int64_t j = 0; j < joint_count; ++j) {
      if (!std::isfinite(row[j]) || row[j] < 0)
        throw std::invalid_argument("top4_influences: vertex " + std::to_string(v) + ", joint " + std::to_string(j) +
                                    ": weight must be finite and ≥ 0");
      if (row[j] == 0) continue;
      // Insertion into the sorted top 4; strict '>' keeps the lower index first on ties.
      int slot = 4;
      while (slot > 0 && (best[slot - 1] < 0 || row[j] > row[best[slot - 1]])) --slot;
      if (slot == 4) continue;
      for (int k = 3; k > slot; --k) best[k] = best[k - 1];
      best[slot] = j;
    }
    if (best[0] < 0)
      throw std::invalid_argument("top4_influences: vertex " + std::to_string(v) + " has no weight on any joint");
    double sum = 0;
    for (int k = 0; k < 4 && best[k] >= 0; ++k) sum += row[best[k]];
    float float_sum = 0;
    for (int k = 1; k < 4 && best[k] >= 0; ++k) {
      out.joints[v * 4 + k] = uint16_t(best[k]);
      out.weights[v * 4 + k] = float(row[best[k]] / sum);
      float_sum += out.weights[v * 4 + k];
    }
    // The largest weight takes the rounding remainder, so that the float sum is 1 as closely as float allows.
    out.joints[v * 4] = uint16_t(best[0]);
    out.weights[v * 4] = 1.f - float_sum;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------
// The scene
// ---------------------------------------------------------------------------------------------------

std::vector<uint8_t> build_scene_glb(const SceneInput& scene) {
  if (scene.frames < 1) fail("scene", "frames", "expected T ≥ 1, got " + std::to_string(scene.frames));
  const int64_t frames = scene.frames;
  std::set<std::string> names;
  for (const auto& body : scene.people) {
    check_body(body, frames);
    if (!names.insert(body.name).second) fail(body.name, "name", "two people share this name");
  }
  const std::string object_name = scene.object.name.empty() ? std::string("object") : scene.object.name;
  check_mesh(object_name, scene.object.vertices, scene.object.triangles, "vertices");
  std::vector<float> object_translation, object_rotation;  // (T, 3), (T, 4)
  object_tracks(scene.object, frames, object_translation, object_rotation);

  GlbBuilder glb;
  glb.doc["asset"] = {{"version", "2.0"}, {"generator", scene.generator}};
  json scene_nodes = json::array();
  json animation = {{"name", "motion"}, {"samplers", json::array()}, {"channels", json::array()}};

  // Key times k/30 shared by every sampler. times: (T,)
  std::vector<float> times(static_cast<size_t>(frames));
  for (int64_t k = 0; k < frames; ++k) times[k] = float(double(k) / kSceneFps);
  const int time_accessor = glb.add_float_accessor(times, 1, "SCALAR", 0, /*with_bounds=*/true);
  auto animate = [&](int node, const char* path, const std::vector<float>& values, int components) {
    const int output = glb.add_float_accessor(values, components, components == 4 ? "VEC4" : "VEC3", 0, false);
    animation["samplers"].push_back({{"input", time_accessor}, {"output", output}, {"interpolation", "LINEAR"}});
    animation["channels"].push_back(
        {{"sampler", animation["samplers"].size() - 1}, {"target", {{"node", node}, {"path", path}}}});
  };

  for (size_t p = 0; p < scene.people.size(); ++p) {
    const SkinnedBody& body = scene.people[p];
    const int64_t vertex_count = int64_t(body.rest_vertices.size() / 3);
    const int64_t joint_count = int64_t(body.parents.size());

    // Mesh: positions with bounds, smooth rest normals, top-4 skinning, indices.
    json attributes;
    attributes["POSITION"] = glb.add_float_accessor(body.rest_vertices, 3, "VEC3", kArrayBuffer, true);
    attributes["NORMAL"] =
        glb.add_float_accessor(rest_normals(body.rest_vertices, body.triangles), 3, "VEC3", kArrayBuffer, false);
    if (joint_count <= 256) {
      std::vector<uint8_t> narrow(body.influences.joints.begin(), body.influences.joints.end());
      attributes["JOINTS_0"] = glb.add_int_accessor(narrow, kUnsignedByte, "VEC4", 4, kArrayBuffer);
    } else {
      attributes["JOINTS_0"] = glb.add_int_accessor(body.influences.joints, kUnsignedShort, "VEC4", 4, kArrayBuffer);
    }
    attributes["WEIGHTS_0"] = glb.add_float_accessor(body.influences.weights, 4, "VEC4", kArrayBuffer, false);
    const int indices = add_indices(glb, body.triangles, vertex_count);
    const int material = add_material(glb, body.name, person_colour(int(p)), false);
    glb.doc["meshes"].push_back(
        {{"name", body.name},
         {"primitives",
          json::array(
              {{{"attributes", attributes}, {"indices", indices}, {"material", material}, {"mode", kTriangles}}})}});
    const int mesh = int(glb.doc["meshes"].size()) - 1;

    // Joint nodes in the bind pose: identity rotations, rest offsets from the parent.
    std::vector<int> joint_node(static_cast<size_t>(joint_count));
    for (int64_t j = 0; j < joint_count; ++j) {
      const float* jp = &body.rest_joints[size_t(j) * 3];
      double offset[3] = {jp[0], jp[1], jp[2]};
      if (j > 0) {
        const float* pp = &body.rest_joints[size_t(body.parents[j]) * 3];
        for (int i = 0; i < 3; ++i) offset[i] -= pp[i];
      }
      joint_node[j] = add_node(glb, {{"name", body.name + "_" + body.joint_names[j]},
                                     {"translation", {float(offset[0]), float(offset[1]), float(offset[2])}}});
      if (j > 0) {
        json& parent = glb.doc["nodes"][joint_node[body.parents[j]]];
        if (!parent.contains("children")) parent["children"] = json::array();
        parent["children"].push_back(joint_node[j]);
      }
    }
    // inverse bind matrices: (J, 16) column-major translate(−J_j); the bind pose has no rotation.
    std::vector<float> inverse_bind(size_t(joint_count) * 16, 0.f);
    for (int64_t j = 0; j < joint_count; ++j) {
      float* m = &inverse_bind[size_t(j) * 16];
      m[0] = m[5] = m[10] = m[15] = 1.f;
      for (int i = 0; i < 3; ++i) m[12 + i] = -body.rest_joints[size_t(j) * 3 + i];
    }
    json skin = {{"name", body.name + "_skin"},
                 {"inverseBindMatrices", glb.add_float_accessor(inverse_bind, 16, "MAT4", 0, false)},
                 {"skeleton", joint_node[0]},
                 {"joints", joint_node}};
    glb.doc["skins"].push_back(skin);
    const int skin_index = int(glb.doc["skins"].size()) - 1;
    const int mesh_node = add_node(glb, {{"name", body.name}, {"mesh", mesh}, {"skin", skin_index}});
    scene_nodes.push_back(mesh_node);
    scene_nodes.push_back(joint_node[0]);

    // Animation: one rotation track per joint, the root's translation J_0 + transl(t).
    for (int64_t j = 0; j < joint_count; ++j) {
      std::vector<float> track(size_t(frames) * 4);  // track: (T, 4)
      for (int64_t t = 0; t < frames; ++t) {
        const float* q = &body.local_rotations[(size_t(t) * joint_count + j) * 4];
        const double norm =
            std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3]);
        for (int i = 0; i < 4; ++i) track[size_t(t) * 4 + i] = float(q[i] / norm);
      }
      make_track_continuous(track);
      animate(joint_node[j], "rotation", track, 4);
    }
    std::vector<float> root_track(size_t(frames) * 3);  // root_track: (T, 3)
    for (int64_t t = 0; t < frames; ++t)
      for (int i = 0; i < 3; ++i)
        root_track[size_t(t) * 3 + i] = float(double(body.rest_joints[i]) + body.root_translation[size_t(t) * 3 + i]);
    animate(joint_node[0], "translation", root_track, 3);
  }

  // The object: flat-shaded (no normals), double-sided because captured meshes are rarely closed.
  {
    json attributes;
    attributes["POSITION"] = glb.add_float_accessor(scene.object.vertices, 3, "VEC3", kArrayBuffer, true);
    const int indices = add_indices(glb, scene.object.triangles, int64_t(scene.object.vertices.size() / 3));
    const int material = add_material(glb, object_name, kObjectColour, true);
    glb.doc["meshes"].push_back(
        {{"name", object_name},
         {"primitives",
          json::array(
              {{{"attributes", attributes}, {"indices", indices}, {"material", material}, {"mode", kTriangles}}})}});
    const int mesh = int(glb.doc["meshes"].size()) - 1;
    const int node =
        add_node(glb, {{"name", object_name},
                       {"mesh", mesh},
                       {"translation", {object_translation[0], object_translation[1], object_translation[2]}},
                       {"rotation", {object_rotation[0], object_rotation[1], object_rotation[2], object_rotation[3]}}});
    scene_nodes.push_back(node);
    animate(node, "translation", object_translation, 3);
    animate(node, "rotation", object_rotation, 4);
  }

  glb.doc["animations"].push_back(animation);
  glb.doc["scenes"] = json::array({{{"name", "stacom"}, {"nodes", scene_nodes}}});
  glb.doc["scene"] = 0;
  return glb.finish();
}

void write_scene_glb(const std::string& path, const SceneInput& scene) {
  write_file_atomically(path, build_scene_glb(scene));
}

}  // namespace stacom::output
