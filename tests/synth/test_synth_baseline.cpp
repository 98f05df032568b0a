// tests/synth/test_synth_baseline.cpp — the procedural baseline for a given object and trajectory: a catalogue
// trajectory given back (the hold found from the motion), the release's demo case with its ground-truth contacts
// (the schedule and the sides taken from the file), and inputs that cannot be carried refused with the reason.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "engine/body/synthetic_body.h"
#include "engine/errors.h"
#include "engine/geometry/primitives.h"
#include "engine/stacom.h"
#include "engine/synth/baseline.h"
#include "tests/test_support.h"

using namespace stacom;
using namespace stacom::synth;

namespace {

// A lift-and-carry of a 0.6 × 0.45 × 0.4 m box, from the generator's own plans.
BaselineInput carried_box(int64_t frames = 128) {
  SynthObject box = mesh_object(geometry::box_mesh({0.6, 0.45, 0.4}), "box");
  Rng rng(3, 0);
  const CarryPlan plan = random_plan(box, MotionType::CarryStraight, frames, rng);
  BaselineInput in;
  in.name = "box";
  in.mesh = box.mesh;
  in.poses = plan_trajectory(plan, box);
  return in;
}

void check_refused(const BaselineInput& in, const std::string& words) {
  try {
    (void)baseline_sequence(body::default_body_model(), in, 1);
    FAIL("accepted: expected an InputError naming " << words);
  } catch (const InputError& e) {
    CHECK_MESSAGE(std::string(e.what()).find(words) != std::string::npos, e.what());
  }
}

}  // namespace

TEST_CASE("baseline: a carried box's trajectory given back is held while it moves, within the bounds") {
  const BaselineInput in = carried_box();
  const Sequence q = baseline_sequence(body::default_body_model(), in, 1);
  CHECK_MESSAGE(q.rejected.empty(), q.rejected);
  const int64_t T = in.poses.dim(0);
  // Held from before the object leaves its rest to after it settles, never at the first or last frame.
  int64_t first = -1, last = -1;
  for (int64_t t = 0; t < T; ++t)
    if (q.contact_valid.at(t, 0, 0) > 0.5f) {
      if (first < 0) first = t;
      last = t;
    }
  REQUIRE(first > 0);
  CHECK(last < T - 1);
  for (int64_t t = 1; t < T; ++t) {
    const double moved =
        std::hypot(in.poses.at(t, 0, 3) - in.poses.at(0, 0, 3), in.poses.at(t, 1, 3) - in.poses.at(0, 1, 3));
    if (moved > 0.02 && std::fabs(in.poses.at(t, 1, 3) - in.poses.at(T - 1, 1, 3)) > 0.02)
      for (int p = 0; p < 2; ++p)
        for (int h = 0; h < 2; ++h) CHECK(q.contact_valid.at(t, p, h) == 1.f);
  }
  CHECK(q.quality.hand_drift_max <= 0.02);
  // The outputs hold the given poses, and the hands are on the given object in the world.
  for (int64_t i = 0; i < T * 16; ++i) REQUIRE(q.motion.object_poses[size_t(i)] == in.poses.data()[i]);
}

TEST_CASE("baseline: the release's demo case with its ground-truth contacts") {
  const auto dir = test::shared_data("stacom_test01");
  if (!dir) return;
  ObjectFiles files;
  files.mesh = *dir + "/box001.obj";
  files.trajectory = *dir + "/trajectory.npy";
  files.contacts = *dir + "/gt_contact.npz";
  const ObjectInput object = load_object(files);
  BaselineInput in;
  in.name = "box001";
  in.mesh = object.mesh;
  in.poses = object.poses;
  in.contact_points = object.contact_points;
  in.contact_valid = object.contact_valid;
  const Sequence q = baseline_sequence(body::default_body_model(), in, 1);
  // It can be carried; a quality bound may break where the capture's object jumps 0.72 m in 3 frames.
  CHECK_MESSAGE(q.quality.rejected == q.rejected, q.rejected);
  REQUIRE_FALSE(q.motion.joints.empty());
  CHECK_FALSE(q.warnings.empty());  // the jump is reported
  const int64_t T = in.poses.dim(0);
  for (int64_t t = 0; t < T; ++t)
    for (int p = 0; p < 2; ++p)
      for (int h = 0; h < 2; ++h)
        CHECK(q.contact_valid.at(t, p, h) == (in.contact_valid.at(t, p, h) > 0.5f ? 1.f : 0.f));
  CHECK(q.quality.hand_drift_max <= 0.02);
  // Each person stands on the side of the object where the file's hands are: the pelvis nearer to them.
  const int64_t mid = 80;  // both hold the object
  for (int p = 0; p < 2; ++p) {
    const double hx = 0.5 * (in.contact_points.at(mid, p, 0, 0) + in.contact_points.at(mid, p, 1, 0));
    const double hz = 0.5 * (in.contact_points.at(mid, p, 0, 2) + in.contact_points.at(mid, p, 1, 2));
    const float* pelvis = &q.motion.joints[size_t(((p * T) + mid) * 55 * 3)];
    const float* other = &q.motion.joints[size_t((((1 - p) * T) + mid) * 55 * 3)];
    CHECK(std::hypot(pelvis[0] - hx, pelvis[2] - hz) < std::hypot(other[0] - hx, other[2] - hz));
  }
}

TEST_CASE("baseline: what cannot be carried is refused with the reason") {
  SUBCASE("a non-finite pose") {
    BaselineInput in = carried_box();
    in.poses.at(40, 1, 3) = std::numeric_limits<float>::quiet_NaN();
    check_refused(in, "not finite");
  }
  SUBCASE("faster than two people carry") {
    BaselineInput in = carried_box();
    for (int64_t t = 0; t < in.poses.dim(0); ++t) in.poses.at(t, 0, 3) += float(0.3 * double(t));  // 9 m/s
    check_refused(in, "m/s");
  }
  SUBCASE("held out of reach") {
    BaselineInput in = carried_box();
    for (int64_t t = 0; t < in.poses.dim(0); ++t) in.poses.at(t, 1, 3) += float(3.0 * double(t) / 127);
    check_refused(in, "out of reach");
  }
  SUBCASE("an object that never moves, without contacts") {
    BaselineInput in = carried_box();
    for (int64_t t = 1; t < in.poses.dim(0); ++t)
      for (int k = 0; k < 16; ++k) in.poses.data()[t * 16 + k] = in.poses.data()[k];
    check_refused(in, "never leaves its rest");
  }
  SUBCASE("a person who never holds it") {
    BaselineInput in = carried_box();
    const int64_t T = in.poses.dim(0);
    in.contact_points = Tensor({T, 2, 2, 3});
    in.contact_valid = Tensor({T, 2, 2});
    for (int64_t t = 40; t < 90; ++t) in.contact_valid.at(t, 0, 0) = in.contact_valid.at(t, 0, 1) = 1.f;
    check_refused(in, "person 1 never holds");
  }
  SUBCASE("contacts of another length") {
    BaselineInput in = carried_box();
    in.contact_points = Tensor({10, 2, 2, 3});
    in.contact_valid = Tensor({10, 2, 2});
    check_refused(in, "T = 128");
  }
  SUBCASE("a mesh with no graspable side: a thin plate") {
    BaselineInput in = carried_box();
    in.mesh = geometry::box_mesh({0.9, 0.004, 0.7});
    const Sequence q = baseline_sequence(body::default_body_model(), in, 1);
    CHECK_MESSAGE(q.rejected.find("no graspable side") != std::string::npos, q.rejected);
    CHECK(q.quality.rejected.empty());  // not a quality bound: it cannot be made
  }
}
