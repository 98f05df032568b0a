// tools/cli/inspect_data.cpp — see inspect_data.h. Every summary goes through the engine's own loaders
// (geometry/mesh.h, geometry/trajectory.h, output/motion_npz.h, metrics/evaluate.h), so what `inspect`
// accepts is exactly what `generate` and `eval` accept.
#include "tools/cli/inspect_data.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/geometry/mass_properties.h"
#include "engine/geometry/mesh.h"
#include "engine/geometry/trajectory.h"
#include "engine/metrics/evaluate.h"
#include "engine/output/motion_npz.h"
#include "weights_format/npy.h"

namespace stacom::cli {

namespace fs = std::filesystem;

namespace {

constexpr double kFps = 30.0;
constexpr uintmax_t kMaxTrajectoryBytes = uintmax_t(64) << 20;  // a bigger .npy is not a trajectory: skip reading it

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

bool is_pose_shape(const std::vector<int64_t>& s) { return s.size() == 3 && s[0] >= 1 && s[1] == 4 && s[2] == 4; }

std::string vec3_str(const geometry::Vec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.4g, %.4g, %.4g)", v.x, v.y, v.z);
  return buf;
}

// What the largest extent suggests about the file's units (the loaders take metres; --obj-scale converts).
std::string scale_hint(double largest) {
  char buf[160];
  if (largest > 2000)
    std::snprintf(buf, sizeof buf, "largest extent %.4g: millimetres? use --obj-scale 0.001 (%.3g m)", largest,
                  largest * 1e-3);
  else if (largest > 20)
    std::snprintf(buf, sizeof buf, "largest extent %.4g: centimetres? use --obj-scale 0.01 (%.3g m)", largest,
                  largest * 1e-2);
  else if (largest < 0.05)
    std::snprintf(buf, sizeof buf, "largest extent %.3g m: very small for a carried object; check the units", largest);
  else
    std::snprintf(buf, sizeof buf, "largest extent %.3g m: plausible in metres", largest);
  return buf;
}

// The frames' translations (x, y, z) of a (T, 4, 4) row-major array.
geometry::Vec3 translation(const float* pose) { return {pose[3], pose[7], pose[11]}; }

// Angle of the relative rotation Rₐᵀ·R_b in degrees (clamped: captured rotations are not exactly orthonormal).
double relative_angle_degrees(const float* a, const float* b) {
  double trace = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) trace += double(a[r * 4 + c]) * double(b[r * 4 + c]);  // tr(AᵀB) = Σ A_rc B_rc
  return std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
bool is_mesh_file(const std::string& path) {
  const std::string ext = lower_extension(path);
  return ext == ".obj" || ext == ".gltf" || ext == ".glb";
}

bool is_motion_npz(const std::string& path) {
  return lower_extension(path) == ".npz" && wf::NpzReader(path).has("global_orient");
}

bool is_gt_contact_npz(const std::string& path) {
  return lower_extension(path) == ".npz" && metrics::looks_like_gt_contact_npz(path);
}

bool is_affordance_npz(const std::string& path) {
  return lower_extension(path) == ".npz" && wf::NpzReader(path).has("sampled_scores");
}

bool is_trajectory_file(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".npz") {
    const wf::NpzReader npz(path);
    if (npz.has("obj_pose")) return true;
    const std::vector<std::string> keys = npz.keys();
    return keys.size() == 1 && is_pose_shape(npz.read(keys[0]).shape);
  }
  std::error_code ec;
  if (ext != ".npy" || fs::file_size(path, ec) > kMaxTrajectoryBytes || ec) return false;
  return is_pose_shape(wf::read_npy(path).shape);
}

// ---------------------------------------------------------------------------------------------
void inspect_mesh(const std::string& path) {
  const geometry::LoadedMesh loaded = geometry::load_mesh(path);  // throws on an empty or broken mesh
  const geometry::TriMesh& m = loaded.mesh;
  std::vector<std::string> warnings = loaded.warnings;
  const geometry::Aabb box = geometry::bounding_box(m.vertices);
  const geometry::Vec3 e = box.extent();
  const geometry::EdgeReport edges = geometry::edge_report(m);
  std::printf("%s: mesh (%s), %zu vertices, %zu triangles\n", path.c_str(), lower_extension(path).substr(1).c_str(),
              m.vertices.size(), m.faces.size());
  std::printf("bounds:   min %s  max %s\n", vec3_str(box.lo).c_str(), vec3_str(box.hi).c_str());
  std::printf("extent:   %.4g x %.4g x %.4g (file units; metres expected)\n", e.x, e.y, e.z);
  std::printf("scale:    %s\n", scale_hint(std::max({e.x, e.y, e.z})).c_str());
  std::printf("surface:  area %.4g\n", geometry::surface_area(m));
  if (edges.watertight())
    std::printf("closed:   yes (watertight: every edge has two consistently oriented faces)\n");
  else
    std::printf(
        "closed:   no (%lld boundary edges, %lld non-manifold, %lld inconsistently oriented): signed distance "
        "uses winding numbers, mass the convex hull\n",
        static_cast<long long>(edges.boundary_edges), static_cast<long long>(edges.non_manifold_edges),
        static_cast<long long>(edges.inconsistently_oriented_edges));
  try {
    const geometry::MassProperties mp = geometry::object_mass_properties(m, 1.0, warnings, path);
    std::printf("volume:   %.4g%s; centre of mass %s\n", mp.volume, mp.from_convex_hull ? " (convex hull)" : "",
                vec3_str(mp.centre_of_mass).c_str());
  } catch (const std::exception& ex) {
    std::printf("volume:   none (%s)\n", ex.what());  // a flat mesh: still usable for distances
  }
  std::printf("normals:  %s\n",
              m.vertex_normals.empty() ? "none in the file (face normals are used)" : "per vertex, from the file");
  for (const std::string& w : warnings) std::printf("warning:  %s\n", w.c_str());
  std::printf("valid: a triangle mesh the engine can load\n");
}

// ---------------------------------------------------------------------------------------------
void inspect_trajectory(const std::string& path) {
  // Loaded once without repair (warn_above = reject_above) to measure the file's own orthonormality errors;
  // the checks that reject (non-finite, error above 0.1, det ≤ 0, bad last row) are the loader's.
  geometry::TrajectoryLimits measure;
  measure.warn_above = measure.reject_above;
  const geometry::Trajectory tr = geometry::load_trajectory(path, "", measure);
  const int64_t T = tr.frames();
  const int64_t valid = std::count(tr.valid.begin(), tr.valid.end(), uint8_t(1));
  std::printf("%s: object trajectory, %lld frames (%lld valid, %lld all-zero padding), %.2f s at 30 fps\n",
              path.c_str(), static_cast<long long>(T), static_cast<long long>(valid), static_cast<long long>(T - valid),
              double(T) / kFps);
  double worst = 0, sum = 0;
  int64_t worst_frame = -1, repaired = 0;
  double length = 0, top_speed = 0, turned = 0;
  int64_t top_speed_frame = -1;  // the step (t − 1 → t) of the top speed
  geometry::Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  int64_t previous = -1, steps = 0;
  const geometry::TrajectoryLimits defaults;
  for (int64_t t = 0; t < T; ++t) {
    if (!tr.valid[size_t(t)]) continue;
    const float* pose = tr.poses.data() + t * 16;
    double r[9];
    for (int i = 0; i < 9; ++i) r[i] = pose[(i / 3) * 4 + i % 3];
    const double err = geometry::orthonormality_error(r);
    sum += err;
    repaired += err > defaults.warn_above;
    if (err > worst) worst = err, worst_frame = t;
    const geometry::Vec3 p = translation(pose);
    lo = geometry::min(lo, p), hi = geometry::max(hi, p);
    if (previous >= 0 && previous == t - 1) {
      const float* before = tr.poses.data() + previous * 16;
      const double step = geometry::norm(p - translation(before));
      length += step;
      if (step * kFps > top_speed) top_speed = step * kFps, top_speed_frame = t;
      turned += relative_angle_degrees(before, pose);
      ++steps;
    }
    previous = t;
  }
  std::printf(
      "rotation: orthonormality error max %.3g (frame %lld), mean %.3g; %lld frames above %.0e are "
      "re-orthonormalised on load for the outputs, the networks read them as given (rejected above %.1g)\n",
      worst, static_cast<long long>(worst_frame), sum / double(valid), static_cast<long long>(repaired),
      defaults.warn_above, defaults.reject_above);
  std::printf("path:     length %.4g m over %lld steps; turned %.4g degrees in total\n", length,
              static_cast<long long>(steps), turned);
  if (steps)
    std::printf("speed:    mean %.4g m/s, max %.4g m/s (frames %lld-%lld)\n", length / double(steps) * kFps, top_speed,
                static_cast<long long>(top_speed_frame - 1), static_cast<long long>(top_speed_frame));
  else
    std::printf("speed:    none (no two consecutive valid frames)\n");
  std::printf("position: min %s  max %s (world, Y up)\n", vec3_str(lo).c_str(), vec3_str(hi).c_str());
  if (T > 128)
    std::printf(
        "note:     longer than one 128-frame window: the release trims it, stacom.cpp covers it with windows\n");
  for (const std::string& w : tr.warnings) std::printf("warning:  %s\n", w.c_str());
  std::printf("valid: a trajectory the engine can load\n");
}

// ---------------------------------------------------------------------------------------------
void inspect_motion(const std::string& path) {
  const output::MotionFile m = output::read_motion_npz(path);  // every key, dtype, shape, 0/1 and finiteness
  const int64_t S = m.samples, T = m.frames, P = output::kMotionPersons;
  const int64_t valid = std::count(m.valid.begin(), m.valid.end(), uint8_t(1));
  // The object poses must be rigid on the valid frames (all-zero padding is allowed only where valid = 0).
  std::vector<double> poses(m.object_poses.begin(), m.object_poses.end());
  const geometry::Trajectory traj = geometry::validate_trajectory(poses.data(), T, path + ": object_poses");
  for (int64_t t = 0; t < T; ++t)
    if (m.valid[size_t(t)] && !traj.valid[size_t(t)])
      throw wf::FormatError(path, "object_poses", "frame " + std::to_string(t) + " is all zeros but marked valid");
  std::printf(
      "%s: motion.npz (docs/ARCHITECTURE.md §5b; every key, dtype and shape checked), %lld samples x %lld persons "
      "x %lld frames (%lld valid)\n",
      path.c_str(), static_cast<long long>(S), static_cast<long long>(P), static_cast<long long>(T),
      static_cast<long long>(valid));
  std::printf("meta:     %s\n", m.meta_json.c_str());
  double root_lo = 1e300, root_hi = -1e300, joint_lo = 1e300;
  for (int64_t s = 0; s < S; ++s)
    for (int64_t p = 0; p < P; ++p)
      for (int64_t t = 0; t < T; ++t) {
        if (!m.valid[size_t(t)]) continue;
        const int64_t spt = (s * P + p) * T + t;
        root_lo = std::min(root_lo, double(m.transl[size_t(spt * 3 + 1)]));
        root_hi = std::max(root_hi, double(m.transl[size_t(spt * 3 + 1)]));
        for (int64_t j = 0; j < output::kMotionJoints; ++j)
          joint_lo = std::min(joint_lo, double(m.joints[size_t((spt * output::kMotionJoints + j) * 3 + 1)]));
      }
  if (valid > 0)
    std::printf("heights:  translation y %.4g..%.4g m, lowest joint y %.4g m (valid frames)\n", root_lo, root_hi,
                joint_lo);
  for (int64_t s = 0; s < S && s < 8; ++s) {
    std::printf("contacts: sample %lld planned frames [left, right]:", static_cast<long long>(s));
    for (int64_t p = 0; p < P; ++p) {
      int64_t n[2] = {0, 0};
      for (int64_t t = 0; t < T; ++t)
        for (int h = 0; h < 2; ++h)
          n[h] += m.valid[size_t(t)] && m.contact_valid[size_t(((s * T + t) * P + p) * 2 + h)] != 0.f;
      std::printf("  person %lld: %lld, %lld", static_cast<long long>(p), static_cast<long long>(n[0]),
                  static_cast<long long>(n[1]));
    }
    std::printf("\n");
  }
  if (S > 8) std::printf("contacts: (%lld more samples)\n", static_cast<long long>(S - 8));
  std::printf("valid: the motion.npz layout of docs/ARCHITECTURE.md §5b\n");
}

// ---------------------------------------------------------------------------------------------
void inspect_gt_contact(const std::string& path) {
  const metrics::ContactLabels c = metrics::read_gt_contact_npz(path);
  const int64_t T = c.frames;
  std::printf("%s: ground-truth contacts (the release's gt_contact.npz), %lld frames, hands [left, right]\n",
              path.c_str(), static_cast<long long>(T));
  int64_t stray = 0;
  geometry::Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (int64_t p = 0; p < 2; ++p)
    for (int h = 0; h < 2; ++h) {
      int64_t count = 0, first = -1, last = -1;
      for (int64_t t = 0; t < T; ++t) {
        const int64_t e = (t * 2 + p) * 2 + h;
        const geometry::Vec3 pt{c.points[size_t(e * 3)], c.points[size_t(e * 3 + 1)], c.points[size_t(e * 3 + 2)]};
        if (!c.valid[size_t(e)]) {
          stray += pt.x != 0 || pt.y != 0 || pt.z != 0;
          continue;
        }
        ++count;
        if (first < 0) first = t;
        last = t;
        lo = geometry::min(lo, pt), hi = geometry::max(hi, pt);
      }
      if (count)
        std::printf("  person %lld %-5s %4lld contact frames, frames %lld-%lld\n", static_cast<long long>(p),
                    h == 0 ? "left" : "right", static_cast<long long>(count), static_cast<long long>(first),
                    static_cast<long long>(last));
      else
        std::printf("  person %lld %-5s    0 contact frames\n", static_cast<long long>(p), h == 0 ? "left" : "right");
    }
  if (lo.x <= hi.x) std::printf("points:   min %s  max %s (world)\n", vec3_str(lo).c_str(), vec3_str(hi).c_str());
  if (stray)
    std::printf("warning:  %lld entries with valid = 0 hold non-zero points (ignored)\n",
                static_cast<long long>(stray));
  std::printf("valid: the gt_contact.npz layout (points (T, 2, 2, 3), valid (T, 2, 2) in {0, 1})\n");
}

// ---------------------------------------------------------------------------------------------
void inspect_affordance(const std::string& path) {
  const wf::NpzReader npz(path);
  const wf::NpyArray a = npz.read("sampled_scores");
  if (a.dtype != wf::DType::f32 && a.dtype != wf::DType::f64)
    throw wf::FormatError(path, "sampled_scores",
                          std::string("expected float32 (or float64), got ") + wf::dtype_name(a.dtype));
  if (a.shape.size() != 1 || a.shape[0] < 1)
    throw wf::FormatError(path, "sampled_scores", "expected (N,) one score per surface sample, got " + a.shape_str());
  const std::vector<double> v = a.to_float64();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo, sum = 0;
  int64_t outside = 0, high = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]))
      throw wf::FormatError(path, "sampled_scores", "element " + std::to_string(i) + " is NaN or infinite");
    lo = std::min(lo, v[i]), hi = std::max(hi, v[i]), sum += v[i];
    outside += v[i] < 0 || v[i] > 1;
    high += v[i] >= 0.5;
  }
  std::printf("%s: affordance scores (sampled_scores), %lld surface samples\n", path.c_str(),
              static_cast<long long>(a.shape[0]));
  std::printf("scores:   min %.4g  max %.4g  mean %.4g; %lld at or above 0.5\n", lo, hi, sum / double(v.size()),
              static_cast<long long>(high));
  if (outside) std::printf("warning:  %lld scores outside [0, 1]\n", static_cast<long long>(outside));
  std::printf("note:     the release pairs scores by index with a fresh surface sample (no geometry in the file)\n");
  std::printf("valid: an affordance file for --affordance\n");
}

}  // namespace stacom::cli
