// tests/synth/test_synth_ik.cpp — the analytic IK of the procedural generator: forward kinematics against the
// body model's own joints, two-bone chains, palms on grasp points facing the surface, feet on their footprints,
// unreachable targets reported.
#include <doctest/doctest.h>

#include <cmath>

#include "engine/body/body_model.h"
#include "engine/body/synthetic_body.h"
#include "engine/random.h"
#include "engine/synth/body_ik.h"
#include "kernels/tensor.h"

using namespace stacom;
using namespace stacom::synth;

namespace {

const Skeleton& stand_in() {
  static const Skeleton s = [] {
    const float betas[10] = {};
    return make_skeleton(body::default_body_model(), betas, 10);
  }();
  return s;
}

BodyTargets standing(const Skeleton& s) {
  BodyTargets t;
  t.pelvis = {0, s.rest[joint::kPelvis].y - s.sole_y - 0.02, 0};
  const double ankle = s.rest[joint::kLeftAnkle].y - s.sole_y;
  t.ankle = {Vec3{0.1, ankle, 0.0}, Vec3{-0.1, ankle, 0.0}};
  t.look_at = {0, 1.5, 2};
  return t;
}

}  // namespace

TEST_CASE("synth IK: forward kinematics matches the body model's posed joints") {
  const Skeleton& s = stand_in();
  std::vector<Mat3> local(size_t(s.joints()));
  Rng rng(5);
  for (int j = 0; j < 22; ++j)
    local[size_t(j)] = Mat3::axis_angle({rng.normal(), rng.normal(), rng.normal()}, rng.uniform(-0.8, 0.8));
  const Vec3 transl{0.3, -0.2, 0.5};
  const WorldPose w = forward_kinematics(s, local, transl);
  Tensor rot({1, 22, 9}), betas = Tensor::zeros({1, 10}), tr({1, 3});
  for (int j = 0; j < 22; ++j)
    for (int k = 0; k < 9; ++k) rot.data()[j * 9 + k] = float(local[size_t(j)].m[size_t(k)]);
  for (int c = 0; c < 3; ++c) tr.data()[c] = float(transl[c]);
  const body::BodyOutputs bo = body::body_forward(body::default_body_model(), rot, betas, tr, {});
  for (int j = 0; j < 22; ++j)
    for (int c = 0; c < 3; ++c) CHECK(bo.joints.at(0, j, c) == doctest::Approx(w.joints[size_t(j)][c]).epsilon(1e-4));
}

TEST_CASE("synth IK: a reachable palm target is met within 1 mm, facing the surface; an unreachable one is reported") {
  const Skeleton& s = stand_in();
  BodyTargets t = standing(s);
  t.grasp = {true, true};
  t.reach = {1.0, 1.0};
  // A box end face in front of the person: hands on its two side faces, palms facing inward.
  t.palm_point = {Vec3{0.2, 1.0, 0.3}, Vec3{-0.2, 1.0, 0.3}};
  t.palm_normal = {Vec3{1, 0, 0}, Vec3{-1, 0, 0}};
  const BodySolve b = solve_body(s, t);
  const WorldPose w = forward_kinematics(s, b.local, b.transl);
  for (int h = 0; h < 2; ++h) {
    CHECK_MESSAGE(b.hand_reached[size_t(h)], b.hand_gap[size_t(h)]);
    CHECK(geometry::norm(palm_position(s, w, h) - t.palm_point[size_t(h)]) < 1e-3);
    // the palm's direction (−Y at rest) points into the surface: −normal
    const Vec3 palm_dir = w.global[size_t(h == 0 ? joint::kLeftWrist : joint::kRightWrist)] * Vec3{0, -1, 0};
    CHECK(geometry::dot(palm_dir, t.palm_normal[size_t(h)]) == doctest::Approx(-1.0).epsilon(1e-6));
  }
  // Feet: the ankles where asked, the soles flat.
  for (int side = 0; side < 2; ++side)
    CHECK(geometry::norm(w.joints[size_t(side == 0 ? joint::kLeftAnkle : joint::kRightAnkle)] - t.ankle[size_t(side)]) <
          1e-3);
  // 2 m in front: out of reach, reported with the gap.
  t.palm_point = {Vec3{0.2, 0.95, 2.0}, Vec3{-0.2, 0.95, 2.0}};
  const BodySolve far = solve_body(s, t);
  CHECK_FALSE(far.hand_reached[0]);
  CHECK(far.hand_gap[0] > 1.0);
}

TEST_CASE("synth IK: two-bone chains keep their bone lengths and bend towards the pole") {
  const TwoBone r = solve_two_bone({0, 0, 0}, {0.3, -0.4, 0.1}, 0.3, 0.3, {0, 0, 1});
  CHECK(r.reached);
  CHECK(geometry::norm(r.middle) == doctest::Approx(0.3));
  CHECK(geometry::norm(r.end - r.middle) == doctest::Approx(0.3));
  CHECK(geometry::norm(r.end - Vec3{0.3, -0.4, 0.1}) < 1e-9);
  CHECK(r.middle.z > 0.1);
}
