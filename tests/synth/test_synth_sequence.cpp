// tests/synth/test_synth_sequence.cpp — whole procedural sequences on the stand-in body: the quality bounds on a
// sample of generated sequences (every accepted one within them, most accepted), the labels agreeing with the
// contact schedule, determinism, and rejected sequences saying why.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "engine/body/synthetic_body.h"
#include "engine/synth/sequence.h"

using namespace stacom;
using namespace stacom::synth;

TEST_CASE("synth sequences: accepted sequences meet every quality bound; the labels follow the schedule") {
  const body::BodyModel& body = body::default_body_model();
  const SequenceOptions options;
  int accepted = 0;
  std::map<std::string, int> reasons;
  for (int64_t i = 0; i < 50; ++i) {
    const Sequence s = make_sequence(body, catalogue_object(1, i), MotionType(i % kMotionTypes), 1, i, options);
    const Quality& q = s.quality;
    if (!s.rejected.empty()) {
      ++reasons[s.rejected.substr(0, s.rejected.find_first_of(":0123456789"))];
      continue;
    }
    ++accepted;
    CHECK(q.hand_drift_max <= options.bounds.hand_drift);
    CHECK(q.hand_penetration_max <= options.bounds.hand_penetration);
    CHECK(q.floor_penetration_max <= options.bounds.floor_penetration);
    CHECK(q.foot_sliding <= options.bounds.foot_sliding);
    CHECK(q.body_gap_min >= options.bounds.body_gap);
    CHECK(q.joint_limit_worst <= 0);
    CHECK(q.body_penetration_max <= options.bounds.body_penetration);
    CHECK(q.joint_acceleration_max <= options.bounds.joint_acceleration);
    for (int64_t t = 0; t < s.plan.frames; ++t)
      for (int p = 0; p < 2; ++p)
        for (int h = 0; h < 2; ++h) CHECK(s.contact_valid.at(t, p, h) == (in_contact(s.plan, t) ? 1.f : 0.f));
  }
  for (const auto& [why, n] : reasons) std::printf("rejected %d: %s\n", n, why.c_str());
  // The generator's yield on this sample: 29 of 50 (the rest rejected with their reasons: hips and elbows past
  // their limits, hand penetration, grasps out of reach once the body keeps clear of the object).
  CHECK(accepted >= 25);
}

TEST_CASE("synth sequences: a long object is carried at its ends with both people facing the way they walk") {
  const body::BodyModel& body = body::default_body_model();
  int checked = 0;
  for (int64_t i = 2; i < 60 && checked < 2; i += kProceduralKinds) {  // catalogue index 2, 7, ...: long boxes
    const SynthObject object = catalogue_object(1, i);
    REQUIRE(object.kind == ObjectKind::Plank);
    REQUIRE(object.carried_at_ends);
    const Sequence s = make_sequence(body, object, MotionType::CarryStraight, 1, i);
    if (!s.rejected.empty()) continue;
    ++checked;
    CHECK_FALSE(s.arrangement.people[0].faces_object);  // the front person (at +x) faces away from it
    CHECK(s.arrangement.people[1].faces_object);
    // In mid-carry both pelvises face the object's motion: the pelvis's forward (its +Z) along the velocity.
    const int64_t t = (s.plan.lift_end + s.plan.lower_begin) / 2;
    const Vec3 velocity{s.poses.at(t + 1, 0, 3) - s.poses.at(t - 1, 0, 3), 0,
                        s.poses.at(t + 1, 2, 3) - s.poses.at(t - 1, 2, 3)};
    REQUIRE(geometry::norm(velocity) > 1e-3);
    for (int p = 0; p < 2; ++p) {
      const float* R = &s.rotations[size_t(((p * s.plan.frames + t) * 22 + 0) * 9)];
      const Vec3 forward{R[2], 0, R[8]};  // the root's rotation applied to +Z
      CHECK(geometry::dot(normalized(forward), normalized(velocity)) > 0.8);
    }
  }
  CHECK(checked >= 1);
}

TEST_CASE("synth sequences: the affordance labels count the frames each surface point was held") {
  const body::BodyModel& body = body::default_body_model();
  const Sequence s = make_sequence(body, catalogue_object(1, 0), MotionType::Lift, 1, 0);
  REQUIRE(s.rejected.empty());
  const std::vector<HeldPoint> held = held_points(s);
  REQUIRE(held.size() == 4);
  for (const HeldPoint& h : held) CHECK(h.frames == s.plan.release - s.plan.grasp);
  // Points: each grasp point, one 3 cm and one 30 cm away from the first.
  Tensor points({6, 3});
  for (int k = 0; k < 4; ++k)
    for (int c = 0; c < 3; ++c) points.at(k, c) = float(held[size_t(k)].point[c]);
  for (int c = 0; c < 3; ++c) points.at(4, c) = float(held[0].point[c] + (c == 1 ? -0.03 : 0.0));
  for (int c = 0; c < 3; ++c) points.at(5, c) = float(held[0].point[c] + (c == 1 ? -0.3 : 0.0));
  const Tensor score = contact_frequency(points, held);
  float hi = 0;
  for (int k = 0; k < 6; ++k) {
    CHECK(score.at(k) >= 0.f);
    CHECK(score.at(k) <= 1.f);
    hi = std::max(hi, score.at(k));
  }
  CHECK(hi == doctest::Approx(1.f));
  for (int k = 0; k < 4; ++k) CHECK(score.at(k) > 0.9f);
  CHECK(score.at(4) < score.at(0));
  CHECK(score.at(4) > 0.5f);
  CHECK(score.at(5) < 1e-3f);
  // A hand held twice as long scores twice as much far from the others.
  std::vector<HeldPoint> uneven = {{{0, 0, 0}, 20}, {{1, 0, 0}, 10}};
  Tensor two({2, 3});
  two.at(1, 0) = 1;
  const Tensor u = contact_frequency(two, uneven);
  CHECK(u.at(0) == doctest::Approx(1.f));
  CHECK(u.at(1) == doctest::Approx(0.5f).epsilon(1e-3));
  CHECK(contact_frequency(two, {}).at(0) == 0.f);
}

TEST_CASE("synth sequences: the same seed gives the same sequence, bit for bit") {
  const body::BodyModel& body = body::default_body_model();
  const SynthObject object = catalogue_object(1, 5);
  const Sequence a = make_sequence(body, object, MotionType::CarryTurn, 9, 5);
  const Sequence b = make_sequence(body, object, MotionType::CarryTurn, 9, 5);
  const Sequence c = make_sequence(body, object, MotionType::CarryTurn, 10, 5);
  CHECK(a.motion.joints == b.motion.joints);
  CHECK(a.motion.transl == b.motion.transl);
  CHECK(a.rotations == b.rotations);
  CHECK(a.rejected == b.rejected);
  CHECK(a.motion.transl != c.motion.transl);
}
