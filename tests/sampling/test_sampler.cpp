// tests/sampling/test_sampler.cpp — the guided Euler loop: time grid, smoothness schedule, stage hook, Euler
// update and de-normalisation (with a stand-in velocity function, since the network lives in engine/models),
// contact guidance pulling the wrists towards their contact points, seeded noise per sample, and 1 vs 2 threads.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <string>

#include "engine/body/synthetic_body.h"
#include "engine/sampling/sampler.h"
#include "tests/sampling/fixture_arrays.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::sampling;
using features::kFeatureDim;

namespace {

struct Inputs {
  Tensor x0, mean, std, points, valid;
};
Inputs load_inputs() {
  const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
  Inputs r;
  r.x0 = in.read("x0").to_tensor();  // (1, 32, 2, 235)
  r.mean = in.read("global_mean").to_tensor();
  r.std = in.read("global_std").to_tensor();
  r.points = test::read_as(in, "contact_points", {32, 2, 2, 3});
  r.valid = test::read_as(in, "contact_valid", {32, 2, 2});
  return r;
}

// A stand-in network: v = −0.5·x + 0.1·t (linear, so the loop's arithmetic is predictable).
VelocityFn linear_velocity() {
  return [](const Tensor& x, float t, Tensor& v) {
    v = Tensor(x.shape());
    for (int64_t i = 0; i < x.numel(); ++i) v.data()[i] = -0.5f * x.data()[i] + 0.1f * t;
  };
}

// Mean distance of the guided wrists (storage order) to their contact points, over weighted hands.
double mean_wrist_distance(const Tensor& x_normalised, const Inputs& in) {
  Tensor g;
  const ContactTarget target{&in.points, &in.valid, features::HandOrder::Storage};
  // The loss is the weighted mean squared distance; it is what guidance lowers.
  return contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), x_normalised, in.mean, in.std,
                           target, g);
}

}  // namespace

TEST_CASE("sampler: time grid and smoothness schedule of the release") {
  CHECK(flow_time(0, 30) == 0.f);
  CHECK(flow_time(10, 30) == 10.f * static_cast<float>(1.0 / 30));
  SamplerOptions o;
  CHECK(smooth_weight_at(0, o) == 0.0);
  CHECK(smooth_weight_at(27, o) == doctest::Approx(400.0 * 27 / 30));
  CHECK(smooth_weight_at(28, o) == 0.0);
  CHECK(smooth_weight_at(29, o) == 0.0);
}

TEST_CASE("sampler: the loop without guidance is the Euler integration of the velocity, hook at K-2") {
  const Inputs in = load_inputs();
  GuidanceContext ctx;
  ctx.mean = &in.mean;
  ctx.std = &in.std;
  SamplerOptions o;
  o.contact_weight = 0.f;
  o.smooth_weight = 0.f;
  o.record_steps = true;
  int hook_calls = 0, hook_k = -1;
  const SampleResult r = guided_sample(linear_velocity(), in.x0, ctx, o, [&](const StageInput& s, Tensor&) {
    ++hook_calls;
    hook_k = s.step;
    StageResult res;
    res.log.push_back("test hook");
    return res;
  });
  CHECK(hook_calls == 1);
  CHECK(hook_k == 28);
  REQUIRE(r.x_steps.size() == 31);
  REQUIRE(r.v_steps.size() == 30);
  // Independent double integration of the same ODE for one element.
  const int64_t i = 1234;
  double x = in.x0.data()[i];
  for (int k = 0; k < 30; ++k) x += (-0.5 * x + 0.1 * (k / 30.0)) / 30.0;
  CHECK(r.final_normalised.data()[i] == doctest::Approx(x).epsilon(1e-5));
  CHECK(r.out.data()[i] ==
        doctest::Approx(x * in.std.data()[i % kFeatureDim] + in.mean.data()[i % kFeatureDim]).epsilon(1e-5));
  // The default hook is the identity and says so.
  const SampleResult d = guided_sample(linear_velocity(), in.x0, ctx, o);
  REQUIRE(d.log.size() == 1);
  CHECK(d.log[0].find("identity") != std::string::npos);
  CHECK(test::compare(d.out, r.out).max_abs_diff == 0.0);
}

TEST_CASE("sampler: smoothness is applied for 0 < k < K-2 only and contact guidance at every step") {
  const Inputs in = load_inputs();
  GuidanceContext ctx{
      &body::default_body_model(), &body::default_halpe_plan(), &in.mean, &in.std, &in.points, &in.valid, {}};
  SamplerOptions o;
  o.steps = 6;
  o.record_steps = true;
  const SampleResult r = guided_sample(linear_velocity(), in.x0, ctx, o);
  REQUIRE(r.smooth_grads.size() == 6);
  CHECK(r.smooth_grads[0].empty());
  CHECK_FALSE(r.smooth_grads[1].empty());
  CHECK_FALSE(r.smooth_grads[3].empty());
  CHECK(r.smooth_grads[4].empty());
  CHECK(r.smooth_grads[5].empty());
  for (const Tensor& g : r.contact_grads) CHECK_FALSE(g.empty());
  // x_{k+1} = x_k + (v − 200·g_c − w·g_s)·dt at step 1, recomputed here from the recorded parts.
  const float w = static_cast<float>(smooth_weight_at(1, o)), dt = static_cast<float>(1.0 / 6);
  const int64_t i = 777;
  const float v = r.v_steps[1].data()[i] - 200.f * r.contact_grads[1].data()[i] - w * r.smooth_grads[1].data()[i];
  CHECK(r.x_steps[2].data()[i] == r.x_steps[1].data()[i] + v * dt);
}

TEST_CASE("sampler: contact guidance brings the wrists closer to their contact points") {
  const Inputs in = load_inputs();
  const VelocityFn zero = [](const Tensor& x, float, Tensor& v) { v = Tensor(x.shape()); };
  GuidanceContext ctx{
      &body::default_body_model(), &body::default_halpe_plan(), &in.mean, &in.std, &in.points, &in.valid, {}};
  SamplerOptions on;
  on.steps = 10;
  SamplerOptions off = on;
  off.contact_weight = 0.f;
  const SampleResult a = guided_sample(zero, in.x0, ctx, on);
  const SampleResult b = guided_sample(zero, in.x0, ctx, off);
  const double d_on = mean_wrist_distance(a.final_normalised, in), d_off = mean_wrist_distance(b.final_normalised, in);
  const std::string report =
      "weighted squared wrist distance: guidance on " + std::to_string(d_on) + ", off " + std::to_string(d_off);
  MESSAGE(report);
  CHECK(d_on < 0.5 * d_off);
}

TEST_CASE("sampler: seeded noise per sample and identical bits with 1 and 2 threads") {
  const Tensor batch = make_noise(7, 3, 4), alone = make_noise(7, 1, 4);
  const int64_t per = 4 * 2 * kFeatureDim;
  CHECK(test::compare(batch.data(), alone.data(), per).max_abs_diff == 0.0);
  CHECK(batch.data()[per] != batch.data()[0]);
  const Inputs in = load_inputs();
  GuidanceContext ctx{
      &body::default_body_model(), &body::default_halpe_plan(), &in.mean, &in.std, &in.points, &in.valid, {}};
  SamplerOptions o;
  o.steps = 4;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const SampleResult r1 = guided_sample(linear_velocity(), in.x0, ctx, o);
  omp_set_num_threads(2);
  const SampleResult r2 = guided_sample(linear_velocity(), in.x0, ctx, o);
  omp_set_num_threads(threads);
  CHECK(test::compare(r1.out, r2.out).max_abs_diff == 0.0);
}

TEST_CASE("sampler: smoothness covers every frame pair (the release), invalid frames only with mask_padded_frames") {
  const Inputs in = load_inputs();  // 32 frames
  GuidanceContext ctx;
  ctx.mean = &in.mean;
  ctx.std = &in.std;
  ctx.frame_valid.assign(32, 1);
  for (int64_t t = 24; t < 32; ++t) ctx.frame_valid[size_t(t)] = 0;  // frames 24..31: padding
  SamplerOptions o;
  o.steps = 6;
  o.contact_weight = 0.f;
  o.record_steps = true;
  const SampleResult release = guided_sample(linear_velocity(), in.x0, ctx, o);
  o.mask_padded_frames = true;
  const SampleResult masked = guided_sample(linear_velocity(), in.x0, ctx, o);
  REQUIRE_FALSE(release.smooth_grads[1].empty());
  REQUIRE_FALSE(masked.smooth_grads[1].empty());
  // max |g| over the frames [t0, t1) of the step-1 smoothness gradient (S = 1, layout (T, 2, 235))
  const auto peak = [](const Tensor& g, int64_t t0, int64_t t1) {
    double m = 0;
    for (int64_t i = t0 * 2 * kFeatureDim; i < t1 * 2 * kFeatureDim; ++i)
      m = std::max(m, double(std::fabs(g.data()[i])));
    return m;
  };
  CHECK(peak(release.smooth_grads[1], 25, 32) > 0.0);  // the padding is smoothed, as the release does
  CHECK(peak(masked.smooth_grads[1], 24, 32) == 0.0);  // pairs touching frames ≥ 24 are left out
  CHECK(peak(masked.smooth_grads[1], 0, 23) > 0.0);
  // Masking changes the denominator too (31 pairs against 23), so the real frames' gradient differs.
  CHECK(release.smooth_grads[1].data()[10 * 2 * kFeatureDim] != masked.smooth_grads[1].data()[10 * 2 * kFeatureDim]);
  // The empty frame mask is every pair: the same bits as the release run.
  ctx.frame_valid.clear();
  o.mask_padded_frames = true;
  const SampleResult all = guided_sample(linear_velocity(), in.x0, ctx, o);
  CHECK(test::compare(all.out, release.out).max_abs_diff == 0.0);
}
