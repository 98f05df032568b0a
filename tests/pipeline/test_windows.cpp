// tests/pipeline/test_windows.cpp — trajectories longer than one window (engine/pipeline/windows.h): the window
// plan, the sampler's held frames, and whole generations of 300 and 1000 frames with reduced random weights (the
// held frames equal the previous window's result, the first window equals a first-window-only run, 128 frames
// take the one-window path bit for bit, and the demo's trajectory extended by a smooth continuation).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "engine/features/motion_layout.h"
#include "engine/pipeline/default_scene.h"
#include "engine/pipeline/windows.h"
#include "engine/sampling/sampler.h"
#include "engine/stacom.h"
#include "tests/pipeline/reduced_weights.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;

namespace {

const Engine& engine() { return test::reduced_engine(); }

GenerateOptions quick(uint64_t seed = 1) {
  GenerateOptions o;
  o.seed = seed;
  o.steps = 4;
  return o;
}

// The default box carried along the default lift-and-carry, stretched to `frames` frames.
ObjectInput long_box(int64_t frames) {
  ObjectInput o = default_object();
  o.poses = pipeline::lift_and_carry_trajectory({}, frames);
  o.frame_valid.assign(size_t(frames), 1);
  return o;
}

nlohmann::json windows_of(const Generation& g) { return nlohmann::json::parse(g.motion.meta_json)["windows"]; }

// Largest |a − b| over frames [begin, end) of a (S, P, T, ...) array of frame size `per` in files of T_a, T_b frames.
double frames_diff(const std::vector<float>& a, int64_t Ta, const std::vector<float>& b, int64_t Tb, int64_t per,
                   int64_t begin, int64_t end, int64_t rows) {
  double worst = 0;
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t t = begin; t < end; ++t)
      for (int64_t i = 0; i < per; ++i)
        worst = std::max(worst, double(std::fabs(a[size_t((r * Ta + t) * per + i)] - b[size_t((r * Tb + t) * per + i)])));
  return worst;
}

}  // namespace

TEST_CASE("windows: the plan covers the trajectory with overlaps of at least the asked frames") {
  for (int64_t T : {129, 156, 300, 1000, 2048})
    for (int64_t overlap : {2, 32, 64, 112}) {
      const pipeline::WindowPlan p = pipeline::plan_windows(T, overlap);
      INFO("T " << T << " overlap " << overlap);
      REQUIRE(p.starts.size() >= 2);
      CHECK(p.starts.front() == 0);
      CHECK(p.starts.back() + 128 == T);
      CHECK(p.starts.size() == size_t((T - overlap + (128 - overlap) - 1) / (128 - overlap)));
      CHECK(p.held >= 1);
      CHECK(p.held <= overlap);
      for (size_t i = 1; i < p.starts.size(); ++i) {
        CHECK(p.starts[i] > p.starts[i - 1]);
        CHECK(p.starts[i - 1] + 128 - p.starts[i] >= overlap);
      }
    }
  CHECK_THROWS(pipeline::plan_windows(128, 32));
  CHECK_THROWS(pipeline::plan_windows(300, 128));
}

TEST_CASE("windows: the cross-fade weights rise strictly inside (0, 1)") {
  const std::vector<float> a = pipeline::blend_weights(48);
  REQUIRE(a.size() == 48);
  CHECK(a.front() > 0.f);
  CHECK(a.back() < 1.f);
  for (size_t i = 1; i < a.size(); ++i) CHECK(a[i] > a[i - 1]);
  CHECK(std::fabs(a[23] + a[24] - 1.f) < 1e-6f);  // symmetric about the middle
}

TEST_CASE("sampler: held frames follow the flow's path to their target and end exactly on it") {
  const int64_t S = 2, T = 6, row = 2 * features::kFeatureDim;
  const Tensor x0 = sampling::make_noise(3, S, T);
  sampling::HeldFrames held;
  held.target = sampling::make_noise(4, S, T);
  held.weight = {1.f, 1.f, 0.5f, 0.f, 0.f, 0.f};
  Tensor x = sampling::make_noise(5, S, T);
  const Tensor before = x.clone();
  sampling::apply_held_frames(held, x0, 0.25f, false, x);
  for (int64_t s = 0; s < S; ++s)
    for (int64_t i = 0; i < row; ++i) {
      const int64_t a = (s * T + 0) * row + i, b = (s * T + 2) * row + i, c = (s * T + 4) * row + i;
      CHECK(x.data()[a] == doctest::Approx(0.75f * x0.data()[a] + 0.25f * held.target.data()[a]).epsilon(1e-6));
      const float path = 0.75f * x0.data()[b] + 0.25f * held.target.data()[b];
      CHECK(x.data()[b] == doctest::Approx(0.5f * path + 0.5f * before.data()[b]).epsilon(1e-5));
      CHECK(x.data()[c] == before.data()[c]);  // free
    }
  sampling::apply_held_frames(held, x0, 1.f, true, x);
  for (int64_t i = 0; i < row; ++i) CHECK(x.data()[T * row + i] == held.target.data()[T * row + i]);  // s 1, frame 0
  // Noise with a stream offset: window 0 is today's noise; another window draws other numbers.
  const Tensor plain = sampling::make_noise(9, 1, 4), zero = sampling::make_noise(9, 1, 4, 0),
               other = sampling::make_noise(9, 1, 4, uint64_t(1) << 32);
  CHECK(std::memcmp(plain.data(), zero.data(), sizeof(float) * size_t(plain.numel())) == 0);
  CHECK(std::memcmp(plain.data(), other.data(), sizeof(float) * size_t(plain.numel())) != 0);
}

TEST_CASE("windows: a 300-frame trajectory is generated whole; its first window is the first-window run's") {
  const ObjectInput object = long_box(300);
  const Generation g = engine().generate(object, quick());
  REQUIRE(g.motion.frames == 300);
  CHECK(g.real_frames == 300);
  for (int64_t t = 0; t < 300; ++t) CHECK(g.motion.valid[size_t(t)] == 1);
  const nlohmann::json w = windows_of(g);
  REQUIRE(w.is_object());
  const std::vector<int64_t> starts = w["starts"].get<std::vector<int64_t>>();
  CHECK(starts == pipeline::plan_windows(300, 32).starts);
  CHECK(w["overlap"] == 32);
  CHECK(w["length"] == 128);
  bool any_log = false;
  for (const std::string& line : g.log) any_log |= line.find("overlapping windows") != std::string::npos;
  CHECK(any_log);

  GenerateOptions first = quick();
  first.first_window_only = true;
  const Generation one = engine().generate(object, first);
  REQUIRE(one.motion.frames == 128);
  // Frames before the second window's cross-fade: the first window's own result, and the second window's held
  // frames, which it was held to (equal within rounding: normalised, moved and back).
  const int64_t held_end = starts[1] + int64_t(w["held"]);
  CHECK(frames_diff(g.motion.transl, 300, one.motion.transl, 128, 3, 0, starts[1], 2) == 0.0);
  CHECK(frames_diff(g.motion.body_pose, 300, one.motion.body_pose, 128, 63, 0, starts[1], 2) == 0.0);
  CHECK(frames_diff(g.motion.transl, 300, one.motion.transl, 128, 3, starts[1], held_end, 2) < 1e-5);
  CHECK(frames_diff(g.motion.body_pose, 300, one.motion.body_pose, 128, 63, starts[1], held_end, 2) < 1e-4);
  // ... and the frames after it are the second window's own (not a copy of the first).
  CHECK(frames_diff(g.motion.transl, 300, one.motion.transl, 128, 3, 120, 128, 2) > 1e-3);
  // Contacts and object poses cover every frame.
  for (int64_t t = 0; t < 300; ++t) CHECK(g.motion.object_poses[size_t(t * 16 + 15)] == 1.f);
}

TEST_CASE("windows: exactly 128 frames take the one-window path, bit for bit") {
  const ObjectInput object = long_box(128);
  GenerateOptions first = quick(5);
  first.first_window_only = true;
  const Generation a = engine().generate(object, quick(5)), b = engine().generate(object, first);
  CHECK(a.motion.frames == 128);
  CHECK(std::memcmp(a.motion.joints.data(), b.motion.joints.data(), a.motion.joints.size() * sizeof(float)) == 0);
  CHECK(a.motion.meta_json == b.motion.meta_json);
  CHECK_FALSE(nlohmann::json::parse(a.motion.meta_json).contains("windows"));
}

TEST_CASE("windows: 1000 frames with a batch of 2; its sample 0 equals the same seed alone") {
  const ObjectInput object = long_box(1000);
  GenerateOptions two = quick(3);
  two.samples = 2;
  const Generation g = engine().generate(object, two);
  REQUIRE(g.motion.frames == 1000);
  CHECK(windows_of(g)["starts"].size() == pipeline::plan_windows(1000, 32).starts.size());
  for (float v : g.motion.joints) REQUIRE(std::isfinite(v));
  const Generation alone = engine().generate(object, quick(3));
  CHECK(frames_diff(g.motion.transl, 1000, alone.motion.transl, 1000, 3, 0, 1000, 2) == 0.0);  // sample 0
}

TEST_CASE("windows: the demo's trajectory extended by a smooth continuation, 1000 frames") {
  const auto mesh = test::shared_data("stacom_test01/box001.obj");
  const auto traj = test::shared_data("stacom_test01/trajectory.npy");
  if (!mesh || !traj) return;
  ObjectFiles files;
  files.mesh = *mesh;
  files.trajectory = *traj;
  ObjectInput object = load_object(files);
  const int64_t T0 = object.poses.dim(0), T = 1000;
  // Continue from the last frame at its last velocity, turning 0.2° a frame about +Y (position and orientation).
  Tensor poses({T, 4, 4});
  std::copy_n(object.poses.data(), T0 * 16, poses.data());
  float v[3];
  for (int c = 0; c < 3; ++c) v[c] = (object.poses.at(T0 - 1, c, 3) - object.poses.at(T0 - 11, c, 3)) / 10.f;
  v[1] = 0.f;
  for (int64_t t = T0; t < T; ++t) {
    const double a = 0.2 * 3.14159265358979 / 180.0 * double(t - T0 + 1);
    const float c = float(std::cos(a)), s = float(std::sin(a));
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) {  // R_t = yaw(a) · R_{T0−1}
        const float y0 = r == 0 ? c : (r == 2 ? -s : 0.f), y2 = r == 0 ? s : (r == 2 ? c : 0.f);
        const float y1 = r == 1 ? 1.f : 0.f;
        poses.at(t, r, k) = y0 * object.poses.at(T0 - 1, 0, k) + y1 * object.poses.at(T0 - 1, 1, k) +
                            y2 * object.poses.at(T0 - 1, 2, k);
      }
    const float vx = c * v[0] + s * v[2], vz = -s * v[0] + c * v[2];
    poses.at(t, 0, 3) = poses.at(t - 1, 0, 3) + vx;
    poses.at(t, 1, 3) = object.poses.at(T0 - 1, 1, 3);
    poses.at(t, 2, 3) = poses.at(t - 1, 2, 3) + vz;
    poses.at(t, 3, 3) = 1.f;
  }
  object.poses = poses;
  object.given_poses = Tensor();
  object.frame_valid.assign(size_t(T), 1);
  const Generation g = engine().generate(object, quick());
  REQUIRE(g.motion.frames == T);
  for (float x : g.motion.transl) REQUIRE(std::isfinite(x));
  // The people stay with the object: the mean root-to-object distance of the last 100 frames is under 3 m.
  double sum = 0;
  for (int64_t t = T - 100; t < T; ++t)
    for (int p = 0; p < 2; ++p) {
      const float* r = &g.motion.transl[size_t((p * T + t) * 3)];
      sum += std::hypot(r[0] - poses.at(t, 0, 3), r[2] - poses.at(t, 2, 3));
    }
  CHECK(sum / 200.0 < 3.0);
}

TEST_CASE("windows: --inject and --dump need one window; the overlap is checked") {
  const ObjectInput object = long_box(300);
  GenerateOptions dump = quick();
  dump.dump = test::temp_dir("windows_dump") + "/d.npz";
  CHECK_THROWS_AS(engine().generate(object, dump), InputError);
  GenerateOptions bad = quick();
  bad.window_overlap = 1;
  CHECK_THROWS_AS(engine().generate(object, bad), InputError);
  bad.window_overlap = 113;
  CHECK_THROWS_AS(engine().generate(object, bad), InputError);
}
