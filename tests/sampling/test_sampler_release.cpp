// tests/sampling/test_sampler_release.cpp — the complete 30-step guided runs of the REDUCED velocity network
// (test weights, seed 1) against the PyTorch reference sampler (tools/reference/release_models.guided_sample):
// smoothness only (sampler_smooth_reduced.npz) and contact + smoothness on the synthetic body
// (sampler_reduced.npz). The tolerance: final output within 1e-3·max|ref|.
#include <doctest/doctest.h>

#include <string>

#include "engine/body/synthetic_body.h"
#include "engine/models/test_models.h"
#include "engine/sampling/sampler.h"
#include "tests/sampling/fixture_arrays.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::sampling;

namespace {

struct ReleaseRun {
  SampleResult result;
  Tensor v_step0;
};

ReleaseRun run_reduced(bool with_contact) {
  const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
  const Tensor x0 = in.read("x0").to_tensor();  // (1, 32, 2, 235)
  const Tensor mean = in.read("global_mean").to_tensor(), std = in.read("global_std").to_tensor();
  const Tensor pose = test::read_as(in, "obj_pose", {32, 4, 4});
  const Tensor bps = in.read("obj_bps").to_tensor().reshape({1024});
  const Tensor points = test::read_as(in, "contact_points", {32, 2, 2, 3});
  const Tensor valid = test::read_as(in, "contact_valid", {32, 2, 2});
  const Tensor normals = test::read_as(in, "contact_normals", {32, 2, 2, 3});
  const models::VelocityTransformer net = models::make_test_velocity(models::VelocityConfig::reduced(), 1, mean, std);
  const models::VelocityTransformer::Window window = net.condition(pose, bps, points, valid, normals);
  Arena scratch;
  const VelocityFn velocity = [&](const Tensor& x, float t, Tensor& v) { net.velocity(window, x, t, v, scratch); };
  GuidanceContext ctx{with_contact ? &body::default_body_model() : nullptr,
                      with_contact ? &body::default_halpe_plan() : nullptr,
                      &mean,
                      &std,
                      &points,
                      &valid,
                      {}};
  SamplerOptions o;
  o.contact_weight = with_contact ? 200.f : 0.f;
  o.record_steps = true;
  ReleaseRun r;
  r.result = guided_sample(velocity, x0, ctx, o);
  r.v_step0 = r.result.v_steps[0];
  return r;
}

using test::check_close;

}  // namespace

TEST_CASE("sampler vs torch: 30 guided steps, smoothness only (sampler_smooth_reduced.npz)") {
  const wf::NpzReader z(test::fixture_path("release/sampler_smooth_reduced.npz"));
  const ReleaseRun r = run_reduced(false);
  check_close(r.v_step0, z.read("v_step0").to_tensor(), 1e-3, "v_step0");
  check_close(r.result.x_steps[1], z.read("x_step1").to_tensor(), 1e-3, "x_step1");
  check_close(r.result.out, z.read("out").to_tensor(), 1e-3, "out");
}

TEST_CASE("sampler vs torch: 30 guided steps, contact + smoothness on the synthetic body (sampler_reduced.npz)") {
  const wf::NpzReader z(test::fixture_path("release/sampler_reduced.npz"));
  const ReleaseRun r = run_reduced(true);
  check_close(r.v_step0, z.read("v_step0").to_tensor(), 1e-3, "v_step0");
  check_close(r.result.contact_grads[0], z.read("contact_grad_step0").to_tensor(), 1e-3, "contact_grad_step0");
  check_close(r.result.x_steps[1], z.read("x_step1").to_tensor(), 1e-3, "x_step1");
  check_close(r.result.out, z.read("out").to_tensor(), 1e-3, "out");
}
