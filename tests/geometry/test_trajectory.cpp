// tests/geometry/test_trajectory.cpp — trajectory loading (.npy/.npz, shapes, dtypes, keys), the
// orthonormality thresholds of docs/ARCHITECTURE.md §3, padding frames, and one test per error.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "engine/geometry/trajectory.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::geometry;

namespace {

// frames·16 row-major values: rotation by `angle`·t about z plus a translation, last row (0, 0, 0, 1).
std::vector<double> rigid_frames(int64_t frames, double angle = 0.1) {
  std::vector<double> v(frames * 16, 0.0);
  for (int64_t t = 0; t < frames; ++t) {
    double* m = v.data() + t * 16;
    const double c = std::cos(angle * t), s = std::sin(angle * t);
    m[0] = c, m[1] = -s, m[4] = s, m[5] = c, m[10] = 1;
    m[3] = 0.1 * t, m[7] = 1.0, m[11] = -0.5;
    m[15] = 1;
  }
  return v;
}

wf::NpyArray as_f64(const std::vector<double>& v, std::vector<int64_t> shape) {
  wf::NpyArray a;
  a.dtype = wf::DType::f64;
  a.shape = std::move(shape);
  a.bytes.resize(v.size() * 8);
  std::memcpy(a.bytes.data(), v.data(), a.bytes.size());
  return a;
}

wf::NpyArray as_f32(const std::vector<double>& v, std::vector<int64_t> shape) {
  std::vector<float> f(v.begin(), v.end());
  return wf::NpyArray::from_float32(f.data(), std::move(shape));
}

template <class F>
std::string error_of(F&& fn) {
  try {
    fn();
  } catch (const wf::FormatError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("trajectory: the demo trajectory.npy loads with the re-orthonormalisation warning") {
  const auto path = test::shared_data("stacom_test01/trajectory.npy");
  if (!path) return;
  const Trajectory t = load_trajectory(*path);
  CHECK(t.frames() == 156);
  REQUIRE(t.warnings.size() == 1);
  CHECK(contains(t.warnings[0], "re-orthonormalised"));
  CHECK(std::count(t.valid.begin(), t.valid.end(), 1) == 156);
  const wf::NpyArray raw = wf::read_npy(*path);
  const std::vector<float> original = raw.to_float32();
  double worst_after = 0, worst_change = 0;
  for (int64_t f = 0; f < 156; ++f) {
    double r[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        r[i * 3 + j] = t.poses.at(f, i, j);
        worst_change = std::max(worst_change, std::fabs(r[i * 3 + j] - original[f * 16 + i * 4 + j]));
      }
    worst_after = std::max(worst_after, orthonormality_error(r));
    for (int i = 0; i < 3; ++i) CHECK(t.poses.at(f, i, 3) == original[f * 16 + i * 4 + 3]);  // translation kept
    CHECK(t.poses.at(f, 3, 3) == 1.f);
  }
  // the networks' copy is the file's, bit for bit (frames 49, 50 included)
  bool given_is_file = true;
  for (int64_t i = 0; i < 156 * 16; ++i) given_is_file &= t.given_poses.data()[i] == original[size_t(i)];
  CHECK(given_is_file);
  CHECK(worst_after < 1e-6);   // orthonormal up to float32 rounding
  CHECK(worst_change < 0.02);  // the nearest rotation is a small correction (input error 0.017)
}

TEST_CASE("trajectory: formats, keys, thresholds") {
  const std::string dir = test::temp_dir("trajectory");
  const std::vector<double> exact = rigid_frames(10);
  // (T, 4, 4) float64, exact rotations: no warning, values kept.
  wf::write_npy(dir + "/exact.npy", as_f64(exact, {10, 4, 4}));
  Trajectory t = load_trajectory(dir + "/exact.npy");
  CHECK(t.frames() == 10);
  CHECK(t.warnings.empty());
  CHECK(t.poses.at(3, 0, 1) == float(exact[3 * 16 + 1]));
  // (T, 16) float32 is reshaped.
  wf::write_npy(dir + "/flat.npy", as_f32(exact, {10, 16}));
  CHECK(load_trajectory(dir + "/flat.npy").poses.at(9, 0, 3) == float(0.9));
  // .npz: obj_pose preferred over the first key; else the first key; or a named key.
  const std::vector<double> other = rigid_frames(4, 0.3);
  wf::write_npz(dir + "/pose.npz", {{"a_first", as_f32(other, {4, 4, 4})}, {"obj_pose", as_f32(exact, {10, 4, 4})}});
  CHECK(load_trajectory(dir + "/pose.npz").frames() == 10);
  CHECK(load_trajectory(dir + "/pose.npz", "a_first").frames() == 4);
  wf::write_npz(dir + "/first.npz", {{"poses", as_f32(other, {4, 16})}, {"z", as_f32(exact, {10, 16})}});
  CHECK(load_trajectory(dir + "/first.npz").frames() == 4);
  CHECK(contains(error_of([&] { load_trajectory(dir + "/pose.npz", "missing"); }), "missing"));

  // Orthonormality: 5e-5 is below the warning threshold (kept as is), 1e-3 is repaired with a
  // warning, 0.2 is rejected.
  std::vector<double> small = exact, medium = exact, large = exact;
  small[2 * 16 + 0] += 5e-5;
  medium[2 * 16 + 0] += 1e-3;
  medium[7 * 16 + 5] -= 2e-3;
  large[4 * 16 + 1] += 0.2;
  Trajectory s = validate_trajectory(small.data(), 10, "small");
  CHECK(s.warnings.empty());
  CHECK(s.poses.at(2, 0, 0) == float(small[32]));
  Trajectory m = validate_trajectory(medium.data(), 10, "medium");
  REQUIRE(m.warnings.size() == 1);
  CHECK(contains(m.warnings[0], "medium: re-orthonormalised the rotation of 2 of 10 frames (first: frame 2"));
  double r[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i * 3 + j] = m.poses.at(2, i, j);
  CHECK(orthonormality_error(r) < 1e-6);
  CHECK(contains(error_of([&] { validate_trajectory(large.data(), 10, "large"); }),
                 "large: frame 4: rotation is not orthonormal: max |RᵀR − I| = "));
  CHECK(contains(error_of([&] { validate_trajectory(large.data(), 10, "large"); }), "exceeds 0.1"));
}

TEST_CASE("trajectory: all-zero padding frames are invalid and kept; padding and windows") {
  std::vector<double> frames = rigid_frames(6);
  std::fill(frames.begin() + 4 * 16, frames.end(), 0.0);  // frames 4 and 5: the release's padding
  const Trajectory t = validate_trajectory(frames.data(), 6, "padded");
  CHECK(t.valid == std::vector<uint8_t>{1, 1, 1, 1, 0, 0});
  CHECK(t.poses.at(5, 3, 3) == 0.f);
  CHECK(t.warnings.empty());

  const Trajectory p = pad_trajectory(t, 128);
  CHECK(p.frames() == 128);
  CHECK(std::count(p.valid.begin(), p.valid.end(), 1) == 4);
  CHECK(p.poses.at(3, 0, 3) == t.poses.at(3, 0, 3));
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) CHECK(p.poses.at(100, i, j) == 0.f);

  const std::vector<double> long_frames = rigid_frames(200);
  const Trajectory longer = validate_trajectory(long_frames.data(), 200, "long");
  CHECK_THROWS_AS(pad_trajectory(longer, 128), std::invalid_argument);
  const Trajectory w = trajectory_window(longer, 150, 128);
  CHECK(std::count(w.valid.begin(), w.valid.end(), 1) == 50);
  CHECK(w.poses.at(0, 0, 3) == longer.poses.at(150, 0, 3));
  CHECK(w.poses.at(60, 3, 3) == 0.f);
  CHECK_THROWS_AS(trajectory_window(longer, 200, 128), std::invalid_argument);
}

TEST_CASE("trajectory: every error names the source and the field") {
  const std::vector<double> good = rigid_frames(3);
  auto err = [](std::vector<double> v, int64_t frames = 3) {
    return error_of([&] { validate_trajectory(v.data(), frames, "traj"); });
  };
  std::vector<double> v = good;
  v[16 + 6] = NAN;
  CHECK(contains(err(v), "traj: frame 1: non-finite value at [1][2]"));
  v = good;
  v[2 * 16 + 3] = INFINITY;
  CHECK(contains(err(v), "traj: frame 2: non-finite value at [0][3]"));
  v = good;
  v[16 + 12] = 0.5;
  CHECK(contains(err(v), "traj: frame 1: last row must be (0, 0, 0, 1), got (0.5, 0, 0, 1)"));
  v = good;
  v[0] = -v[0], v[1] = -v[1];  // first row negated: det −1
  CHECK(contains(err(v), "traj: frame 0: rotation block has determinant -1"));
  CHECK(contains(err(std::vector<double>(48, 0.0)), "traj: frames: every frame is all zeros"));
  CHECK(contains(err({}, 0), "traj: shape: the trajectory has no frames"));

  const std::string dir = test::temp_dir("trajectory_errors");
  wf::write_npy(dir + "/shape.npy", as_f32(std::vector<double>(36, 0.0), {3, 3, 4}));
  CHECK(contains(error_of([&] { load_trajectory(dir + "/shape.npy"); }),
                 "shape.npy: shape: expected (T, 4, 4) or (T, 16), got (3, 3, 4)"));
  const int64_t ints[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  wf::write_npy(dir + "/int.npy", wf::NpyArray::from_int64(ints, {1, 4, 4}));
  CHECK(contains(error_of([&] { load_trajectory(dir + "/int.npy"); }),
                 "int.npy: dtype: expected float32 or float64, got int64"));
  CHECK(contains(error_of([&] { load_trajectory(dir + "/poses.txt"); }), "expected .npy or .npz"));
  CHECK(!error_of([&] { load_trajectory(dir + "/absent.npy"); }).empty());
  wf::write_npz(dir + "/empty.npz", {});
  CHECK(contains(error_of([&] { load_trajectory(dir + "/empty.npz"); }), "keys: the archive is empty"));
}

TEST_CASE("trajectory: the matrices as given are kept beside the repaired ones (the networks read those)") {
  std::vector<double> frames = rigid_frames(5);
  frames[2 * 16 + 0] += 0.01;  // frame 2: R[0][0] off by 0.01 (error about 0.02: repaired, with the warning)
  frames[3 * 16 + 3] = 0.123456789012345;  // a translation with more digits than a float holds
  const Trajectory t = validate_trajectory(frames.data(), 5, "given");
  REQUIRE(t.warnings.size() == 1);
  CHECK(contains(t.warnings[0], "the networks read the matrices as given"));
  REQUIRE(t.given_poses.shape() == t.poses.shape());
  for (int64_t i = 0; i < 5 * 16; ++i) CHECK(t.given_poses.data()[i] == float(frames[size_t(i)]));
  CHECK(t.poses.at(2, 0, 0) != t.given_poses.at(2, 0, 0));  // repaired
  CHECK(t.poses.at(1, 0, 0) == t.given_poses.at(1, 0, 0));  // untouched frames agree bit for bit
  CHECK(t.poses.at(3, 0, 3) == t.given_poses.at(3, 0, 3));

  const Trajectory w = pad_trajectory(t, 8);  // windows carry both, the padding all zeros in both
  CHECK(w.given_poses.at(2, 0, 0) == t.given_poses.at(2, 0, 0));
  CHECK(w.poses.at(2, 0, 0) == t.poses.at(2, 0, 0));
  for (int k = 0; k < 16; ++k) CHECK(w.given_poses.data()[6 * 16 + k] == 0.f);
}
