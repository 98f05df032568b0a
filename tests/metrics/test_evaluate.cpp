// tests/metrics/test_evaluate.cpp — evaluate() on whole motions of the synthetic body whose metrics are known
// by construction (persons standing or sliding at a known speed, batches offset by a known vector, planned
// contacts at known distances), padded frames that would change every metric if they were read, the skip
// reasons, and the release's demo contacts (../shared/data/stacom_test01/gt_contact.npz, skipped when absent).
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "engine/geometry/mesh.h"
#include "engine/metrics/evaluate.h"
#include "tests/metrics/metric_cases.h"
#include "tests/test_support.h"

using namespace stacom;
using namespace stacom::metrics;

namespace {

constexpr int64_t kT = 10;

float* transl_of(output::MotionFile& m, int64_t s, int64_t p, int64_t t) {
  return &m.transl[size_t(((s * 2 + p) * m.frames + t) * 3)];
}

// Sample 0: person 0 slides along +X at 1 m/s with its feet on the floor, person 1 stands still. Sample 1 is
// sample 0 moved by (0.3, 0, 0.4). Person 0's left hand plans a contact on frames 0..9 of sample 0: on one of
// its own vertices for frames 0..4 (drift 0), 30 cm beyond its outermost vertex (+X) for frames 5..9 (drift 0.3).
output::MotionFile sliding_batch() {
  output::MotionFile m = test::standing_motion(2, kT);
  for (int64_t t = 0; t < kT; ++t) {
    transl_of(m, 0, 0, t)[0] += float(double(t) / 30.0);
    for (int64_t p = 0; p < 2; ++p) {
      transl_of(m, 1, p, t)[0] = transl_of(m, 0, p, t)[0] + 0.3f;
      transl_of(m, 1, p, t)[2] = transl_of(m, 0, p, t)[2] + 0.4f;
    }
  }
  test::fill_joints(m);
  const PosedSample posed = pose_sample(body::default_body_model(), m, 0);
  const std::vector<int32_t> left = vertices_of_joints(body::default_body_model(), hand_joints(0));
  for (int64_t t = 0; t < kT; ++t) {
    const float* body = posed.vertices.data() + (t * 2 + 0) * posed.vertices_per_body * 3;
    int32_t outer = left[0];
    for (int32_t v : left)
      if (body[v * 3] > body[outer * 3]) outer = v;
    const int32_t v = t < 5 ? left[left.size() / 2] : outer;
    const int64_t e = ((0 * kT + t) * 2 + 0) * 2 + 0;  // (s, t, p, h)
    m.contact_valid[size_t(e)] = 1.f;
    for (int k = 0; k < 3; ++k) m.contact_points[size_t(e * 3 + k)] = body[v * 3 + k] + (t < 5 || k ? 0.f : 0.3f);
  }
  return m;
}

// The motion with `extra` padded frames appended: valid 0, and contents chosen to change the metrics if read:
// the bodies (rest pose) slide on the floor at 15 m/s, planned contacts lie 50 m away, the joints are garbage,
// and the object pose alternates between the release's all-zero padding and a box around person 0's pelvis.
output::MotionFile padded(const output::MotionFile& m, int64_t extra) {
  output::MotionFile out = output::MotionFile::zeros(m.samples, m.frames + extra);
  const int64_t T = m.frames, U = out.frames;
  out.betas = m.betas;
  for (int64_t s = 0; s < m.samples; ++s)
    for (int64_t p = 0; p < 2; ++p)
      for (int64_t t = 0; t < U; ++t) {
        const int64_t src = (s * 2 + p) * T + std::min(t, T - 1), dst = (s * 2 + p) * U + t;
        if (t < T) {
          std::copy_n(&m.global_orient[size_t(src * 3)], 3, &out.global_orient[size_t(dst * 3)]);
          std::copy_n(&m.body_pose[size_t(src * 63)], 63, &out.body_pose[size_t(dst * 63)]);
        }
        for (int k = 0; k < 3; ++k)
          out.transl[size_t(dst * 3 + k)] =
              m.transl[size_t(src * 3 + k)] + (t >= T && k == 0 ? 0.5f * float(t - T + 1) : 0.f);
        for (int k = 0; k < 55 * 3; ++k)
          out.joints[size_t(dst * 165 + k)] =
              t < T ? m.joints[size_t(src * 165 + k)] : float(0.37 * double(t + k) - 2.0);
      }
  for (int64_t s = 0; s < m.samples; ++s)
    for (int64_t t = 0; t < U; ++t)
      for (int64_t k = 0; k < 4; ++k) {
        const int64_t e = (s * U + t) * 4 + k;
        out.contact_valid[size_t(e)] = t < T ? m.contact_valid[size_t((s * T + t) * 4 + k)] : 1.f;
        for (int c = 0; c < 3; ++c)
          out.contact_points[size_t(e * 3 + c)] =
              t < T ? m.contact_points[size_t(((s * T + t) * 4 + k) * 3 + c)] : 50.f;
      }
  for (int64_t t = 0; t < U; ++t) {
    out.valid[size_t(t)] = t < T ? m.valid[size_t(t)] : 0;
    float* pose = &out.object_poses[size_t(t * 16)];
    if (t < T) {
      std::copy_n(&m.object_poses[size_t(t * 16)], 16, pose);
    } else if (t % 2 == 0) {  // the box (centre y = 0.6 in its frame) on person 0's pelvis (0.35 m below transl)
      const float* tr = &out.transl[size_t((0 * U + t) * 3)];
      const std::array<float, 16> moved = test::pose_about_y(0, {tr[0], tr[1] - 0.35 - 0.6, tr[2]});
      std::copy(moved.begin(), moved.end(), pose);
    }
  }
  return out;
}

// The generated batch's sample 0 as a one-sample ground truth with contacts on frames 2..6 of person 1's right hand.
output::MotionFile truth_of(const output::MotionFile& g) {
  output::MotionFile t = output::MotionFile::zeros(1, g.frames);
  const int64_t per_sample_p = 2 * g.frames;  // (P, T) rows of sample 0
  t.global_orient.assign(g.global_orient.begin(), g.global_orient.begin() + per_sample_p * 3);
  t.body_pose.assign(g.body_pose.begin(), g.body_pose.begin() + per_sample_p * 63);
  t.transl.assign(g.transl.begin(), g.transl.begin() + per_sample_p * 3);
  t.joints.assign(g.joints.begin(), g.joints.begin() + per_sample_p * 55 * 3);
  t.betas.assign(g.betas.begin(), g.betas.begin() + 20);
  t.object_poses = g.object_poses;
  t.valid = g.valid;
  for (int64_t f = 2; f <= 6; ++f) t.contact_valid[size_t((f * 2 + 1) * 2 + 1)] = 1.f;
  return t;
}

const geometry::TriMesh& small_box() {
  static const geometry::TriMesh box = test::box_mesh({-0.2, 0.4, -0.2}, {0.2, 0.8, 0.2});
  return box;
}

double value(const EvalReport& r, const std::string& key) {
  const MetricValue* v = r.find(key);
  REQUIRE_MESSAGE(v != nullptr, key);
  return v->value;
}

bool skipped(const EvalReport& r, const std::string& metric) {
  for (const SkippedMetric& s : r.skipped)
    if (s.metric == metric) return true;
  return false;
}

}  // namespace

TEST_CASE("evaluate: foot sliding, diversity, hand drift, contact and IDF of a constructed batch") {
  const output::MotionFile g = sliding_batch();
  const output::MotionFile truth = truth_of(g);
  EvalInputs in;
  in.generated = &g;
  in.truth = &truth;
  in.object = &small_box();
  in.body = &body::default_body_model();
  const EvalReport r = evaluate(in);
  CHECK(r.samples == 2);
  CHECK(r.compared_frames == kT);
  CHECK(r.notes.empty());
  // Person 0 slides at 1 m/s, person 1 stands: as many planted frame-feet each, so the pooled mean is 0.5 m/s.
  CHECK(value(r, "foot_sliding") == doctest::Approx(0.5).epsilon(1e-4));
  // Sample 1 is sample 0 moved by (0.3, 0, 0.4): every joint 0.5 m away.
  CHECK(value(r, "diversity") == doctest::Approx(0.5).epsilon(1e-5));
  // Planned contacts: 5 frames at drift 0, 5 at 0.3 m.
  CHECK(value(r, "hand_drift") == doctest::Approx(0.15).epsilon(1e-5));
  // Nobody is near the box (persons at x = ±1.5 m): no predicted contact, 5 ground-truth contacts missed.
  CHECK(r.contact.total() == 2 * kT * 4);
  CHECK(r.contact.false_negative == 2 * 5);  // per sample
  CHECK(r.contact.true_positive == 0);
  CHECK(value(r, "contact_accuracy") == doctest::Approx(1.0 - 10.0 / 80.0));
  CHECK(std::isnan(value(r, "contact_precision")));
  CHECK(value(r, "contact_recall") == 0.0);
  CHECK(std::isnan(value(r, "penetration_depth")));
  CHECK(value(r, "penetration_deep_frames") == 0.0);
  // IDF: sample 0 equals the ground truth, sample 1 is moved: the mean is half of sample 1's error (> 0).
  CHECK(value(r, "idf") > 0.01);
  CHECK(skipped(r, "fid"));
  CHECK_FALSE(skipped(r, "idf"));

  // The ground truth against itself: IDF 0.
  EvalInputs self = in;
  self.generated = &truth;
  const EvalReport same = evaluate(self);
  CHECK(value(same, "idf") == 0.0);
  CHECK(skipped(same, "diversity"));
}

TEST_CASE("evaluate: padded (invalid) frames stay out of every metric") {
  const output::MotionFile g = sliding_batch();
  const output::MotionFile truth = truth_of(g);
  const output::MotionFile g_padded = padded(g, 6), truth_padded = padded(truth, 6);
  EvalInputs in;
  in.object = &small_box();
  in.body = &body::default_body_model();
  in.generated = &g;
  in.truth = &truth;
  const EvalReport plain = evaluate(in);
  in.generated = &g_padded;
  in.truth = &truth_padded;
  const EvalReport with_padding = evaluate(in);
  CHECK(with_padding.frames == kT + 6);
  CHECK(with_padding.valid_frames == kT);
  CHECK(with_padding.compared_frames == kT);
  REQUIRE(plain.values.size() == with_padding.values.size());
  for (size_t i = 0; i < plain.values.size(); ++i) {
    CAPTURE(plain.values[i].key);
    const double a = plain.values[i].value, b = with_padding.values[i].value;
    CHECK(plain.values[i].key == with_padding.values[i].key);
    if (std::isnan(a))
      CHECK(std::isnan(b));
    else
      CHECK(b == doctest::Approx(a).epsilon(1e-12));
  }
  CHECK(with_padding.penetration.vertices_seen == plain.penetration.vertices_seen);
  // The padding really would have mattered: the same garbage frames marked valid move the metrics.
  output::MotionFile g_garbage = g_padded;
  std::fill(g_garbage.valid.begin(), g_garbage.valid.end(), uint8_t(1));
  in.generated = &g_garbage;
  in.truth = nullptr;
  const EvalReport garbage = evaluate(in);
  CHECK(value(garbage, "foot_sliding") > value(plain, "foot_sliding") + 1.0);
  CHECK(value(garbage, "hand_drift") > value(plain, "hand_drift") + 1.0);
  CHECK(value(garbage, "penetration_deep_frames") > 0.0);
  CHECK(value(plain, "penetration_deep_frames") == 0.0);
}

TEST_CASE("evaluate: missing inputs are skipped with their reason, and notes say what looks wrong") {
  output::MotionFile g = test::standing_motion(1, 4);
  test::fill_joints(g);
  EvalInputs in;
  in.generated = &g;
  in.body = &body::default_body_model();
  const EvalReport r = evaluate(in);
  for (const char* metric : {"contact", "penetration", "idf", "hand_drift", "diversity", "fid"}) {
    CAPTURE(metric);
    CHECK(skipped(r, metric));
  }
  for (const SkippedMetric& s : r.skipped) CHECK_FALSE(s.reason.empty());
  // Standing still on the floor: no sliding at all.
  CHECK(value(r, "foot_sliding") == doctest::Approx(0.0).epsilon(1e-9));
  CHECK(r.find("contact_accuracy") == nullptr);
  CHECK(r.notes.empty());

  // Joints that do not match the body model (another model made the file): a note says so.
  output::MotionFile other = g;
  for (float& x : other.joints) x += 0.05f;
  in.generated = &other;
  const EvalReport noted = evaluate(in);
  REQUIRE(noted.notes.size() == 1);
  CHECK(noted.notes[0].find("--body-model") != std::string::npos);

  // A ground truth of another length: compared over the common frames, with a note.
  output::MotionFile longer = test::standing_motion(1, 7);
  test::fill_joints(longer);
  in.generated = &g;
  in.truth = &longer;
  in.object = &small_box();
  const EvalReport common = evaluate(in);
  CHECK(common.compared_frames == 4);
  REQUIRE(common.notes.size() == 1);
  CHECK(common.notes[0].find("frames 0..3 are compared") != std::string::npos);
  CHECK(value(common, "idf") == 0.0);
  in.body = nullptr;
  CHECK_THROWS_AS(evaluate(in), std::invalid_argument);
}

TEST_CASE("evaluate against the release's gt_contact.npz: a left hand put on each ground-truth contact point") {
  const auto contact_path = test::shared_data("stacom_test01/gt_contact.npz");
  const auto mesh_path = test::shared_data("stacom_test01/box001.obj");
  const auto traj_path = test::shared_data("stacom_test01/trajectory.npy");
  if (!contact_path || !mesh_path || !traj_path) return;
  const ContactLabels labels = read_gt_contact_npz(*contact_path);
  REQUIRE(labels.frames == 156);
  CHECK(looks_like_gt_contact_npz(*contact_path));
  const geometry::TriMesh mesh = geometry::load_mesh(*mesh_path).mesh;
  const wf::NpyArray traj = wf::read_npy(*traj_path);
  REQUIRE(traj.numel() == labels.frames * 16);

  // Person 0 stands (rest pose) with its left hand's centroid on the ground-truth contact point of (person 0,
  // left) in the frames where that hand is in contact, 20 m away otherwise; person 1 is always 20 m away.
  const body::BodyModel& model = body::default_body_model();
  const std::vector<int32_t> left = vertices_of_joints(model, hand_joints(0));
  double centroid[3] = {0, 0, 0};
  for (int32_t v : left)
    for (int k = 0; k < 3; ++k) centroid[k] += model.v_template[size_t(v) * 3 + k] / double(left.size());
  const int64_t T = labels.frames;
  output::MotionFile g = output::MotionFile::zeros(1, T);
  g.object_poses = traj.to_float32();
  int64_t left_contacts = 0, all_contacts = 0;
  for (int64_t t = 0; t < T; ++t) {
    const bool on = labels.valid[size_t((t * 2 + 0) * 2 + 0)] != 0;
    left_contacts += on;
    for (int k = 0; k < 4; ++k) all_contacts += labels.valid[size_t(t * 4 + k)];
    float* t0 = &g.transl[size_t((0 * T + t) * 3)];
    float* t1 = &g.transl[size_t((1 * T + t) * 3)];
    for (int k = 0; k < 3; ++k) {
      t0[k] = on ? float(labels.points[size_t(((t * 2 + 0) * 2 + 0) * 3 + k)] - centroid[k]) : (k == 0 ? 20.f : 0.f);
      t1[k] = k == 0 ? -20.f : 0.f;
    }
  }
  test::fill_joints(g);
  EvalInputs in;
  in.generated = &g;
  in.truth_contacts = &labels;
  in.object = &mesh;
  in.body = &model;
  const EvalReport r = evaluate(in);
  CHECK(r.compared_frames == T);
  CHECK(r.contact.true_positive == left_contacts);
  CHECK(r.contact.false_positive == 0);
  CHECK(r.contact.false_negative == all_contacts - left_contacts);
  CHECK(r.contact.true_negative == T * 4 - all_contacts);
  CHECK(value(r, "contact_precision") == 1.0);
  CHECK(value(r, "contact_recall") == doctest::Approx(double(left_contacts) / double(all_contacts)));
  CHECK(skipped(r, "idf"));  // gt_contact.npz has no bodies
  for (const SkippedMetric& s : r.skipped)
    if (s.metric == "idf") CHECK(s.reason.find("contacts only") != std::string::npos);
}
