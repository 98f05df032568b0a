// tests/physics/test_stage.cpp — the stability stage on the release's demo case (box001, its trajectory, people from
// the procedural baseline for its ground-truth contacts): the frames it picks, the same bits with 1 and 2 threads,
// what it writes back, a non-finite pose kept with a warning; its smoothing against scipy's documented values; the
// options resolved over their preset.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/stability/motion_stage.h"
#include "engine/stability/stage.h"
#include "engine/stacom.h"
#include "engine/synth/baseline.h"
#include "tests/test_support.h"

using namespace stacom;

namespace {

// The demo case's baseline motion (built once), or nullopt without ../shared/data.
const std::optional<output::MotionFile>& demo_motion() {
  static const std::optional<output::MotionFile> motion = []() -> std::optional<output::MotionFile> {
    const auto dir = test::shared_data("stacom_test01");
    if (!dir) return std::nullopt;
    ObjectFiles files;
    files.mesh = *dir + "/box001.obj";
    files.trajectory = *dir + "/trajectory.npy";
    files.contacts = *dir + "/gt_contact.npz";
    const ObjectInput object = load_object(files);
    synth::BaselineInput in;
    in.mesh = object.mesh;
    in.poses = object.poses;
    in.contact_points = object.contact_points;
    in.contact_valid = object.contact_valid;
    return synth::baseline_sequence(body::default_body_model(), in, 1).motion;
  }();
  return motion;
}

geometry::TriMesh demo_mesh() {
  ObjectFiles files;
  files.mesh = *test::shared_data("stacom_test01") + "/box001.obj";
  files.trajectory = *test::shared_data("stacom_test01") + "/trajectory.npy";
  return load_object(files).mesh;
}

stability::StageOptions quick_release(int threads) {
  stability::StageOptions o = stability::stage_options_for(stability::PhysicsPreset::Release);
  o.search.generations = 2;
  o.threads = threads;
  return o;
}

bool same(const stability::StageSample& a, const stability::StageSample& b, int64_t t) {
  for (size_t p = 0; p < 2; ++p) {
    if (a[p].transl[size_t(t)] != b[p].transl[size_t(t)]) return false;
    for (size_t j = 0; j < a[p].local[size_t(t)].size(); ++j)
      if (a[p].local[size_t(t)][j].coeffs() != b[p].local[size_t(t)][j].coeffs()) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("stage: the demo case — every 3rd contact frame, 1 and 2 threads the same bits, only those frames written") {
  const auto& motion = demo_motion();
  if (!motion) return;
  const int64_t frames = stability::motion_valid_frames(*motion);
  const stability::StageObject object = stability::stage_object_from_motion(*motion, demo_mesh(), 5.0, 0);
  const stability::StageSample original = stability::stage_sample_from_motion(*motion, 0);

  std::vector<stability::StageSample> one = {original}, two = {original};
  const stability::StageReport r1 =
      stability::run_stability_stage(body::default_body_model(), one, object, frames, 7, 0, quick_release(1));
  const stability::StageReport r2 =
      stability::run_stability_stage(body::default_body_model(), two, object, frames, 7, 0, quick_release(2));
  MESSAGE("1 thread: " << r1.summary());
  MESSAGE("2 threads: " << r2.summary());

  // The frames: every 3rd of those where a hand holds the object (contact_valid > 0.5).
  std::vector<int> expected;
  int listed = 0;
  for (int64_t t = 0; t < frames; ++t) {
    bool contact = false;
    for (const auto& person : original)
      for (float v : person.contact_valid[size_t(t)]) contact = contact || v > 0.5f;
    if (contact && listed++ % 3 == 0) expected.push_back(int(t));
  }
  REQUIRE(r1.frames.size() == expected.size());
  for (size_t k = 0; k < expected.size(); ++k) CHECK(r1.frames[k].frame == expected[k]);
  CHECK(r1.rollouts == int64_t(expected.size()) * 2 * 12);
  CHECK(r1.refined + r1.kept == int(expected.size()));
  CHECK(r1.refined > 0);

  // Threads change nothing, bit for bit.
  for (int64_t t = 0; t < frames; ++t) CHECK(same(one[0], two[0], t));
  CHECK(r1.rollouts == r2.rollouts);
  CHECK(r1.world_steps == r2.world_steps);

  // Only the refined frames change, and only the joints the release writes back (and the root, and transl); the
  // root moves by at most the searched ±0.15 m per axis (plus what one frame's control window moves it).
  std::vector<bool> refined(size_t(frames), false);
  for (const stability::StageFrame& f : r1.frames) refined[size_t(f.frame)] = f.refined;
  for (int64_t t = 0; t < frames; ++t) {
    if (!refined[size_t(t)]) {
      CHECK(same(one[0], original, t));
      continue;
    }
    for (size_t p = 0; p < 2; ++p) {
      for (int j : {10, 11, 20, 21})  // feet and wrists keep their pose
        CHECK(one[0][p].local[size_t(t)][size_t(j)].coeffs() == original[p].local[size_t(t)][size_t(j)].coeffs());
      const Eigen::Vector3d moved = one[0][p].transl[size_t(t)] - original[p].transl[size_t(t)];
      CHECK(moved.cwiseAbs().maxCoeff() < 0.15 + 0.05);
      CHECK(one[0][p].transl[size_t(t)].allFinite());
    }
  }
}

TEST_CASE("stage: spread — the frames between refined ones take interpolated corrections, far ones none") {
  const auto& motion = demo_motion();
  if (!motion) return;
  const int64_t frames = stability::motion_valid_frames(*motion);
  const stability::StageObject object = stability::stage_object_from_motion(*motion, demo_mesh(), 5.0, 0);
  const stability::StageSample original = stability::stage_sample_from_motion(*motion, 0);
  std::vector<stability::StageSample> samples = {original};
  stability::StageOptions o = quick_release(2);
  o.spread = true;
  const stability::StageReport r =
      stability::run_stability_stage(body::default_body_model(), samples, object, frames, 7, 0, o);
  std::vector<int> distance(size_t(frames), 1 << 20);  // to the nearest refined frame
  for (const stability::StageFrame& f : r.frames)
    if (f.refined)
      for (int64_t t = 0; t < frames; ++t)
        distance[size_t(t)] = std::min(distance[size_t(t)], std::abs(int(t) - f.frame));
  int between = 0;
  for (int64_t t = 0; t < frames; ++t) {
    if (distance[size_t(t)] > o.frame_stride) CHECK(same(samples[0], original, t));
    if (distance[size_t(t)] == 1) between += same(samples[0], original, t) ? 0 : 1;
    for (size_t p = 0; p < 2; ++p) {
      CHECK(samples[0][p].transl[size_t(t)].allFinite());
      for (int j : {10, 11, 20, 21})  // feet and wrists keep their pose here too
        CHECK(samples[0][p].local[size_t(t)][size_t(j)].coeffs() == original[p].local[size_t(t)][size_t(j)].coeffs());
    }
  }
  CHECK(between > 0);
}

TEST_CASE("stage: a non-finite pose keeps its frame with a warning; the other frames are refined, nothing is NaN") {
  const auto& motion = demo_motion();
  if (!motion) return;
  const int64_t frames = stability::motion_valid_frames(*motion);
  const stability::StageObject object = stability::stage_object_from_motion(*motion, demo_mesh(), 5.0, 0);
  std::vector<stability::StageSample> samples = {stability::stage_sample_from_motion(*motion, 0)};
  stability::StageOptions o = quick_release(2);
  o.frame_stride = 12;
  const stability::StageReport probe =
      stability::run_stability_stage(body::default_body_model(), samples, object, frames, 3, 0, o);
  REQUIRE(probe.frames.size() >= 2);
  const int bad = probe.frames[1].frame;
  samples = {stability::stage_sample_from_motion(*motion, 0)};
  samples[0][1].local[size_t(bad)][4].coeffs().setConstant(std::numeric_limits<double>::quiet_NaN());
  const stability::StageReport r =
      stability::run_stability_stage(body::default_body_model(), samples, object, frames, 3, 0, o);
  CHECK(r.kept >= 1);
  CHECK_FALSE(r.frames[1].refined);
  bool said = false;
  for (const std::string& w : r.warnings)
    said = said || (w.find("frame " + std::to_string(bad) + " keeps its unrefined pose") != std::string::npos &&
                    w.find("non-finite") != std::string::npos);
  CHECK_MESSAGE(said, "the warning names the frame and the reason");
  CHECK(r.frames[0].refined);
  for (const stability::StageFrame& f : r.frames)
    if (f.refined)
      for (size_t p = 0; p < 2; ++p) {
        CHECK(samples[0][p].transl[size_t(f.frame)].allFinite());
        for (const Eigen::Quaterniond& q : samples[0][p].local[size_t(f.frame)]) CHECK(q.coeffs().allFinite());
      }
}

TEST_CASE("stage: stabilize_motion writes a valid motion.npz whose refined frames moved and whose joints follow") {
  const auto& motion = demo_motion();
  if (!motion) return;
  output::MotionFile m = *motion;
  stability::StageOptions o = quick_release(0);
  o.frame_stride = 6;
  const stability::StageReport r =
      stability::stabilize_motion(body::default_body_model(), m, demo_mesh(), 5.0, 0, 11, o);
  CHECK(r.refined > 0);
  CHECK_NOTHROW(output::check_motion(m));  // sizes and finiteness
  CHECK(m.transl != motion->transl);
  CHECK(m.joints != motion->joints);
  CHECK(m.object_poses == motion->object_poses);
  CHECK(m.contact_valid == motion->contact_valid);
}

TEST_CASE("stage: gaussian_filter_1d is scipy.ndimage.gaussian_filter1d (mode reflect, truncate 4)") {
  // scipy's documentation of gaussian_filter1d gives these two results for [1, 2, 3, 4, 5].
  std::vector<float> a = {1, 2, 3, 4, 5}, b = a;
  stability::gaussian_filter_1d(a.data(), 5, 1, 1.0);
  stability::gaussian_filter_1d(b.data(), 5, 1, 4.0);
  const double want_a[5] = {1.42704095, 2.06782203, 3.0, 3.93217797, 4.57295905};
  const double want_b[5] = {2.91948343, 2.95023502, 3.0, 3.04976498, 3.08051657};
  for (int i = 0; i < 5; ++i) {
    CHECK(a[size_t(i)] == doctest::Approx(want_a[i]).epsilon(1e-6));
    CHECK(b[size_t(i)] == doctest::Approx(want_b[i]).epsilon(1e-6));
  }
  // Strided: every other value filtered, the rest untouched; σ = 0 changes nothing.
  std::vector<float> c = {1, -7, 2, -7, 3, -7, 4, -7, 5, -7};
  stability::gaussian_filter_1d(c.data(), 5, 2, 1.0);
  for (int i = 0; i < 5; ++i) {
    CHECK(c[size_t(2 * i)] == doctest::Approx(want_a[i]).epsilon(1e-6));
    CHECK(c[size_t(2 * i + 1)] == -7.f);
  }
  std::vector<float> d = {1, 5, 2};
  stability::gaussian_filter_1d(d.data(), 3, 1, 0.0);
  CHECK(d == std::vector<float>{1, 5, 2});
}

TEST_CASE("stage: options resolve over their preset; unknown presets and weights are refused") {
  PhysicsOptions p;
  p.preset = "auto";
  CHECK(stability::stage_options_from(p).preset == stability::kDefaultPreset);
  p.preset = "paper";
  p.generations = 5;
  p.population = 16;
  p.weights = {{"force", 3.0}, {"energy_scale", 2.0}};
  const stability::StageOptions o = stability::stage_options_from(p);
  CHECK(o.preset == stability::PhysicsPreset::Paper);
  CHECK(o.search.cost == physics::StabilityCost::Paper);
  CHECK(o.search.generations == 5);
  CHECK(o.search.population == 16);
  CHECK(o.search.weights.force == 3.0);
  CHECK(o.search.weights.energy_scale == 2.0);
  CHECK(o.smoothing_sigma == 0.0);
  CHECK(stability::stage_options_for(stability::PhysicsPreset::Release).smoothing_sigma == 2.0);
  CHECK(stability::stage_options_for(stability::PhysicsPreset::Release).search.joints.size() == 9);  // 3 + 27 = 30
  p.weights = {{"grip", 1.0}};
  CHECK_THROWS_AS(stability::stage_options_from(p), std::invalid_argument);
  p.weights = {{"drift", -1.0}};
  CHECK_THROWS_AS(stability::stage_options_from(p), std::invalid_argument);
  p.weights.clear();
  p.preset = "bullet";
  CHECK_THROWS_AS(stability::stage_options_from(p), std::invalid_argument);
}
