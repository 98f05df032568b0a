// engine/geometry/gltf.cpp — glTF 2.0 / GLB mesh loading through tinygltf (Debian's shared
// libtinygltf: the implementation lives in the library, so no TINYGLTF_IMPLEMENTATION here).
// Facts from the glTF 2.0 specification (Khronos): node matrices are column-major; a node's local
// transform is T·R·S when given as TRS; rotations are unit quaternions (x, y, z, w); a transform with a
// negative determinant reverses the winding order; accessor component types 5121/5123/5125 are
// unsigned byte/short/int and 5126 is float; primitive modes 4/5/6 are triangles/strip/fan.
#include <tiny_gltf.h>

#include <array>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>

#include "engine/geometry/mesh.h"
#include "weights_format/npy.h"

namespace stacom::geometry {

using wf::FormatError;

namespace {

using Mat4 = std::array<double, 16>;  // row-major: m[r * 4 + c]

Mat4 identity4() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4 multiply(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k)
      for (int col = 0; col < 4; ++col) c[r * 4 + col] += a[r * 4 + k] * b[k * 4 + col];
  return c;
}

Mat4 node_local_transform(const tinygltf::Node& node, const std::string& file, const std::string& field) {
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) throw FormatError(file, field + ".matrix", "expected 16 numbers");
    Mat4 m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[r * 4 + c] = node.matrix[c * 4 + r];  // stored column-major
    for (double v : m)
      if (!std::isfinite(v)) throw FormatError(file, field + ".matrix", "non-finite value");
    return m;
  }
  Mat4 t = identity4(), r = identity4(), s = identity4();
  if (!node.translation.empty()) {
    if (node.translation.size() != 3) throw FormatError(file, field + ".translation", "expected 3 numbers");
    for (int k = 0; k < 3; ++k) t[k * 4 + 3] = node.translation[k];
  }
  if (!node.rotation.empty()) {
    if (node.rotation.size() != 4) throw FormatError(file, field + ".rotation", "expected a quaternion (x, y, z, w)");
    double x = node.rotation[0], y = node.rotation[1], z = node.rotation[2], w = node.rotation[3];
    const double length = std::sqrt(x * x + y * y + z * z + w * w);
    if (!(length > 0) || !std::isfinite(length))
      throw FormatError(file, field + ".rotation", "zero or non-finite quaternion");
    x /= length, y /= length, z /= length, w /= length;  // the specification requires unit length
    r = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),     0,
         2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),     0,
         2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y), 0,
         0,                       0,                       0,                       1};
  }
  if (!node.scale.empty()) {
    if (node.scale.size() != 3) throw FormatError(file, field + ".scale", "expected 3 numbers");
    for (int k = 0; k < 3; ++k) s[k * 4 + k] = node.scale[k];
  }
  Mat4 m = multiply(t, multiply(r, s));
  for (double v : m)
    if (!std::isfinite(v)) throw FormatError(file, field, "non-finite transform");
  return m;
}

double determinant3(const Mat4& m) {
  return m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
         m[2] * (m[4] * m[9] - m[5] * m[8]);
}

// Where the bytes of element i of an accessor start, after checking that all `count` elements lie
// inside the buffer view and the buffer.
struct AccessorView {
  const uint8_t* base = nullptr;
  size_t stride = 0;
  size_t count = 0;
};

AccessorView checked_view(const tinygltf::Model& model, int accessor_index, int expected_type,
                          const std::string& file, const std::string& field) {
  if (accessor_index < 0 || size_t(accessor_index) >= model.accessors.size())
    throw FormatError(file, field, "accessor index " + std::to_string(accessor_index) + " out of range");
  const tinygltf::Accessor& acc = model.accessors[accessor_index];
  const std::string where = field + " (accessor " + std::to_string(accessor_index) + ")";
  if (acc.sparse.isSparse) throw FormatError(file, where, "sparse accessors are not supported");
  if (acc.type != expected_type)
    throw FormatError(file, where, "unexpected accessor type " + std::to_string(acc.type));
  if (acc.bufferView < 0 || size_t(acc.bufferView) >= model.bufferViews.size())
    throw FormatError(file, where, "no valid bufferView");
  const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
  if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size())
    throw FormatError(file, where, "bufferView names a missing buffer");
  const tinygltf::Buffer& buffer = model.buffers[view.buffer];
  const int component_size = tinygltf::GetComponentSizeInBytes(uint32_t(acc.componentType));
  const int components = tinygltf::GetNumComponentsInType(uint32_t(acc.type));
  if (component_size <= 0 || components <= 0) throw FormatError(file, where, "unknown component type");
  const size_t element_size = size_t(component_size) * size_t(components);
  const size_t stride = view.byteStride == 0 ? element_size : view.byteStride;
  if (stride < element_size) throw FormatError(file, where, "byteStride smaller than one element");
  const size_t count = acc.count;
  const size_t view_end = view.byteOffset + view.byteLength;
  if (view_end < view.byteOffset || view_end > buffer.data.size())
    throw FormatError(file, where, "bufferView extends past the end of its buffer");
  // byteOffset is checked on its own: added to the rest, a huge one wraps the sum round to a small end.
  if (acc.byteOffset > view.byteLength) throw FormatError(file, where, "accessor starts past the end of its bufferView");
  if (count > 0) {
    if ((count - 1) > (SIZE_MAX - element_size) / stride ||
        stride * (count - 1) + element_size > view.byteLength - acc.byteOffset)
      throw FormatError(file, where, "accessor extends past the end of its bufferView");
  }
  return {buffer.data.data() + view.byteOffset + acc.byteOffset, stride, count};
}

std::vector<Vec3> read_vec3_floats(const tinygltf::Model& model, int accessor_index, const std::string& file,
                                   const std::string& field) {
  const AccessorView v = checked_view(model, accessor_index, TINYGLTF_TYPE_VEC3, file, field);
  if (model.accessors[accessor_index].componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
    throw FormatError(file, field, "expected float components (quantized attributes are not supported)");
  std::vector<Vec3> out(v.count);
  for (size_t i = 0; i < v.count; ++i) {
    float xyz[3];
    std::memcpy(xyz, v.base + i * v.stride, sizeof xyz);
    out[i] = {xyz[0], xyz[1], xyz[2]};
    if (!is_finite(out[i])) throw FormatError(file, field, "non-finite value at element " + std::to_string(i));
  }
  return out;
}

std::vector<uint32_t> read_indices(const tinygltf::Model& model, int accessor_index, const std::string& file,
                                   const std::string& field) {
  const AccessorView v = checked_view(model, accessor_index, TINYGLTF_TYPE_SCALAR, file, field);
  const int type = model.accessors[accessor_index].componentType;
  std::vector<uint32_t> out(v.count);
  for (size_t i = 0; i < v.count; ++i) {
    const uint8_t* p = v.base + i * v.stride;
    if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
      out[i] = *p;
    } else if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      uint16_t x;
      std::memcpy(&x, p, 2);
      out[i] = x;
    } else if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      uint32_t x;
      std::memcpy(&x, p, 4);
      out[i] = x;
    } else {
      throw FormatError(file, field, "indices must be unsigned byte, short or int");
    }
  }
  return out;
}

// The no-op image loader: textures do not matter for geometry, so they are neither decoded nor checked.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;
}

struct SceneWalker {
  const tinygltf::Model& model;
  const std::string& file;
  double scale;
  LoadedMesh& out;
  std::vector<uint8_t> visited;  // (nodes,) guards against cycles and shared children

  void add_primitive(const tinygltf::Primitive& prim, const Mat4& world, const std::string& field) {
    const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN) {
      out.warnings.push_back(file + ": " + field + ": skipped (mode " + std::to_string(mode) + " is not triangles)");
      return;
    }
    const auto position = prim.attributes.find("POSITION");
    if (position == prim.attributes.end()) throw FormatError(file, field, "primitive has no POSITION attribute");
    const std::vector<Vec3> local = read_vec3_floats(model, position->second, file, field + ".POSITION");
    std::vector<Vec3> normals;
    if (const auto n = prim.attributes.find("NORMAL"); n != prim.attributes.end()) {
      normals = read_vec3_floats(model, n->second, file, field + ".NORMAL");
      if (normals.size() != local.size())
        throw FormatError(file, field + ".NORMAL", "count " + std::to_string(normals.size()) +
                                                       " differs from POSITION count " + std::to_string(local.size()));
    }
    std::vector<uint32_t> indices;
    if (prim.indices >= 0) {
      indices = read_indices(model, prim.indices, file, field + ".indices");
    } else {
      indices.resize(local.size());
      for (size_t i = 0; i < indices.size(); ++i) indices[i] = uint32_t(i);
    }
    for (size_t i = 0; i < indices.size(); ++i)
      if (indices[i] >= local.size())
        throw FormatError(file, field + ".indices", "index " + std::to_string(indices[i]) + " at position " +
                                                        std::to_string(i) + " out of range [0, " +
                                                        std::to_string(local.size()) + ")");

    // Vertices to world: p' = scale · (A·p + t). Normals by the cofactor matrix det(A)·A^{-T}, whose
    // direction is that of the inverse transpose up to the sign of det(A), hence the sign fix.
    const bool flips = determinant3(world) < 0;
    const size_t first = out.mesh.vertices.size();
    if (first + local.size() > size_t(INT32_MAX)) throw FormatError(file, field, "more than 2^31 vertices");
    for (const Vec3& p : local) {
      Vec3 q;
      for (int r = 0; r < 3; ++r) q[r] = world[r * 4 + 0] * p.x + world[r * 4 + 1] * p.y + world[r * 4 + 2] * p.z + world[r * 4 + 3];
      out.mesh.vertices.push_back(q * scale);
    }
    if (!normals.empty()) {
      const Mat4& m = world;
      const double cof[9] = {m[5] * m[10] - m[6] * m[9], m[6] * m[8] - m[4] * m[10], m[4] * m[9] - m[5] * m[8],
                             m[2] * m[9] - m[1] * m[10], m[0] * m[10] - m[2] * m[8], m[1] * m[8] - m[0] * m[9],
                             m[1] * m[6] - m[2] * m[5], m[2] * m[4] - m[0] * m[6], m[0] * m[5] - m[1] * m[4]};
      out.mesh.vertex_normals.resize(first);  // keeps normals aligned with vertices
      for (const Vec3& n : normals) {
        Vec3 q{cof[0] * n.x + cof[1] * n.y + cof[2] * n.z, cof[3] * n.x + cof[4] * n.y + cof[5] * n.z,
               cof[6] * n.x + cof[7] * n.y + cof[8] * n.z};
        const double length = norm(q);
        out.mesh.vertex_normals.push_back(length > 0 ? q * ((flips ? -1.0 : 1.0) / length) : Vec3{});
      }
    } else {
      has_missing_normals = true;
    }
    auto add_triangle = [&](uint32_t a, uint32_t b, uint32_t c) {
      if (flips) std::swap(b, c);
      out.mesh.faces.push_back({int32_t(first + a), int32_t(first + b), int32_t(first + c)});
    };
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (indices.size() % 3 != 0)
        throw FormatError(file, field, "TRIANGLES primitive with " + std::to_string(indices.size()) +
                                           " indices (not a multiple of 3)");
      for (size_t i = 0; i + 2 < indices.size(); i += 3) add_triangle(indices[i], indices[i + 1], indices[i + 2]);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (size_t i = 0; i + 2 < indices.size(); ++i) {
        if (i % 2 == 0) add_triangle(indices[i], indices[i + 1], indices[i + 2]);
        else add_triangle(indices[i + 1], indices[i], indices[i + 2]);
      }
    } else {
      for (size_t i = 1; i + 1 < indices.size(); ++i) add_triangle(indices[0], indices[i], indices[i + 1]);
    }
  }

  void walk(int node_index, const Mat4& parent, int depth) {
    if (node_index < 0 || size_t(node_index) >= model.nodes.size())
      throw FormatError(file, "nodes", "node index " + std::to_string(node_index) + " out of range");
    const std::string field = "nodes[" + std::to_string(node_index) + "]";
    if (visited[node_index] || depth > 1000)
      throw FormatError(file, field, "node reached twice (the node hierarchy must be a forest)");
    visited[node_index] = 1;
    const tinygltf::Node& node = model.nodes[node_index];
    const Mat4 world = multiply(parent, node_local_transform(node, file, field));
    if (node.mesh >= 0) {
      if (size_t(node.mesh) >= model.meshes.size())
        throw FormatError(file, field + ".mesh", "mesh index " + std::to_string(node.mesh) + " out of range");
      const tinygltf::Mesh& mesh = model.meshes[node.mesh];
      for (size_t p = 0; p < mesh.primitives.size(); ++p)
        add_primitive(mesh.primitives[p], world,
                      "meshes[" + std::to_string(node.mesh) + "].primitives[" + std::to_string(p) + "]");
    }
    for (int child : node.children) walk(child, world, depth + 1);
  }

  bool has_missing_normals = false;
};

}  // namespace

LoadedMesh load_gltf(const std::string& path, const LoadOptions& options) {
  if (!std::isfinite(options.scale) || options.scale <= 0)
    throw FormatError(path, "scale", "must be finite and > 0, got " + std::to_string(options.scale));
  // GLB by its magic, not by its name.
  char magic[4] = {0, 0, 0, 0};
  bool binary = false;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw FormatError(path, "file", "cannot open for reading");
    in.read(magic, 4);
    binary = std::memcmp(magic, "glTF", 4) == 0;
    // tinygltf 2.7 checks the BIN chunk's length without its 8-byte chunk header, so a BIN chunk running past
    // the file's length by up to 8 bytes would be read past the end of tinygltf's buffer: refused here.
    const auto le32 = [](const uint8_t* p) {
      return uint64_t(p[0]) | uint64_t(p[1]) << 8 | uint64_t(p[2]) << 16 | uint64_t(p[3]) << 24;
    };
    uint8_t header[16], bin_length[4];  // after the magic: version, length, JSON chunk length and type
    if (binary && in.read(reinterpret_cast<char*>(header), 16)) {
      const uint64_t length = le32(header + 4), bin_chunk = 20 + le32(header + 8);
      if (bin_chunk + 8 <= length && in.seekg(std::streamoff(bin_chunk)) &&
          in.read(reinterpret_cast<char*>(bin_length), 4) && bin_chunk + 8 + le32(bin_length) > length)
        throw FormatError(path, "glb", "BIN chunk of " + std::to_string(le32(bin_length)) + " bytes at offset " +
                                           std::to_string(bin_chunk) + " runs past the file's declared length " +
                                           std::to_string(length));
    }
  }

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&skip_image, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromFile(&model, &error, &warning, path)
                : loader.LoadASCIIFromFile(&model, &error, &warning, path);
  } catch (const std::exception& e) {
    // tinygltf 2.7 throws on some malformed files (std::out_of_range for a GLB buffer of byteLength 0).
    error = std::string("tinygltf failed: ") + e.what();
  }
  if (!ok) {
    std::string message = error.empty() ? "tinygltf could not parse the file" : error;
    for (char& c : message)
      if (c == '\n') c = ' ';
    throw FormatError(path, binary ? "glb" : "gltf", message);
  }

  LoadedMesh result;
  if (!warning.empty()) {
    for (char& c : warning)
      if (c == '\n') c = ' ';
    result.warnings.push_back(path + ": tinygltf: " + warning);
  }
  if (model.scenes.empty()) throw FormatError(path, "scenes", "the file has no scene");
  int scene = model.defaultScene;
  if (scene < 0) {
    scene = 0;
    if (model.scenes.size() > 1) result.warnings.push_back(path + ": no default scene; using scene 0");
  }
  if (size_t(scene) >= model.scenes.size())
    throw FormatError(path, "scene", "default scene " + std::to_string(scene) + " out of range");

  SceneWalker walker{model, path, options.scale, result, std::vector<uint8_t>(model.nodes.size(), 0)};
  for (int root : model.scenes[scene].nodes) walker.walk(root, identity4(), 0);
  if (walker.has_missing_normals && !result.mesh.vertex_normals.empty()) {
    result.mesh.vertex_normals.clear();
    result.warnings.push_back(path + ": normals ignored: some primitives have no NORMAL attribute");
  }
  validate_and_clean(result.mesh, path, result.warnings);
  return result;
}

}  // namespace stacom::geometry
