// tests/metrics/test_motion_features.cpp — the learned motion feature extractor (engine/metrics/motion_features.h)
// against PyTorch (tools/reference/fixtures_motion_features.py: the canonical input and the 64-d feature of a
// seeded random network), through a motion.npz's valid frames, and the embedded default's FID on real data sets.
#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/metrics/evaluate.h"
#include "engine/metrics/motion_features.h"
#include "engine/models/default_models.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::metrics;

namespace {

std::vector<double> fixture(const char* name) {
  return wf::read_npy(test::fixture_path(std::string("motion_features/") + name)).to_float64();
}

// A motion file of one sample whose body joints 0..21 are `joints` (T, 2, 22, 3) on the valid frames; `pad`
// invalid frames of garbage are put first.
output::MotionFile motion_of(const std::vector<double>& joints, int64_t frames, int64_t pad) {
  output::MotionFile m = output::MotionFile::zeros(1, frames + pad);
  const int64_t T = frames + pad, J = output::kMotionJoints;
  for (int64_t t = 0; t < T; ++t) m.valid[size_t(t)] = t >= pad ? 1 : 0;
  for (int64_t t = 0; t < T; ++t)
    for (int p = 0; p < 2; ++p)
      for (int j = 0; j < 22; ++j)
        for (int c = 0; c < 3; ++c)
          m.joints[size_t(((p * T + t) * J + j) * 3 + c)] =
              t < pad ? 1e3f * float(c + 1) : float(joints[size_t((((t - pad) * 2 + p) * 22 + j) * 3 + c)]);
  return m;
}

}  // namespace

TEST_CASE("motion features: the canonical input and the feature equal PyTorch's") {
  const std::vector<double> joints = fixture("joints.npy"), inputs = fixture("inputs.npy"),
                            expected = fixture("features.npy");
  const int64_t T = int64_t(joints.size()) / (2 * 22 * 3);
  REQUIRE(T == 40);
  const std::vector<double> ours = LearnedMotionFeatures::frame_inputs(joints, T);
  REQUIRE(ours.size() == inputs.size());
  double worst = 0;
  for (size_t i = 0; i < ours.size(); ++i) worst = std::max(worst, std::fabs(ours[i] - inputs[i]));
  CHECK(worst < 1e-12);

  const LearnedMotionFeatures net = LearnedMotionFeatures::load(test::fixture_path("motion_features/weights.npz"));
  REQUIRE(net.feature_dim() == 64);
  const std::vector<double> f = net.features_of_inputs(inputs, T);
  double scale = 0, err = 0;
  for (size_t i = 0; i < f.size(); ++i) {
    scale = std::max(scale, std::fabs(expected[i]));
    err = std::max(err, std::fabs(f[i] - expected[i]));
  }
  CHECK(scale > 1e-3);
  CHECK(err < 1e-9 * std::max(1.0, scale));  // both in double on the same float32 weights

  // Through a motion.npz: the invalid frames in front are skipped (joints are stored as float32).
  const std::vector<double> via_file = net.extract(motion_of(joints, T, 5), 0);
  for (size_t i = 0; i < f.size(); ++i) CHECK(via_file[i] == doctest::Approx(f[i]).epsilon(1e-4));
  CHECK_THROWS_AS(net.extract(motion_of(joints, 12, 0), 0), std::invalid_argument);
  CHECK_THROWS_AS(LearnedMotionFeatures::load(test::fixture_path("kernels")), std::exception);
}

TEST_CASE("motion features: the embedded default separates motion from a frozen pose") {
  const LearnedMotionFeatures net =
      LearnedMotionFeatures::load(models::open_default_model(models::DefaultModel::MotionFeatures));
  const std::vector<double> joints = fixture("joints.npy");
  const int64_t T = 40;
  std::vector<double> frozen = joints;
  for (int64_t t = 1; t < T; ++t)
    for (int64_t i = 0; i < 2 * 22 * 3; ++i) frozen[size_t(t * 132 + i)] = joints[size_t(i)];
  const output::MotionFile a = motion_of(joints, T, 0), b = motion_of(frozen, T, 0);
  const std::vector<const output::MotionFile*> moving{&a, &a}, still{&b, &b};
  // Identical sets are at distance 0; a moving and a frozen pair are not.
  CHECK(motion_fid(net, moving, moving) == doctest::Approx(0.0).epsilon(1e-9));
  CHECK(motion_fid(net, moving, still) > 1e-3);

  // Through evaluate(): the generated file pooled with --fid-generated's, against the references.
  EvalInputs in;
  in.generated = &a;
  in.body = &body::default_body_model();
  EvalReport skipped_report = evaluate(in);
  bool skipped = false;
  for (const SkippedMetric& m : skipped_report.skipped) skipped |= m.metric == "fid";
  CHECK(skipped);
  in.features = &net;
  in.fid_generated = {&a};
  in.fid_reference = {&b, &b};
  const EvalReport r = evaluate(in);
  REQUIRE(r.find("fid") != nullptr);
  CHECK(r.find("fid")->value == doctest::Approx(motion_fid(net, moving, still)).epsilon(1e-9));
  CHECK(r.find("fid")->detail.find("2 generated and 2 reference samples") != std::string::npos);
}
