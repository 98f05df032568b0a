// tests/cli_inspect/test_cli_inspect_data.cpp — `stacom inspect FILE` on the data files around a generation:
// the real meshes, trajectory, gt_contact.npz and affordance of ../shared/data (skipped when absent), a glTF,
// a motion.npz and trajectories made here; and bad inputs of each kind → one line on stderr, exit 3.
// The figures a listing must show are computed here from the files, not copied from the tool's output.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "engine/geometry/trajectory.h"
#include "engine/metrics/evaluate.h"
#include "engine/output/motion_npz.h"
#include "tests/cli_support.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using test::run_stacom;

namespace {

bool contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return true;
  MESSAGE("missing: '" << part << "' in:\n" << text);
  return false;
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Exit 3 with exactly one line on stderr that contains `part`.
void check_rejected(const std::string& file, const std::string& part, const std::string& dir) {
  CAPTURE(file);
  const test::CliRun r = run_stacom("inspect " + file, dir);
  CHECK(r.exit_code == 3);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(contains(r.err, part));
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string base64(const std::vector<uint8_t>& b) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < b.size(); i += 3) {
    const size_t n = std::min<size_t>(3, b.size() - i);  // bytes in this group
    uint32_t v = uint32_t(b[i]) << 16;
    if (n > 1) v |= uint32_t(b[i + 1]) << 8;
    if (n > 2) v |= uint32_t(b[i + 2]);
    for (size_t k = 0; k < 4; ++k) out += k <= n ? table[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

// A closed tetrahedron as a .gltf with its buffer in a data URI: positions (4, 3) float32, indices (12,) uint16.
void write_tetrahedron_gltf(const std::string& path) {
  const float positions[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const uint16_t indices[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};  // outward, counter-clockwise
  std::vector<uint8_t> bytes(sizeof positions + sizeof indices);
  std::copy_n(reinterpret_cast<const uint8_t*>(positions), sizeof positions, bytes.data());
  std::copy_n(reinterpret_cast<const uint8_t*>(indices), sizeof indices, bytes.data() + sizeof positions);
  write_text(path, R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
 "buffers": [{"byteLength": 72, "uri": "data:application/octet-stream;base64,)" +
                       base64(bytes) + R"("}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
 "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]},
               {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"}]})");
}

// T frames moving 1 cm a frame along X, rotating about Y; the last `padding` frames all zeros.
std::vector<float> moving_poses(int64_t frames, int64_t padding) {
  std::vector<float> p(size_t(frames * 16), 0.f);
  for (int64_t t = 0; t < frames - padding; ++t) {
    const float a = 0.02f * float(t), c = std::cos(a), s = std::sin(a);
    const float m[16] = {c, 0, s, 0.01f * float(t), 0, 1, 0, 0.5f, -s, 0, c, 0, 0, 0, 0, 1};
    std::copy_n(m, 16, &p[size_t(t * 16)]);
  }
  return p;
}

}  // namespace

TEST_CASE("inspect the real meshes of ../shared/data: counts, bounds, closedness, scale hint") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_inspect_mesh");
  if (const auto box = test::shared_data("stacom_test01/box001.obj")) {
    const test::CliRun r = run_stacom("inspect " + *box, dir);
    CHECK(r.exit_code == 0);
    CHECK(contains(r.out, "3181 vertices, 5000 triangles"));  // as ../shared/data/README.md describes the file
    CHECK(contains(r.out, "closed:   no (1909 boundary edges, 9 non-manifold"));
    CHECK(contains(r.out, "plausible in metres"));
    CHECK(contains(r.out, "(convex hull)"));
  }
  if (const auto crate = test::shared_data("objects/crate.obj")) {
    const test::CliRun r = run_stacom("inspect " + *crate, dir);
    CHECK(r.exit_code == 0);
    CHECK(contains(r.out, "centimetres? use --obj-scale 0.01"));
  }
  // A glTF tetrahedron made here: closed, 4 and 4.
  write_tetrahedron_gltf(dir + "/tet.gltf");
  const test::CliRun tet = run_stacom("inspect " + dir + "/tet.gltf", dir);
  CHECK(tet.exit_code == 0);
  CHECK(contains(tet.out, "mesh (gltf), 4 vertices, 4 triangles"));
  CHECK(contains(tet.out, "closed:   yes"));
  CHECK(contains(tet.out, "volume:   " + fmt("%.4g", 1.0 / 6.0)));
  CHECK(tet.out.find("very small") == std::string::npos);
  // Bad meshes: no faces, an index out of range, an unknown extension.
  write_text(dir + "/empty.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  check_rejected(dir + "/empty.obj", "empty.obj", dir);
  write_text(dir + "/bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  check_rejected(dir + "/bad_index.obj", "bad_index.obj", dir);
  write_text(dir + "/mesh.stl", "solid x\nendsolid x\n");
  check_rejected(dir + "/mesh.stl", "unsupported kind", dir);
  check_rejected(dir + "/absent.obj", "does not exist", dir);
}

TEST_CASE("inspect trajectories: the demo's, an .npz with obj_pose and padding, and broken ones") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_inspect_traj");
  if (const auto path = test::shared_data("stacom_test01/trajectory.npy")) {
    const wf::NpyArray a = wf::read_npy(*path);
    const std::vector<double> v = a.to_float64();
    const int64_t T = a.shape[0];
    double worst = 0, length = 0;
    for (int64_t t = 0; t < T; ++t) {
      const double* m = &v[size_t(t * 16)];
      const double r[9] = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
      worst = std::max(worst, geometry::orthonormality_error(r));
      if (t) length += std::hypot(m[3] - m[3 - 16], m[7] - m[7 - 16], m[11] - m[11 - 16]);
    }
    const test::CliRun r = run_stacom("inspect " + *path, dir);
    CHECK(r.exit_code == 0);
    CHECK(contains(r.out, "object trajectory, " + std::to_string(T) + " frames (" + std::to_string(T) + " valid"));
    CHECK(contains(r.out, "orthonormality error max " + fmt("%.3g", worst)));
    CHECK(contains(r.out, "path:     length " + fmt("%.4g", length) + " m"));
    CHECK(contains(r.out, "longer than one 128-frame window"));
  }
  // 20 frames, the last 4 the release's zero padding, under the release's key.
  const std::vector<float> poses = moving_poses(20, 4);
  wf::write_npz(dir + "/traj.npz", {{"obj_pose", wf::NpyArray::from_float32(poses.data(), {20, 4, 4})}}, false);
  const test::CliRun r = run_stacom("inspect " + dir + "/traj.npz", dir);
  CHECK(r.exit_code == 0);
  CHECK(contains(r.out, "20 frames (16 valid, 4 all-zero padding)"));
  CHECK(contains(r.out, "length " + fmt("%.4g", 0.15) + " m over 15 steps"));  // 15 steps of 1 cm
  CHECK(contains(r.out, "speed:    mean " + fmt("%.4g", 0.3) + " m/s"));       // 1 cm a frame at 30 fps
  CHECK(contains(r.out, "turned " + fmt("%.4g", 15 * 0.02 * 180 / 3.14159265358979323846) + " degrees"));
  // Broken: a NaN, a sheared rotation (error 0.5 > 0.1), a wrong shape in a pose-shaped file name.
  std::vector<float> nan = poses;
  nan[5 * 16 + 3] = NAN;
  wf::write_npy(dir + "/nan.npy", wf::NpyArray::from_float32(nan.data(), {20, 4, 4}));
  check_rejected(dir + "/nan.npy", "nan.npy", dir);
  std::vector<float> shear = poses;
  shear[2 * 16 + 1] = 0.5f;
  wf::write_npz(dir + "/shear.npz", {{"obj_pose", wf::NpyArray::from_float32(shear.data(), {20, 4, 4})}}, false);
  check_rejected(dir + "/shear.npz", "shear.npz", dir);
  const std::vector<float> all_zero(size_t(3 * 16), 0.f);
  wf::write_npy(dir + "/zeros.npy", wf::NpyArray::from_float32(all_zero.data(), {3, 4, 4}));
  check_rejected(dir + "/zeros.npy", "every frame is all zeros", dir);
}

TEST_CASE("inspect gt_contact.npz and affordance .npz of the demo, and broken ones") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_inspect_contacts");
  if (const auto path = test::shared_data("stacom_test01/gt_contact.npz")) {
    const metrics::ContactLabels c = metrics::read_gt_contact_npz(*path);
    const test::CliRun r = run_stacom("inspect " + *path, dir);
    CHECK(r.exit_code == 0);
    CHECK(contains(r.out,
                   "ground-truth contacts (the release's gt_contact.npz), " + std::to_string(c.frames) + " frames"));
    for (int e = 0; e < 4; ++e) {
      int64_t n = 0;
      for (int64_t t = 0; t < c.frames; ++t) n += c.valid[size_t(t * 4 + e)];
      char line[64];
      std::snprintf(line, sizeof line, "person %d %-5s %4lld contact frames", e / 2, e % 2 ? "right" : "left",
                    static_cast<long long>(n));
      CHECK(contains(r.out, line));
    }
    CHECK(contains(r.out, "points float32  (" + std::to_string(c.frames) + ", 2, 2, 3)"));  // the listing follows
  }
  if (const auto path = test::shared_data("stacom_test01/affordance.npz")) {
    const test::CliRun r = run_stacom("inspect " + *path, dir);
    CHECK(r.exit_code == 0);
    CHECK(contains(r.out, "affordance scores (sampled_scores), 1024 surface samples"));
  }
  // Broken: validity 0.5, points of the wrong shape, NaN scores, 2-D scores.
  const std::vector<float> points(size_t(5 * 12), 0.1f), half(size_t(5 * 4), 0.5f), ones(size_t(5 * 4), 1.f);
  wf::write_npz(dir + "/soft.npz",
                {{"points", wf::NpyArray::from_float32(points.data(), {5, 2, 2, 3})},
                 {"valid", wf::NpyArray::from_float32(half.data(), {5, 2, 2})}},
                false);
  check_rejected(dir + "/soft.npz", "soft.npz: valid: element 0 is 0.5", dir);
  wf::write_npz(dir + "/shape.npz",
                {{"points", wf::NpyArray::from_float32(points.data(), {5, 4, 3})},
                 {"valid", wf::NpyArray::from_float32(ones.data(), {5, 2, 2})}},
                false);
  check_rejected(dir + "/shape.npz", "shape.npz: points: expected (T, 2, 2, 3)", dir);
  const std::vector<float> scores = {0.1f, NAN, 0.3f, 0.2f};
  wf::write_npz(dir + "/aff_nan.npz", {{"sampled_scores", wf::NpyArray::from_float32(scores.data(), {4})}}, false);
  check_rejected(dir + "/aff_nan.npz", "aff_nan.npz: sampled_scores: element 1", dir);
  const std::vector<float> fine = {0.1f, 0.2f, 0.3f, 0.2f};
  wf::write_npz(dir + "/aff_2d.npz", {{"sampled_scores", wf::NpyArray::from_float32(fine.data(), {2, 2})}}, false);
  check_rejected(dir + "/aff_2d.npz", "expected (N,)", dir);
}

TEST_CASE("inspect motion.npz: the section 5b layout, planned contacts, and broken files") {
  if (!test::have_stacom_binary()) return;
  const std::string dir = test::temp_dir("cli_inspect_motion");
  output::MotionFile m = output::MotionFile::zeros(2, 6);
  for (int64_t t = 0; t < 6; ++t)
    for (int k = 0; k < 16; ++k) m.object_poses[size_t(t * 16 + k)] = k % 5 == 0 ? 1.f : 0.f;
  m.valid[5] = 0;
  for (int k = 0; k < 16; ++k) m.object_poses[size_t(5 * 16 + k)] = 0.f;                          // padding
  for (int64_t t = 1; t <= 3; ++t) m.contact_valid[size_t(((1 * 6 + t) * 2 + 1) * 2 + 0)] = 1.f;  // s 1, person 1, left
  output::write_motion_npz(dir + "/motion.npz", m);
  const test::CliRun r = run_stacom("inspect " + dir + "/motion.npz", dir);
  CHECK(r.exit_code == 0);
  CHECK(contains(r.out, "2 samples x 2 persons x 6 frames (5 valid)"));
  CHECK(contains(r.out, "sample 1 planned frames [left, right]:  person 0: 0, 0  person 1: 3, 0"));
  CHECK(contains(r.out, "joints         float32  (2, 2, 6, 55, 3)"));

  // A valid frame whose object pose is all zeros; joints of the wrong shape.
  output::MotionFile hole = m;
  hole.valid[5] = 1;
  output::write_motion_npz(dir + "/hole.npz", hole);
  check_rejected(dir + "/hole.npz", "hole.npz: object_poses: frame 5 is all zeros but marked valid", dir);
  std::vector<float> bad_joints(size_t(2 * 2 * 6 * 54 * 3), 0.f);
  wf::NpzReader good(dir + "/motion.npz");
  std::map<std::string, wf::NpyArray> arrays;
  for (const std::string& k : good.keys()) arrays[k] = good.read(k);
  arrays["joints"] = wf::NpyArray::from_float32(bad_joints.data(), {2, 2, 6, 54, 3});
  wf::write_npz(dir + "/bad_joints.npz", arrays, false);
  check_rejected(dir + "/bad_joints.npz", "bad_joints.npz: joints: expected (2, 2, 6, 55, 3)", dir);
}
