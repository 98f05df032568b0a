// engine/geometry/mesh.cpp — the OBJ loader, the validation shared by every loader, per-mesh facts.
// OBJ syntax facts from Wavefront's "Object Files (.obj)" appendix (Advanced Visualizer manual):
// 1-based indices, negative indices count back from the last element defined so far. Positive indices
// are accepted before their element appears and checked against the whole file at the end.
#include "engine/geometry/mesh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "weights_format/npy.h"

namespace stacom::geometry {

using wf::FormatError;

namespace {

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path, "file", "cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw FormatError(path, "file", "read error");
  return ss.str();
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Splits a line into whitespace-separated tokens (views into the line).
void split_tokens(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (j > i) tokens.push_back(line.substr(i, j - i));
    i = j;
  }
}

bool parse_double(std::string_view s, double& out) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);  // from_chars rejects a leading '+'
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool parse_int(std::string_view s, int64_t& out) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

std::string line_field(int64_t line_number) { return "line " + std::to_string(line_number); }

// Resolves a 1-based or negative OBJ index; -1 if invalid. Negative indices count back from the
// `count` elements defined so far; positive ones may refer to elements defined later in the file
// (some exporters write faces first), so their upper bound is checked once the file is read.
int64_t resolve_obj_index(int64_t index, int64_t count) {
  if (index > 0 && index <= INT32_MAX) return index - 1;
  if (index < 0 && index >= -count) return count + index;  // not -index: INT64_MIN has no negation
  return -1;
}

}  // namespace

LoadedMesh parse_obj(const std::string& text, const std::string& name, const LoadOptions& options) {
  if (!std::isfinite(options.scale) || options.scale <= 0)
    throw FormatError(name, "scale", "must be finite and > 0, got " + std::to_string(options.scale));
  LoadedMesh result;
  TriMesh& mesh = result.mesh;
  std::vector<Vec3> file_normals;  // (N, 3) the vn statements
  int64_t texcoord_count = 0;
  // Per face corner: the vn index it names (-1 when none), to average normals per vertex.
  std::vector<std::array<int32_t, 3>> face_normal_indices;  // (F, 3)
  std::vector<int64_t> face_lines;                          // (F,) source line, for error messages
  int64_t max_texcoord_index = -1, max_texcoord_line = 0;   // the largest vt reference and its line
  int64_t polygons_fanned = 0, corners_without_normal = 0, corners_with_normal = 0;
  std::map<std::string, int64_t> skipped_statements;

  std::vector<std::string_view> tokens;
  std::vector<int64_t> corner_vertices, corner_normals;
  std::string_view all(text);
  int64_t line_number = 0;
  size_t pos = 0;
  while (pos < all.size()) {
    size_t end = all.find('\n', pos);
    if (end == std::string_view::npos) end = all.size();
    std::string_view line = all.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    split_tokens(line, tokens);
    if (tokens.empty()) continue;
    const std::string_view keyword = tokens[0];

    if (keyword == "v" || keyword == "vn") {
      // "v x y z [w]" or with vertex colours "v x y z r g b": the first three numbers are the point.
      if (tokens.size() < 4)
        throw FormatError(name, line_field(line_number), std::string(keyword) + " needs 3 coordinates");
      Vec3 p;
      for (int k = 0; k < 3; ++k) {
        double value;
        if (!parse_double(tokens[1 + k], value))
          throw FormatError(name, line_field(line_number), "bad number '" + std::string(tokens[1 + k]) + "'");
        if (!std::isfinite(value))
          throw FormatError(name, line_field(line_number),
                            "non-finite coordinate '" + std::string(tokens[1 + k]) + "'");
        p[k] = value;
      }
      if (keyword == "v") {
        mesh.vertices.push_back(p * options.scale);
      } else {
        file_normals.push_back(p);
      }
    } else if (keyword == "vt") {
      ++texcoord_count;  // counted only to validate the vt part of face corners
    } else if (keyword == "f") {
      if (tokens.size() < 4)
        throw FormatError(name, line_field(line_number),
                          "a face needs at least 3 corners, got " + std::to_string(tokens.size() - 1));
      corner_vertices.clear();
      corner_normals.clear();
      for (size_t c = 1; c < tokens.size(); ++c) {
        // v | v/vt | v/vt/vn | v//vn
        const std::string_view corner = tokens[c];
        std::string_view parts[3];
        int part_count = 0;
        size_t start = 0;
        while (true) {
          const size_t slash = corner.find('/', start);
          if (part_count == 3)
            throw FormatError(name, line_field(line_number), "bad face corner '" + std::string(corner) + "'");
          parts[part_count++] =
              corner.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
          if (slash == std::string_view::npos) break;
          start = slash + 1;
        }
        int64_t raw;
        if (!parse_int(parts[0], raw))
          throw FormatError(name, line_field(line_number), "bad vertex index in corner '" + std::string(corner) + "'");
        const int64_t vertex = resolve_obj_index(raw, int64_t(mesh.vertices.size()));
        if (vertex < 0)
          throw FormatError(name, line_field(line_number),
                            "vertex index " + std::to_string(raw) + " out of range (" +
                                std::to_string(mesh.vertices.size()) + " vertices defined so far)");
        if (part_count >= 2 && !parts[1].empty()) {
          int64_t texcoord;
          if (!parse_int(parts[1], raw) || (texcoord = resolve_obj_index(raw, texcoord_count)) < 0)
            throw FormatError(name, line_field(line_number),
                              "texture index '" + std::string(parts[1]) + "' out of range (" +
                                  std::to_string(texcoord_count) + " vt defined so far)");
          if (texcoord > max_texcoord_index) max_texcoord_index = texcoord, max_texcoord_line = line_number;
        }
        int64_t normal = -1;
        if (part_count == 3 && !parts[2].empty()) {
          if (!parse_int(parts[2], raw) || (normal = resolve_obj_index(raw, int64_t(file_normals.size()))) < 0)
            throw FormatError(name, line_field(line_number),
                              "normal index '" + std::string(parts[2]) + "' out of range (" +
                                  std::to_string(file_normals.size()) + " vn defined so far)");
        }
        corner_vertices.push_back(vertex);
        corner_normals.push_back(normal);
      }
      if (corner_vertices.size() > 3) ++polygons_fanned;
      if (mesh.vertices.size() > size_t(INT32_MAX))
        throw FormatError(name, line_field(line_number), "more than 2^31 vertices");
      // Fan triangulation from the first corner: (0, k, k+1).
      for (size_t k = 1; k + 1 < corner_vertices.size(); ++k) {
        mesh.faces.push_back(
            {int32_t(corner_vertices[0]), int32_t(corner_vertices[k]), int32_t(corner_vertices[k + 1])});
        face_normal_indices.push_back(
            {int32_t(corner_normals[0]), int32_t(corner_normals[k]), int32_t(corner_normals[k + 1])});
        face_lines.push_back(line_number);
      }
      for (int64_t n : corner_normals) (n >= 0 ? corners_with_normal : corners_without_normal)++;
    } else if (keyword == "o" || keyword == "g" || keyword == "s" || keyword == "usemtl" || keyword == "mtllib") {
      // Object/group names, smoothing groups and materials do not change the geometry.
    } else {
      skipped_statements[std::string(keyword)]++;
    }
  }

  // Positive indices against the whole file.
  const int64_t vertex_total = int64_t(mesh.vertices.size()), normal_total = int64_t(file_normals.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      if (mesh.faces[f][k] >= vertex_total)
        throw FormatError(name, line_field(face_lines[f]),
                          "vertex index " + std::to_string(mesh.faces[f][k] + 1) + " out of range (" +
                              std::to_string(vertex_total) + " vertices)");
      if (face_normal_indices[f][k] >= normal_total)
        throw FormatError(name, line_field(face_lines[f]),
                          "normal index " + std::to_string(face_normal_indices[f][k] + 1) + " out of range (" +
                              std::to_string(normal_total) + " vn)");
    }
  if (max_texcoord_index >= texcoord_count)
    throw FormatError(name, line_field(max_texcoord_line),
                      "texture index " + std::to_string(max_texcoord_index + 1) + " out of range (" +
                          std::to_string(texcoord_count) + " vt)");

  for (const auto& [keyword, count] : skipped_statements)
    result.warnings.push_back(name + ": skipped " + std::to_string(count) + " '" + keyword +
                              "' statement(s) (not triangle geometry)");
  if (polygons_fanned > 0)
    result.warnings.push_back(name + ": " + std::to_string(polygons_fanned) +
                              " polygon(s) with more than 3 corners fan-triangulated from their first corner");

  // Vertex normals: mean of the corner normals naming each vertex, when every corner has one.
  if (corners_with_normal > 0 && corners_without_normal == 0) {
    mesh.vertex_normals.assign(mesh.vertices.size(), Vec3{});
    for (size_t f = 0; f < mesh.faces.size(); ++f)
      for (int k = 0; k < 3; ++k) mesh.vertex_normals[mesh.faces[f][k]] += file_normals[face_normal_indices[f][k]];
    for (Vec3& n : mesh.vertex_normals) {
      const double length = norm(n);
      if (length > 0) n *= 1.0 / length;
    }
  } else if (corners_with_normal > 0) {
    result.warnings.push_back(name + ": normals ignored: " + std::to_string(corners_without_normal) +
                              " face corner(s) have no vn index while others do");
  }

  validate_and_clean(mesh, name, result.warnings);
  return result;
}

LoadedMesh load_obj(const std::string& path, const LoadOptions& options) {
  return parse_obj(read_text_file(path), path, options);
}

LoadedMesh load_mesh(const std::string& path, const LoadOptions& options) {
  std::string ext;
  if (const size_t dot = path.find_last_of('.'); dot != std::string::npos) ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == "obj") return load_obj(path, options);
  if (ext == "gltf" || ext == "glb") return load_gltf(path, options);
  throw FormatError(path, "extension", "expected .obj, .gltf or .glb, got '." + ext + "'");
}

void validate_and_clean(TriMesh& mesh, const std::string& source, std::vector<std::string>& warnings) {
  if (mesh.vertices.empty()) throw FormatError(source, "vertices", "the mesh has no vertices");
  if (mesh.faces.empty()) throw FormatError(source, "faces", "the mesh has no triangles");
  for (size_t v = 0; v < mesh.vertices.size(); ++v)
    if (!is_finite(mesh.vertices[v])) throw FormatError(source, "vertex " + std::to_string(v), "non-finite coordinate");
  if (!mesh.vertex_normals.empty() && mesh.vertex_normals.size() != mesh.vertices.size())
    throw FormatError(source, "vertex_normals",
                      "expected " + std::to_string(mesh.vertices.size()) + " normals, got " +
                          std::to_string(mesh.vertex_normals.size()));
  const int64_t vertex_count = int64_t(mesh.vertices.size());
  for (size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces[f][k] < 0 || mesh.faces[f][k] >= vertex_count)
        throw FormatError(source, "face " + std::to_string(f),
                          "vertex index " + std::to_string(mesh.faces[f][k]) + " out of range [0, " +
                              std::to_string(vertex_count) + ")");

  // Zero area: |(b − a) × (c − a)| at or below a relative floor of the mesh size, so that faces whose
  // area is pure rounding noise go too (their normals would be meaningless).
  const Aabb box = bounding_box(mesh.vertices);
  const double diagonal = norm(box.extent());
  const double area_floor = 1e-14 * diagonal * diagonal;
  int64_t repeated = 0, zero_area = 0;
  size_t kept = 0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++repeated;
      continue;
    }
    const Vec3 twice_area = cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    if (norm(twice_area) <= area_floor) {
      ++zero_area;
      continue;
    }
    mesh.faces[kept++] = t;
  }
  mesh.faces.resize(kept);
  if (repeated + zero_area > 0)
    warnings.push_back(source + ": dropped " + std::to_string(repeated + zero_area) + " degenerate face(s) (" +
                       std::to_string(repeated) + " with a repeated vertex, " + std::to_string(zero_area) +
                       " with zero area)");
  if (mesh.faces.empty()) throw FormatError(source, "faces", "every face is degenerate (zero area)");
}

Aabb bounding_box(const std::vector<Vec3>& points) {
  Aabb box;
  if (points.empty()) return box;
  box.lo = box.hi = points[0];
  for (const Vec3& p : points) {
    box.lo = min(box.lo, p);
    box.hi = max(box.hi, p);
  }
  return box;
}

double triangle_area(const TriMesh& mesh, int64_t face) {
  const auto& t = mesh.faces[face];
  return 0.5 * norm(cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]));
}

Vec3 face_normal(const TriMesh& mesh, int64_t face) {
  const auto& t = mesh.faces[face];
  const Vec3 n = cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  const double length = norm(n);
  return length > 0 ? n * (1.0 / length) : Vec3{};
}

double surface_area(const TriMesh& mesh) {
  double total = 0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) total += triangle_area(mesh, int64_t(f));
  return total;
}

EdgeReport edge_report(const TriMesh& mesh) {
  // Key: (min, max) vertex pair; value: uses in the (min→max) and (max→min) directions.
  std::unordered_map<uint64_t, std::array<int32_t, 2>> uses;
  uses.reserve(mesh.faces.size() * 2);
  for (const auto& t : mesh.faces)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = uint32_t(t[k]), b = uint32_t(t[(k + 1) % 3]);
      const uint64_t key = (uint64_t(std::min(a, b)) << 32) | std::max(a, b);
      uses[key][a < b ? 0 : 1]++;
    }
  EdgeReport report;
  for (const auto& [key, count] : uses) {
    const int total = count[0] + count[1];
    if (total == 1)
      ++report.boundary_edges;
    else if (total > 2)
      ++report.non_manifold_edges;
    else if (count[0] != 1)
      ++report.inconsistently_oriented_edges;
  }
  return report;
}

}  // namespace stacom::geometry
