// tests/body/test_body_parity.cpp — the body forward and its gradients against PyTorch (fixtures written by
// tools/reference/fixtures_body.py from tools/reference/lbs_reference.py). Tolerances: float32 forward
// ≤ 1e-5·max|ref|, gradients ≤ 1e-4·max|ref|.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "engine/body/body_model.h"
#include "engine/body/rotations.h"
#include "engine/body/synthetic_body.h"
#include "tests/test_support.h"

using namespace stacom;
using namespace stacom::body;

namespace {

struct ParityResult {
  Tensor joints, keypoints, verts, dd6, dbetas, dtransl;
};

// loss = Σ rj·joints + Σ rk·keypoints + Σ rv·verts, as the fixture defines it. `release` chains
// 6D → matrix → axis-angle → batch_rodrigues before the body, as the release's guidance does.
ParityResult run(const BodyModel& m, const KeypointPlan& plan, const wf::NpzReader& z, bool release) {
  const Tensor d6 = z.read("d6").to_tensor(), betas = z.read("betas").to_tensor(),
               transl = z.read("transl").to_tensor();
  const Tensor rj = z.read("rj").to_tensor(), rk = z.read("rk").to_tensor(), rv = z.read("rv").to_tensor();
  Tape tape;
  Var x = tape.input(d6, true), b = tape.input(betas, true), t = tape.input(transl, true);
  Var R = rot6d_to_matrix(tape, x);
  if (release) R = axis_angle_to_matrix(tape, matrix_to_axis_angle(tape, R));
  const BodyVars out = body_forward(tape, m, R, b, t, {true, &plan});
  Var loss = tape.record(Tensor({1}), {out.joints, out.keypoints, out.vertices}, [&, out](Tape& tp, const Tensor& dy) {
    const std::pair<Var, const Tensor*> terms[] = {{out.joints, &rj}, {out.keypoints, &rk}, {out.vertices, &rv}};
    for (const auto& [v, r] : terms) {
      Tensor* g = tp.grad_for(v);
      for (int64_t i = 0; i < g->numel(); ++i) g->data()[i] += dy.data()[0] * r->data()[i];
    }
  });
  tape.backward(loss);
  return {tape.value(out.joints).clone(),
          tape.value(out.keypoints).clone(),
          tape.value(out.vertices).clone(),
          tape.grad(x).clone(),
          tape.grad(b).clone(),
          tape.grad(t).clone()};
}

void check_against(const ParityResult& r, const wf::NpzReader& z, const std::string& mode) {
  const std::pair<const Tensor*, const char*> forward[] = {
      {&r.joints, "_joints"}, {&r.keypoints, "_keypoints"}, {&r.verts, "_verts"}};
  for (const auto& [t, key] : forward) {
    const test::DiffReport d = test::compare(*t, z.read(mode + key).to_tensor());
    if (std::getenv("STACOM_BODY_REPORT")) MESSAGE(mode << std::string(key) << " " << d.str());
    CHECK_MESSAGE(d.relative() <= 1e-5, mode << std::string(key) << " " << d.str());
  }
  const std::pair<const Tensor*, const char*> grads[] = {
      {&r.dd6, "_dd6"}, {&r.dbetas, "_dbetas"}, {&r.dtransl, "_dtransl"}};
  for (const auto& [t, key] : grads) {
    const test::DiffReport d = test::compare(*t, z.read(mode + key).to_tensor());
    if (std::getenv("STACOM_BODY_REPORT")) MESSAGE(mode << std::string(key) << " " << d.str());
    CHECK_MESSAGE(d.relative() <= 1e-4, mode << std::string(key) << " " << d.str());
  }
}

}  // namespace

TEST_CASE("body parity with torch: random SMPL-X-format model written by numpy (posedirs, hand means)") {
  const std::string model_path = test::fixture_path("body/random_model.npz");
  const std::string parity_path = test::fixture_path("body/random_parity.npz");
  REQUIRE_MESSAGE(std::filesystem::exists(parity_path), "missing fixture; run tools/reference/make_fixtures.py");
  const BodyModel m = load_body_model(model_path);  // float64 arrays, kintree root 4294967295
  CHECK_FALSE(m.posedirs_all_zero);
  CHECK(m.hands_mean.size() == 90);
  const wf::NpzReader z(parity_path);
  const Tensor reg = z.read("regressor").to_tensor();
  const KeypointPlan plan = make_keypoint_plan(
      m, SparseRows::from_dense(reg.data(), static_cast<int>(reg.dim(0)), static_cast<int>(reg.dim(1))));
  check_against(run(m, plan, z, false), z, "matrix");
  check_against(run(m, plan, z, true), z, "release");
}

TEST_CASE("body parity with torch: the synthetic body and its Halpe regressor") {
  const std::string parity_path = test::fixture_path("body/synthetic_parity.npz");
  REQUIRE_MESSAGE(std::filesystem::exists(parity_path), "missing fixture; see tools/reference/fixtures_body.py");
  const wf::NpzReader z(parity_path);
  const BodyModel& m = default_body_model();
  // The fixture must have been made from the current generator.
  const std::vector<float> fp = z.read("fingerprint").to_float32();
  double vt = 0, w = 0, sd = 0;
  for (float x : m.v_template) vt += x;
  for (float x : m.weights) w += x;
  const SyntheticBody body = make_synthetic_body();
  for (float x : body.arrays.at("shapedirs").to_float32()) sd += std::fabs(x);
  REQUIRE_MESSAGE(std::fabs(fp[0] - vt) < 1e-3 * std::max(1.0, std::fabs(vt)),
                  "synthetic_parity.npz is stale: regenerate it (tools/reference/fixtures_body.py)");
  REQUIRE(std::fabs(fp[1] - w) < 1e-3 * w);
  REQUIRE(std::fabs(fp[2] - sd) < 1e-3 * sd);
  // The fixture's regressor is the synthetic Halpe regressor.
  const Tensor reg = z.read("regressor").to_tensor();
  CHECK(SparseRows::from_dense(reg.data(), 26, m.num_vertices).col == default_halpe_plan().regressor.col);
  check_against(run(m, default_halpe_plan(), z, false), z, "matrix");
  check_against(run(m, default_halpe_plan(), z, true), z, "release");
}
