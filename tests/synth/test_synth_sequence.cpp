// tests/synth/test_synth_sequence.cpp — whole procedural sequences on the stand-in body: the quality bounds on a
// sample of generated sequences (every accepted one within them, most accepted), the labels agreeing with the
// contact schedule, determinism, and rejected sequences saying why.
#include <doctest/doctest.h>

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
    std::printf("%-16s %-15s drift %.4f/%.4f pen %.4f floor %.4f slide %.4f gap %.3f jl %.3f | %s\n",
                s.object.id.c_str(), motion_type_name(s.plan.type), q.hand_drift_max, q.hand_drift_mean,
                q.hand_penetration_max, q.floor_penetration_max, q.foot_sliding, q.body_gap_min, q.joint_limit_worst,
                s.rejected.c_str());
    if (!s.rejected.empty()) {
      ++reasons[s.rejected.substr(0, s.rejected.find_first_of("0123456789"))];
      continue;
    }
    ++accepted;
    CHECK(q.hand_drift_max <= options.bounds.hand_drift);
    CHECK(q.hand_penetration_max <= options.bounds.hand_penetration);
    CHECK(q.floor_penetration_max <= options.bounds.floor_penetration);
    CHECK(q.foot_sliding <= options.bounds.foot_sliding);
    CHECK(q.body_gap_min >= options.bounds.body_gap);
    CHECK(q.joint_limit_worst <= 0);
    for (int64_t t = 0; t < s.plan.frames; ++t)
      for (int p = 0; p < 2; ++p)
        for (int h = 0; h < 2; ++h) CHECK(s.contact_valid.at(t, p, h) == (in_contact(s.plan, t) ? 1.f : 0.f));
  }
  for (const auto& [why, n] : reasons) std::printf("rejected %d: %s\n", n, why.c_str());
  // The generator's yield on this sample (20 of 50 when written; the rest rejected with their reasons: joints
  // past their limits, small objects that bring the two people too close, grasps out of reach).
  CHECK(accepted >= 15);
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
