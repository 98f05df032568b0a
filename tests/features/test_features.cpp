// tests/features/test_features.cpp — the 235-d person vector (decoding vs torch's rotation chain), normalisation,
// object features, windows (padding/trimming with the mask), contact inputs, the hand-order mapping and the
// contact gradient mask.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/features/features.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::features;

TEST_CASE("features: decoding 6D to matrix and axis-angle matches torch (rotations.npz)") {
  const wf::NpzReader z(test::fixture_path("release/rotations.npz"));
  const Tensor d6 = z.read("d6").to_tensor();                  // (64, 6)
  const Tensor rotmats = z.read("rotmats").to_tensor();        // (64, 3, 3)
  const Tensor axis_angle = z.read("axis_angle").to_tensor();  // (64, 3)
  const int64_t T = d6.dim(0);
  // Each fixture row becomes joint 5 of frame t (the others are the identity's 6D).
  Tensor x({T, kFeatureDim});  // x: (T, F)
  for (int64_t t = 0; t < T; ++t) {
    for (int j = 0; j < kPoseJoints; ++j) {
      float* r = x.data() + t * kFeatureDim + j * 6;
      const float identity[6] = {1, 0, 0, 0, 1, 0};
      for (int k = 0; k < 6; ++k) r[k] = j == 5 ? d6.at(t, k) : identity[k];
    }
    x.at(t, kTranslBegin + 1) = 0.25f * static_cast<float>(t);
  }
  const PersonParams p = decode_person(x);
  Tensor R({T, 9}), aa({T, 3});  // joint 5 of every frame
  for (int64_t t = 0; t < T; ++t) {
    for (int k = 0; k < 9; ++k) R.at(t, k) = p.rotations.at(t, 5, k);
    for (int k = 0; k < 3; ++k) aa.at(t, k) = p.pose_axis_angle.at(t, 5, k);
    CHECK(p.pose_axis_angle.at(t, 0, 0) == 0.f);
    CHECK(p.transl.at(t, 1) == 0.25f * static_cast<float>(t));
  }
  const test::DiffReport dr = test::compare(R, rotmats.reshape({T, 9}));
  const test::DiffReport da = test::compare(aa, axis_angle);
  CHECK_MESSAGE(dr.max_abs_diff <= 1e-5 * dr.max_abs_ref, dr.str());
  CHECK_MESSAGE(da.max_abs_diff <= 1e-5 * da.max_abs_ref, da.str());
}

TEST_CASE("features: encode then decode gives the parameters back") {
  const int64_t T = 5;
  Tensor rot({T, kPoseJoints, 9}), betas = test::random_tensor({T, kNumBetas}, 3),
                                   transl = test::random_tensor({T, 3}, 4),
                                   halpe = test::random_tensor({T, kHalpeKeypoints, 3}, 5);
  const Tensor d6 = test::random_tensor({T * kPoseJoints, 6}, 6);
  for (int64_t i = 0; i < T * kPoseJoints; ++i) {
    // A proper rotation from random 6D via a decode of a one-frame vector.
    Tensor v({1, kFeatureDim});
    for (int k = 0; k < 6; ++k) v.at(0, k) = d6.at(i, k);
    const PersonParams q = decode_person(v);
    for (int k = 0; k < 9; ++k) rot.data()[i * 9 + k] = q.rotations.at(0, 0, k);
  }
  const Tensor x = encode_person(rot, betas, transl, halpe);
  const PersonParams p = decode_person(x);
  CHECK(test::compare(p.betas, betas).max_abs_diff == 0);
  CHECK(test::compare(p.transl, transl).max_abs_diff == 0);
  CHECK(test::compare(p.halpe, halpe).max_abs_diff == 0);
  CHECK(test::compare(p.rotations, rot).max_abs_diff < 1e-6);
  CHECK_THROWS_AS(encode_person(rot, betas, Tensor({T, 4}), halpe), std::invalid_argument);
  CHECK_THROWS_AS(decode_person(Tensor({T, 234})), std::invalid_argument);
}

TEST_CASE("features: normalisation round trip with the release's 1e-6 std entries") {
  const wf::NpzReader z(test::fixture_path("release/sampler_inputs.npz"));
  const Tensor mean = z.read("global_mean").to_tensor(), std = z.read("global_std").to_tensor();
  CHECK(std.at(133) == doctest::Approx(1e-6));
  const Tensor x0 = z.read("x0").to_tensor();  // (1, 32, 2, 235)
  Tensor x = x0.clone();
  denormalise(x, mean, std);
  CHECK(x.at(0, 3, 1, 7) == x0.at(0, 3, 1, 7) * std.at(7) + mean.at(7));
  normalise(x, mean, std);
  // The round trip is exact up to float rounding where std is not tiny; the eight 1e-6 entries amplify the
  // rounding of x·std + mean by 1e6, so they are left out of this check.
  double worst = 0;
  for (int64_t i = 0; i < x.numel(); ++i)
    if (std.data()[i % kFeatureDim] > 1e-3f) worst = std::max(worst, double(std::fabs(x.data()[i] - x0.data()[i])));
  CHECK(worst < 1e-4);
  Tensor bad({3, 234});
  CHECK_THROWS_AS(normalise(bad, mean, std), std::invalid_argument);
}

TEST_CASE("features: object pose12, tiled BPS and the contact regressor's object points") {
  const wf::NpzReader z(test::fixture_path("release/window_inputs.npz"));
  const Tensor pose = z.read("obj_pose").to_tensor().select(0, 0).contiguous();  // (128, 4, 4)
  const Tensor p12 = object_pose12(pose);                                        // (128, 12)
  REQUIRE(p12.shape() == Shape({128, 12}));
  for (int64_t t = 0; t < 128; t += 17) {
    CHECK(p12.at(t, 5) == pose.at(t, 1, 2));   // R row-major: [1][2] is entry 5
    CHECK(p12.at(t, 10) == pose.at(t, 1, 3));  // translation y
  }
  const Tensor bps = z.read("obj_bps").to_tensor();  // (1, 1024)
  const Tensor tiled = tile_bps(bps, 7);
  CHECK(tiled.shape() == Shape({7, 1024}));
  CHECK(tiled.at(6, 1000) == bps.at(0, 1000));
  // Object points vs an independent double computation of M·[p; 1].
  const Tensor sp = z.read("surface_points").to_tensor(), sn = z.read("surface_normals").to_tensor(),
               af = z.read("affordance").to_tensor();
  const Tensor op = contact_object_points(pose, sp, sn, af);  // (128, 1024, 7)
  REQUIRE(op.shape() == Shape({128, 1024, 7}));
  double worst = 0;
  for (int64_t t = 0; t < 128; t += 9)
    for (int64_t i = 0; i < 1024; i += 13) {
      for (int r = 0; r < 3; ++r) {
        double w = pose.at(t, r, 3);
        for (int c = 0; c < 3; ++c) w += double(pose.at(t, r, c)) * sp.at(i, c);
        worst = std::max(worst, std::fabs(w - op.at(t, i, r)));
        CHECK(op.at(t, i, 3 + r) == sn.at(i, r));  // normals stay in the object frame
      }
      CHECK(op.at(t, i, 6) == af.at(i));
    }
  CHECK(worst < 1e-5);
  CHECK_THROWS_AS(contact_object_points(pose, sp, sn, Tensor({5})), std::invalid_argument);
}

TEST_CASE("features: windows pad with all-zero invalid frames and trim to the first 128") {
  Tensor poses({40, 4, 4});  // poses: (40, 4, 4)
  for (int64_t t = 0; t < 40; ++t)
    for (int k = 0; k < 4; ++k) poses.at(t, k, k) = 1.f, poses.at(t, 0, 3) = float(t);
  const ObjectWindow w = object_window(poses, {});
  CHECK(w.obj_pose.shape() == Shape({128, 4, 4}));
  CHECK(w.real_frames() == 40);
  CHECK(w.valid[39] == 1);
  CHECK(w.valid[40] == 0);
  CHECK(w.obj_pose.at(39, 0, 3) == 39.f);
  for (int k = 0; k < 16; ++k) CHECK(w.obj_pose.data()[40 * 16 + k] == 0.f);  // all zero, not identity
  Tensor long_poses({200, 4, 4});
  for (int64_t t = 0; t < 200; ++t) long_poses.at(t, 0, 3) = float(t);
  const ObjectWindow trimmed = object_window(long_poses, {});
  CHECK(trimmed.real_frames() == 128);
  CHECK(trimmed.obj_pose.at(127, 0, 3) == 127.f);
  CHECK(trimmed.source_frames == 200);
  const ObjectWindow second = object_window(long_poses, {}, 128);
  CHECK(second.real_frames() == 72);
  CHECK(second.obj_pose.at(0, 0, 3) == 128.f);
  std::vector<uint8_t> mask(40, 1);
  mask[3] = 0;
  CHECK(object_window(poses, mask).valid[3] == 0);
  CHECK_THROWS_AS(object_window(poses, {}, -1), std::invalid_argument);
  CHECK_THROWS_AS(object_window(poses, std::vector<uint8_t>(3, 1)), std::invalid_argument);
}

TEST_CASE("features: contact inputs keep soft validity, zero normals, and clear invalid frames") {
  const Tensor points = test::random_tensor({4, 2, 2, 3}, 11);
  const Tensor valid = test::random_tensor({4, 2, 2}, 12, 0.f, 1.f);
  const ContactInputs soft = make_contact_inputs(points, valid, {1, 1, 0, 1});
  CHECK(soft.valid.at(0, 1, 1) == valid.at(0, 1, 1));
  CHECK(soft.valid.at(2, 0, 0) == 0.f);
  CHECK(soft.normals.shape() == Shape({4, 2, 2, 3}));
  CHECK(soft.normals.at(1, 1, 1, 2) == 0.f);
  const ContactInputs hard = make_contact_inputs(points, valid, {}, 0.5f);
  CHECK(hard.valid.at(3, 1, 0) == (valid.at(3, 1, 0) > 0.5f ? 1.f : 0.f));
  CHECK_THROWS_AS(make_contact_inputs(points, Tensor({3, 2, 2}), {}), std::invalid_argument);
}

TEST_CASE("features: hand order mapping and the contact gradient mask") {
  CHECK(halpe_keypoint_for_slot(0, HandOrder::Storage) == 9);   // left wrist
  CHECK(halpe_keypoint_for_slot(1, HandOrder::Storage) == 10);  // right wrist
  CHECK(halpe_keypoint_for_slot(0, HandOrder::Release) == 10);  // the release pulls the right wrist to slot 0
  CHECK(halpe_keypoint_for_slot(1, HandOrder::Release) == 9);
  CHECK_THROWS_AS(halpe_keypoint_for_slot(2, HandOrder::Storage), std::invalid_argument);
  const std::vector<uint8_t> keep = contact_gradient_mask();
  int kept = 0;
  for (uint8_t k : keep) kept += k;
  CHECK(kept == 2 + 14 * 6 + 2);
  CHECK(keep[0] == 1);
  CHECK(keep[2] == 0);    // root 6D dims 2..5 are zeroed
  CHECK(keep[6] == 0);    // joint 1 (left hip)
  CHECK(keep[18] == 1);   // joint 3 (spine1)
  CHECK(keep[90] == 0);   // joint 15 (head)
  CHECK(keep[143] == 1);  // joint 23
  CHECK(keep[150] == 0);  // betas
  CHECK(keep[155] == 1);
  CHECK(keep[156] == 0);  // transl z
  CHECK(keep[200] == 0);  // Halpe
}
