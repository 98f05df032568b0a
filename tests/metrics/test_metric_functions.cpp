// tests/metrics/test_metric_functions.cpp — each metric of engine/metrics/metrics.h on constructed cases whose
// answer is known in closed form (a point 3 cm / 6 cm from a box face, a vertex at a known depth inside a box,
// a foot sliding at a known speed, samples offset by a known vector), and the invalid frames of every case
// filled with values that would change the answer if they were read.
#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/geometry/mesh_distance.h"
#include "engine/metrics/metrics.h"
#include "tests/metrics/metric_cases.h"

using namespace stacom;
using namespace stacom::metrics;
using geometry::Vec3;

namespace {

// Half extents of the test box centred on the object origin.
constexpr double kHx = 0.2, kHy = 0.15, kHz = 0.1;

geometry::TriMesh test_box() { return test::box_mesh({-kHx, -kHy, -kHz}, {kHx, kHy, kHz}); }

// T copies of one pose: (T, 4, 4).
std::vector<float> repeat_pose(const std::array<float, 16>& pose, int64_t frames) {
  std::vector<float> out;
  for (int64_t t = 0; t < frames; ++t) out.insert(out.end(), pose.begin(), pose.end());
  return out;
}

void push(std::vector<float>& points, const Vec3& p) {
  points.insert(points.end(), {float(p.x), float(p.y), float(p.z)});
}

}  // namespace

TEST_CASE("body regions: the synthetic body's hands and feet are where their joints are") {
  const body::BodyModel& m = body::default_body_model();
  for (int side = 0; side < 2; ++side) {
    CAPTURE(side);
    const std::vector<int32_t> hand = vertices_of_joints(m, hand_joints(side));
    const std::vector<int32_t> foot = vertices_of_joints(m, foot_joints(side));
    REQUIRE(hand.size() > 20);
    REQUIRE(foot.size() > 20);
    // Left is +X (synthetic_body.h): every left hand vertex is beyond the left shoulder, every right one mirrored.
    const float shoulder_x = m.j_template[size_t(16 + side) * 3];
    for (int32_t v : hand)
      CHECK((side == 0 ? m.v_template[size_t(v) * 3] > shoulder_x : m.v_template[size_t(v) * 3] < shoulder_x));
    // Feet are below the knees.
    const float knee_y = m.j_template[size_t(4 + side) * 3 + 1];
    for (int32_t v : foot) CHECK(m.v_template[size_t(v) * 3 + 1] < knee_y);
  }
  CHECK_THROWS_AS(hand_joints(2), std::invalid_argument);
}

TEST_CASE("contact: a hand 3 cm from a box face touches it, 6 cm does not, in any rigid pose") {
  const geometry::MeshDistance box(test_box());
  // Three frames of one point each: 3 cm off +X, 6 cm off +X, 3 cm off −Z; then an invalid frame at 1 cm.
  std::vector<float> local;  // (T, 1, 3) object frame
  push(local, {kHx + 0.03, 0.02, 0.01});
  push(local, {kHx + 0.06, 0.02, 0.01});
  push(local, {0.05, -0.03, -kHz - 0.03});
  push(local, {kHx + 0.01, 0, 0});
  const std::vector<uint8_t> valid = {1, 1, 1, 0};
  for (double angle : {0.0, 0.7, -2.1}) {
    CAPTURE(angle);
    const auto pose = test::pose_about_y(angle, {0.4, 0.9, -1.3});
    std::vector<float> world;
    for (int t = 0; t < 4; ++t)
      push(world, object_to_world(pose.data(), {local[t * 3], local[t * 3 + 1], local[t * 3 + 2]}));
    const std::vector<float> poses = repeat_pose(pose, 4);
    const std::vector<uint8_t> touching = surface_contact(box, poses.data(), world.data(), 4, 1, valid.data());
    CHECK(touching == std::vector<uint8_t>{1, 0, 1, 0});
    // Round trip of the pose helpers.
    const Vec3 back = world_to_object(pose.data(), {world[3], world[4], world[5]});
    CHECK(back.x == doctest::Approx(kHx + 0.06).epsilon(1e-6));
  }
  // Several points a frame: one vertex within 5 cm is enough.
  std::vector<float> two;
  push(two, {kHx + 0.30, 0, 0});
  push(two, {kHx + 0.049, 0, 0});
  const std::vector<float> identity = repeat_pose(test::pose_about_y(0, {0, 0, 0}), 1);
  const uint8_t one = 1;
  CHECK(surface_contact(box, identity.data(), two.data(), 1, 2, &one)[0] == 1);
}

TEST_CASE("contact scores: accuracy, precision, recall, F1 from the confusion counts") {
  // predicted / truth over 8 frames, the last two invalid (and set to disagree).
  const std::vector<uint8_t> predicted = {1, 1, 0, 0, 1, 0, 1, 0};
  const std::vector<uint8_t> truth = {1, 0, 1, 0, 1, 0, 0, 1};
  const std::vector<uint8_t> valid = {1, 1, 1, 1, 1, 1, 0, 0};
  ContactCounts c;
  count_contacts(predicted.data(), truth.data(), valid.data(), 8, c);
  CHECK(c.true_positive == 2);
  CHECK(c.false_positive == 1);
  CHECK(c.false_negative == 1);
  CHECK(c.true_negative == 2);
  CHECK(c.accuracy() == doctest::Approx(4.0 / 6.0));
  CHECK(c.precision() == doctest::Approx(2.0 / 3.0));
  CHECK(c.recall() == doctest::Approx(2.0 / 3.0));
  CHECK(c.f1() == doctest::Approx(2.0 / 3.0));
  // Nothing predicted: precision undefined, recall 0, F1 0.
  ContactCounts none;
  const std::vector<uint8_t> zeros(8, 0);
  count_contacts(zeros.data(), truth.data(), valid.data(), 8, none);
  CHECK(std::isnan(none.precision()));
  CHECK(none.recall() == 0.0);
  CHECK(none.f1() == 0.0);
  CHECK(none.accuracy() == doctest::Approx(3.0 / 6.0));
  ContactCounts empty;
  CHECK(std::isnan(empty.accuracy()));
}

TEST_CASE("penetration: vertices at known depths inside a box") {
  const geometry::MeshDistance box(test_box());
  const auto pose = test::pose_about_y(0.4, {1.0, 0.5, 0.0});
  // Frames of 2 vertices: frame 0 one vertex 2 cm behind the +X face and one outside; frame 1 one 5 cm behind
  // +X (its nearest face: the others are ≥ 10 cm away) and one outside; frame 2 invalid, both 9 cm deep;
  // frame 3 both outside (one 1 mm off the +Z face).
  const std::vector<Vec3> local = {{kHx - 0.02, 0.01, 0.0}, {kHx + 0.2, 0, 0},      {kHx - 0.05, 0.0, 0.0},
                                   {0, kHy + 0.01, 0},      {kHx - 0.09, 0.0, 0.0}, {kHx - 0.09, 0.0, 0.0},
                                   {0, 0, kHz + 0.001},     {-kHx - 0.5, 0, 0}};
  std::vector<float> world;
  for (const Vec3& p : local) push(world, object_to_world(pose.data(), p));
  const std::vector<float> poses = repeat_pose(pose, 4);
  const std::vector<uint8_t> valid = {1, 1, 0, 1};
  PenetrationStats stats;
  add_penetration(box, poses.data(), world.data(), 4, 2, valid.data(), stats);
  CHECK(stats.frames == 3);
  CHECK(stats.vertices_seen == 6);
  REQUIRE(stats.depth.count == 2);
  CHECK(stats.depth.mean() == doctest::Approx((0.02 + 0.05) / 2).epsilon(1e-5));
  CHECK(stats.max_depth == doctest::Approx(0.05).epsilon(1e-5));
  CHECK(stats.deep_frames == 1);  // only frame 1 is deeper than 4 cm
  CHECK(stats.deep_frame_share() == doctest::Approx(1.0 / 3.0));
  // A threshold of 1 cm makes frame 0 deep too.
  PenetrationStats loose;
  add_penetration(box, poses.data(), world.data(), 4, 2, valid.data(), loose, 0.01);
  CHECK(loose.deep_frames == 2);
  // Nothing inside: the mean depth is undefined, the share 0.
  PenetrationStats outside;
  add_penetration(box, poses.data(), world.data() + 6 * 3, 1, 2, valid.data(), outside);
  CHECK(std::isnan(outside.depth.mean()));
  CHECK(outside.deep_frame_share() == 0.0);
}

TEST_CASE("IDF: object keypoints of a box, and the field error of limb points at known distances") {
  const geometry::TriMesh mesh = test_box();
  const std::vector<Vec3> kp = object_keypoints(mesh, 7);
  REQUIRE(kp.size() == size_t(kObjectKeypoints));
  for (int i = 0; i < 8; ++i) {  // the corners
    CHECK(std::fabs(kp[size_t(i)].x) == doctest::Approx(kHx));
    CHECK(std::fabs(kp[size_t(i)].y) == doctest::Approx(kHy));
    CHECK(std::fabs(kp[size_t(i)].z) == doctest::Approx(kHz));
  }
  for (int i = 8; i < 24; ++i) {  // on the surface: one coordinate at its half extent
    const Vec3& p = kp[size_t(i)];
    const double on_face = std::max({std::fabs(p.x) / kHx, std::fabs(p.y) / kHy, std::fabs(p.z) / kHz});
    CHECK(on_face == doctest::Approx(1.0).epsilon(1e-5));
    for (int j = 8; j < i; ++j) CHECK(geometry::norm(p - kp[size_t(j)]) > 0.01);
  }
  CHECK(object_keypoints(mesh, 7)[20].x == kp[20].x);  // seeded: the same keypoints again

  // 24 keypoints at the object origin, posed at c; limb points at distance d from c: every entry is d.
  const std::vector<Vec3> at_origin(24, Vec3{});
  const auto pose = test::pose_about_y(1.1, {0.3, 0.8, 0.2});
  const std::vector<float> poses = repeat_pose(pose, 3);
  auto limbs_at = [&](double d1, double d2) {
    std::vector<float> pts;  // (3, 8, 3): frames 0 and 2 at distance d1 (along X and Z), frame 1 at d2
    for (int t = 0; t < 3; ++t)
      for (int i = 0; i < 8; ++i) push(pts, Vec3{0.3, 0.8, 0.2} + (t == 1 ? Vec3{0, 0, d2} : Vec3{d1, 0, 0}));
    return pts;
  };
  const std::vector<uint8_t> valid = {1, 0, 1};
  const std::vector<float> gen =
      interaction_distance_field(limbs_at(0.5, 3.0).data(), at_origin, poses.data(), 3, valid.data());
  const std::vector<float> ref =
      interaction_distance_field(limbs_at(0.2, 0.2).data(), at_origin, poses.data(), 3, valid.data());
  CHECK(gen[5] == doctest::Approx(0.5).epsilon(1e-6));
  MeanAccumulator err;
  add_field_error(gen.data(), ref.data(), 3, valid.data(), err);
  CHECK(err.count == 2 * 8 * 24);  // frame 1 (d2 = 3 m) is invalid and stays out
  CHECK(err.mean() == doctest::Approx(0.3 * 0.3).epsilon(1e-5));
  CHECK_THROWS_AS(interaction_distance_field(gen.data(), std::vector<Vec3>(3), poses.data(), 3, valid.data()),
                  std::invalid_argument);
}

TEST_CASE("hand drift: the distance from a planned contact point to the nearest hand vertex") {
  // Two vertices a frame; the contact point at the origin.
  std::vector<float> hand;
  push(hand, {0.1, 0, 0}), push(hand, {0, 0.03, 0});     // frame 0: nearest 3 cm
  push(hand, {0, 0, -0.07}), push(hand, {0.2, 0.2, 0});  // frame 1: nearest 7 cm
  push(hand, {5, 0, 0}), push(hand, {5, 0, 0});          // frame 2: not planned
  push(hand, {9, 0, 0}), push(hand, {9, 0, 0});          // frame 3: invalid
  const std::vector<float> contact(4 * 3, 0.f);
  const std::vector<uint8_t> planned = {1, 1, 0, 1}, valid = {1, 1, 1, 0};
  MeanAccumulator drift;
  add_hand_drift(hand.data(), 4, 2, contact.data(), planned.data(), valid.data(), drift);
  CHECK(drift.count == 2);
  CHECK(drift.mean() == doctest::Approx(0.05).epsilon(1e-6));
}

TEST_CASE("foot sliding: a planted foot moving at a known speed, a lifted foot, a heel lift") {
  constexpr int64_t T = 6;
  const double speed = 0.45;  // m/s along X
  // Three vertices: two on the sole (1 cm above the floor), one on top (10 cm).
  auto foot_at = [](std::vector<float>& pts, double x, double lift) {
    push(pts, {x, 0.01 + lift, 0.0});
    push(pts, {x + 0.2, 0.01 + lift, 0.05});
    push(pts, {x + 0.1, 0.10 + lift, 0.0});
  };
  std::vector<float> pts;
  for (int64_t t = 0; t < T; ++t) foot_at(pts, speed * double(t) / 30.0, 0.0);
  std::vector<uint8_t> valid(T, 1);
  MeanAccumulator sliding;
  add_foot_sliding(pts.data(), T, 3, valid.data(), sliding);
  CHECK(sliding.count == T - 1);
  CHECK(sliding.mean() == doctest::Approx(speed).epsilon(1e-5));

  // Frames 3..5 lifted 5 cm: only pairs (0,1), (1,2) count. A teleport into invalid frame 2 keeps (0,1) only.
  std::vector<float> lifted;
  for (int64_t t = 0; t < T; ++t) foot_at(lifted, speed * double(t) / 30.0 + (t == 2 ? 3.0 : 0.0), t >= 3 ? 0.05 : 0.0);
  valid[2] = 0;
  MeanAccumulator partial;
  add_foot_sliding(lifted.data(), T, 3, valid.data(), partial);
  CHECK(partial.count == 1);
  CHECK(partial.mean() == doctest::Approx(speed).epsilon(1e-5));

  // Heel lift: the toe vertex stays put on the floor while the heel rises and moves: no sliding.
  std::vector<float> roll;
  for (int64_t t = 0; t < 3; ++t) {
    push(roll, {0.0, 0.005, 0.0});                                         // toe, planted
    push(roll, {-0.2 + 0.02 * double(t), 0.005 + 0.03 * double(t), 0.0});  // heel
  }
  const std::vector<uint8_t> all(3, 1);
  MeanAccumulator rolling;
  add_foot_sliding(roll.data(), 3, 2, all.data(), rolling);
  CHECK(rolling.count == 2);
  // Pair (0,1): both sole vertices low at t = 0, the heel moves 2 cm: mean of (0, 0.02)·30 = 0.3 m/s. Pair (1,2):
  // only the toe is within 2 cm at t = 1 (the heel is at 3.5 cm): 0.
  CHECK(rolling.mean() == doctest::Approx((0.3 + 0.0) / 2).epsilon(1e-5));

  // The floor elsewhere: the same foot 1 m up on a floor at y = 1 slides the same.
  std::vector<float> raised = pts;
  for (size_t i = 1; i < raised.size(); i += 3) raised[i] += 1.0f;
  FootSlidingOptions up;
  up.floor_height = 1.0;
  MeanAccumulator on_stage, on_floor;
  const std::vector<uint8_t> six(T, 1);
  add_foot_sliding(raised.data(), T, 3, six.data(), on_stage, up);
  add_foot_sliding(raised.data(), T, 3, six.data(), on_floor);
  CHECK(on_stage.mean() == doctest::Approx(speed).epsilon(1e-4));
  CHECK(on_floor.count == 0);
  CHECK(std::isnan(on_floor.mean()));
}

TEST_CASE("diversity: identical samples give 0, samples offset by known vectors give their mean distance") {
  constexpr int64_t S = 3, P = 2, T = 4, J = 5;
  std::vector<float> joints(size_t(S * P * T * J * 3));
  const Vec3 offsets[S] = {{0, 0, 0}, {0.3, 0.4, 0}, {0, 0, 1.2}};  // pair distances 0.5, 1.2, 1.3
  for (int64_t s = 0; s < S; ++s)
    for (int64_t i = 0; i < P * T * J; ++i) {
      const int64_t t = (i / J) % T;
      float* x = &joints[size_t((s * P * T * J + i) * 3)];
      x[0] = float(0.01 * double(i) + offsets[s].x);
      x[1] = float(std::sin(double(i)) + offsets[s].y);
      x[2] = float(offsets[s].z);
      if (t == 2) x[0] += float(10 * s);  // frame 2 is invalid: garbage that differs between samples
    }
  const std::vector<uint8_t> valid = {1, 1, 0, 1};
  CHECK(diversity(joints.data(), S, P, T, J, valid.data(), J) == doctest::Approx((0.5 + 1.2 + 1.3) / 3).epsilon(1e-5));
  CHECK(diversity(joints.data(), 2, P, T, J, valid.data(), 3) == doctest::Approx(0.5).epsilon(1e-5));
  // Two identical samples.
  std::vector<float> same(joints.begin(), joints.begin() + P * T * J * 3);
  same.insert(same.end(), same.begin(), same.end());
  CHECK(diversity(same.data(), 2, P, T, J, valid.data(), J) == 0.0);
  CHECK(std::isnan(diversity(joints.data(), 1, P, T, J, valid.data(), J)));
  CHECK_THROWS_AS(diversity(joints.data(), S, P, T, J, valid.data(), J + 1), std::invalid_argument);
}

TEST_CASE("joins: a motion with no seam gives ratios near 1, a step or a kink at the join gives large ones") {
  // Joints moving at a varying speed along x (0.03 m/frame ± 20 %), 2 persons × 3 joints, 200 frames; one join
  // over frames [100, 110].
  constexpr int64_t S = 1, P = 2, T = 200, J = 3;
  const auto motion = [&](double step, double kink) {
    std::vector<float> joints(size_t(S * P * T * J * 3));
    for (int64_t p = 0; p < P; ++p)
      for (int64_t t = 0; t < T; ++t)
        for (int64_t j = 0; j < J; ++j) {
          double x = 0.03 * double(t) + 0.006 * std::sin(0.3 * double(t)) + 0.1 * double(j);
          if (t >= 105) x += step + kink * double(t - 105);
          float* q = &joints[size_t((((p * T + t) * J) + j) * 3)];
          q[0] = float(x);
          q[1] = float(0.9 + 0.01 * double(j));
          q[2] = float(p);
        }
    return joints;
  };
  const std::vector<JoinSpan> joins = {{100, 110}};
  const std::vector<float> smooth = motion(0, 0), stepped = motion(0.15, 0), kinked = motion(0, 0.03);
  const JoinMeasure a = join_ratios(smooth.data(), S, P, T, J, nullptr, J, joins).at(0);
  CHECK(a.position_ratio < 1.3);
  CHECK(a.position_ratio > 0.9);
  CHECK(a.velocity_ratio < 1.6);
  const JoinMeasure b = join_ratios(stepped.data(), S, P, T, J, nullptr, J, joins).at(0);
  CHECK(b.position_ratio > 5.0);  // a 15 cm jump in one frame against 3 cm steps
  CHECK(b.velocity_ratio > 5.0);
  const JoinMeasure c = join_ratios(kinked.data(), S, P, T, J, nullptr, J, joins).at(0);
  CHECK(c.position_ratio == doctest::Approx(2.0).epsilon(0.25));  // the speed doubles after the join
  // Invalid frames are not read: garbage there changes nothing.
  std::vector<float> garbage = smooth;
  std::vector<uint8_t> valid(size_t(T), 1);
  for (int64_t t = 150; t < 155; ++t) {
    valid[size_t(t)] = 0;
    for (int64_t p = 0; p < P; ++p) garbage[size_t(((p * T + t) * J) * 3)] = 50.f;
  }
  const JoinMeasure d = join_ratios(garbage.data(), S, P, T, J, valid.data(), J, joins).at(0);
  CHECK(d.position_ratio == doctest::Approx(a.position_ratio).epsilon(0.05));
}

TEST_CASE("joins: the spans come from the windows a generation records") {
  const std::string meta = R"({"windows": {"starts": [0, 96, 172], "length": 128, "overlap": 32, "held": 8}})";
  const std::vector<JoinSpan> joins = window_joins(meta, 300);
  REQUIRE(joins.size() == 2);
  CHECK(joins[0].first == 96 + 32 - 24);  // shared 32 frames, the last 24 cross-faded
  CHECK(joins[0].last == 128);
  CHECK(joins[0].context_begin == 0);  // the two windows it joins
  CHECK(joins[0].context_end == 96 + 128);
  CHECK(joins[1].context_begin == 96);
  CHECK(joins[1].context_end == 300);
  CHECK(joins[1].first == 172 + 52 - 24);
  CHECK(joins[1].last == 224);
  CHECK(window_joins(R"({"seed": 1})", 128).empty());
  CHECK_THROWS_AS(window_joins(R"({"windows": {"starts": [0, 200], "length": 128, "overlap": 32, "held": 8}})", 300),
                  std::invalid_argument);
  CHECK_THROWS_AS(window_joins(R"({"windows": {"starts": "x"}})", 300), std::invalid_argument);
}
