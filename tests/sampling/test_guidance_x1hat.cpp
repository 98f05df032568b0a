// tests/sampling/test_guidance_x1hat.cpp — guidance on the predicted clean sample x̂₁ = x + (1 − t)·f(x) with the
// gradient through the velocity network (GuidanceTarget::PredictedClean), and the sampler defaults from the
// manifest (defaults_for(VelocityConfig)).
//   - parity with torch: guidance_step_reduced.npz smooth_loss_x1hat / smooth_grad_x1hat / v_guided_x1hat
//     (release_models.guidance_step with guidance_target="x1_hat", REDUCED net seed 1, state x0 of
//     sampler_inputs.npz, k = 10 of 30; within 1e-3·max|ref|);
//   - the contact term at x̂₁ against a central difference of L_c(x̂₁(x)) (no torch fixture holds it);
//   - both terms on at once (two pullbacks of one linearisation) equal the terms computed alone;
//   - a short x̂₁-guided run is bitwise the same with 1 and 2 threads;
//   - K and the guidance weights come from a weights file's config.sampler (a manifest that says 10 steps).
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <string>

#include "engine/body/synthetic_body.h"
#include "engine/models/test_models.h"
#include "engine/sampling/sampler.h"
#include "engine/sampling/velocity_vjp.h"
#include "tests/gradient_check.h"
#include "tests/sampling/fixture_arrays.h"
#include "tests/test_support.h"
#include "weights_format/manifest.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::sampling;

namespace {

constexpr int64_t kFrames = 32;  // sampler_inputs.npz
constexpr int kStep = 10;        // guidance_step_reduced.npz: k = 10 of 30

// The reduced network (seed 1) on the sampler window, with both forms of the velocity the sampler takes.
struct ReducedSetup {
  Tensor x0, mean, std, points, valid;
  models::VelocityTransformer net;
  models::VelocityTransformer::Window window;
  Arena scratch;
  VelocityFn velocity;
  GuidanceContext ctx;

  explicit ReducedSetup(bool with_contact) : net(make_net()) {
    const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
    x0 = in.read("x0").to_tensor();  // (1, 32, 2, 235)
    points = test::read_as(in, "contact_points", {kFrames, 2, 2, 3});
    valid = test::read_as(in, "contact_valid", {kFrames, 2, 2});
    window =
        net.condition(test::read_as(in, "obj_pose", {kFrames, 4, 4}), in.read("obj_bps").to_tensor().reshape({1024}),
                      points, valid, test::read_as(in, "contact_normals", {kFrames, 2, 2, 3}));
    velocity = [this](const Tensor& x, float t, Tensor& v) { net.velocity(window, x, t, v, scratch); };
    ctx = GuidanceContext{with_contact ? &body::default_body_model() : nullptr,
                          with_contact ? &body::default_halpe_plan() : nullptr,
                          &mean,
                          &std,
                          &points,
                          &valid,
                          {}};
    ctx.velocity_vjp =
        tape_velocity_vjp([this](Tape& tape, Var x, float t) { return net.velocity_tape(tape, window, x, t); });
  }

 private:
  models::VelocityTransformer make_net() {
    const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
    mean = in.read("global_mean").to_tensor();
    std = in.read("global_std").to_tensor();
    return models::make_test_velocity(models::VelocityConfig::reduced(), 1, mean, std);
  }
};

SamplerOptions x1hat_options(float contact_weight) {
  SamplerOptions o;
  o.contact_weight = contact_weight;
  o.guidance_target = GuidanceTarget::PredictedClean;
  return o;
}

using test::check_close;

}  // namespace

TEST_CASE("x1_hat guidance vs torch: smoothness on x + (1 - t) f(x), gradient through the network (k = 10)") {
  ReducedSetup s(false);
  const wf::NpzReader z(test::fixture_path("release/guidance_step_reduced.npz"));
  Tensor v_net, g_c, g_s;
  const Tensor v = guided_velocity(s.velocity, s.x0, kStep, s.ctx, x1hat_options(0.f), &v_net, &g_c, &g_s);
  CHECK(g_c.empty());  // contact off
  REQUIRE_FALSE(g_s.empty());
  // The loss value at x̂₁ built from the network velocity the step used.
  const float t = flow_time(kStep, 30);
  Tensor x_hat(s.x0.shape());
  for (int64_t i = 0; i < x_hat.numel(); ++i) x_hat.data()[i] = s.x0.data()[i] + (1.f - t) * v_net.data()[i];
  const float loss = smooth_loss_grad<float>(x_hat.data(), 1, kFrames, {}, nullptr);
  const float loss_ref = z.read("smooth_loss_x1hat").to_tensor().data()[0];
  MESSAGE("smooth loss at x1_hat: " << loss << " (torch " << loss_ref << ")");
  CHECK(std::abs(loss - loss_ref) <= 1e-3 * std::abs(loss_ref));
  check_close(g_s, z.read("smooth_grad_x1hat").to_tensor(), 1e-3, "smooth_grad_x1hat");
  check_close(v, z.read("v_guided_x1hat").to_tensor(), 1e-3, "v_guided_x1hat");
  // The gradient through the network is not the gradient at the state: guidance on x_k gives another one.
  Tensor g_state;
  guided_velocity(
      s.velocity, s.x0, kStep, s.ctx,
      [] {
        SamplerOptions o;
        o.contact_weight = 0.f;
        return o;
      }(),
      nullptr, nullptr, &g_state);
  const test::DiffReport d = test::compare(g_state, g_s);
  CHECK(d.max_abs_diff > 0.05 * d.max_abs_ref);
}

TEST_CASE("x1_hat guidance: the contact term agrees with a central difference of L_c(x + (1 - t) f(x))") {
  ReducedSetup s(true);
  Tensor g_c;
  guided_velocity(s.velocity, s.x0, kStep, s.ctx, x1hat_options(200.f), nullptr, &g_c, nullptr);
  REQUIRE_FALSE(g_c.empty());
  // The sampler's contact gradient is masked (features::contact_gradient_mask): probe along a masked direction.
  Tensor u = test::random_tensor(s.x0.shape(), 31);
  apply_contact_mask(u);
  const float t = flow_time(kStep, 30);
  const ContactTarget target{&s.points, &s.valid, features::HandOrder::Storage};
  auto loss_at = [&](float step) {
    Tensor x = s.x0.clone();
    for (int64_t i = 0; i < x.numel(); ++i) x.data()[i] += step * u.data()[i];
    const Tensor v = s.net.velocity(s.window, x, t);
    for (int64_t i = 0; i < x.numel(); ++i) x.data()[i] += (1.f - t) * v.data()[i];  // x̂₁
    Tensor unused;
    return double(
        contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), x, s.mean, s.std, target, unused));
  };
  const float eps = 2e-3f;
  const double numeric = test::central_difference([&](double step) { return loss_at(float(step)); }, eps);
  double analytic = 0;
  for (int64_t i = 0; i < u.numel(); ++i) analytic += double(g_c.data()[i]) * double(u.data()[i]);
  MESSAGE("directional derivative of L_c(x1_hat): sampler " << analytic << ", central difference " << numeric);
  CHECK(std::abs(analytic) > 1e-3);
  CHECK(std::abs(analytic - numeric) <= 1e-2 * std::abs(numeric));
}

TEST_CASE("x1_hat guidance: contact and smoothness together equal each term alone (two pullbacks)") {
  ReducedSetup s(true);
  Tensor v_net, g_c, g_s, g_c_alone, g_s_alone;
  const Tensor v = guided_velocity(s.velocity, s.x0, kStep, s.ctx, x1hat_options(200.f), &v_net, &g_c, &g_s);
  SamplerOptions contact_only = x1hat_options(200.f);
  contact_only.smooth_weight = 0.f;
  guided_velocity(s.velocity, s.x0, kStep, s.ctx, contact_only, nullptr, &g_c_alone, nullptr);
  guided_velocity(s.velocity, s.x0, kStep, s.ctx, x1hat_options(0.f), nullptr, nullptr, &g_s_alone);
  REQUIRE_FALSE(g_c.empty());
  REQUIRE_FALSE(g_s.empty());
  CHECK(std::memcmp(g_c.data(), g_c_alone.data(), sizeof(float) * size_t(g_c.numel())) == 0);
  CHECK(std::memcmp(g_s.data(), g_s_alone.data(), sizeof(float) * size_t(g_s.numel())) == 0);
  const float w_s = static_cast<float>(smooth_weight_at(kStep, SamplerOptions()));
  Tensor expected(v.shape());  // v_net − 200·g_c − w_s·g_s, in the sampler's order
  for (int64_t i = 0; i < v.numel(); ++i)
    expected.data()[i] = (v_net.data()[i] - 200.f * g_c.data()[i]) - w_s * g_s.data()[i];
  CHECK(std::memcmp(v.data(), expected.data(), sizeof(float) * size_t(v.numel())) == 0);
  // Without the network's linearisation the option is refused, not silently turned into x_k guidance.
  GuidanceContext no_vjp = s.ctx;
  no_vjp.velocity_vjp = nullptr;
  CHECK_THROWS_AS(guided_velocity(s.velocity, s.x0, kStep, no_vjp, x1hat_options(200.f)), std::invalid_argument);
}

TEST_CASE("x1_hat guidance: a 6-step guided run is bitwise the same with 1 and 2 threads") {
  ReducedSetup s(true);
  SamplerOptions o = x1hat_options(200.f);
  o.steps = 6;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const SampleResult one = guided_sample(s.velocity, s.x0, s.ctx, o);
  omp_set_num_threads(2);
  const SampleResult two = guided_sample(s.velocity, s.x0, s.ctx, o);
  omp_set_num_threads(saved);
  CHECK(std::memcmp(one.out.data(), two.out.data(), sizeof(float) * size_t(one.out.numel())) == 0);
  // And it is a different run from guidance on x_k.
  SamplerOptions state = o;
  state.guidance_target = GuidanceTarget::State;
  const SampleResult plain = guided_sample(s.velocity, s.x0, s.ctx, state);
  CHECK(test::compare(one.out, plain.out).max_abs_diff > 1e-4);
}

TEST_CASE("sampler defaults from the manifest: config.sampler.steps = 10 gives K = 10") {
  const models::VelocityConfig cfg = models::VelocityConfig::reduced();
  const models::VelocityTransformer net = models::make_test_velocity(cfg, 1);
  wf::NamedArrays arrays;
  for (const auto& spec : models::velocity_tensor_specs(cfg))
    arrays.push_back({spec.name, wf::NpyArray::from_tensor(net.param(spec.name))});
  wf::Manifest m;
  m.architecture = models::kVelocityArchitecture;
  m.config = {{"d_model", cfg.d_model}, {"num_heads", cfg.num_heads}, {"num_layers", cfg.num_layers},
              {"ff_size", cfg.ff_size}, {"cond_dim", cfg.cond_dim},   {"time_fourier_dim", cfg.time_fourier_dim},
              {"bps_dim", cfg.bps_dim}, {"max_len", cfg.max_len}};
  const std::string dir = test::temp_dir("sampler_defaults");
  auto load_with = [&](const nlohmann::json& sampler, const std::string& name) {
    wf::Manifest with = m;
    if (!sampler.is_null()) with.config["sampler"] = sampler;
    const std::string path = dir + "/" + name + ".npz";
    wf::write_weights(path, with, arrays, true);
    return models::VelocityTransformer::load(path);
  };

  // The paper's K = 10, as convert_checkpoint.py's SAMPLER_CONFIG would carry it, with x1_hat guidance.
  const models::VelocityTransformer paper = load_with({{"steps", 10},
                                                       {"integration_strength", 1.0},
                                                       {"contact_guidance", 150.0},
                                                       {"smooth_guidance", 0.0},
                                                       {"guidance_wrt", "x1_hat"},
                                                       {"prior_guidance", 0.5}},
                                                      "paper");
  const SamplerOptions o = defaults_for(paper.config());
  CHECK(o.steps == 10);
  CHECK(o.contact_weight == 150.f);
  CHECK(o.smooth_weight == 0.f);
  CHECK(o.prior_weight == 0.5f);
  CHECK(o.guidance_target == GuidanceTarget::PredictedClean);
  // The sampler runs K = 10 steps with these defaults; the stage hook fires at K − 2 = 8.
  const Tensor mean = Tensor::zeros({235}), std = Tensor::full({235}, 1.f);
  GuidanceContext ctx{nullptr, nullptr, &mean, &std, nullptr, nullptr, {}};
  SamplerOptions run = o;
  run.guidance_target = GuidanceTarget::State;  // no contact here; the loop length is what is tested
  run.record_steps = true;
  int hook_step = -1;
  const SampleResult r = guided_sample([](const Tensor& x, float, Tensor& v) { v = Tensor::full(x.shape(), 0.5f); },
                                       make_noise(3, 1, 8), ctx, run,
                                       [&](const StageInput& s, Tensor&) {
                                         hook_step = s.step;
                                         return StageResult{};
                                       });
  CHECK(r.x_steps.size() == 11);
  CHECK(hook_step == 8);

  // No config.sampler: the release's values.
  const SamplerOptions release = defaults_for(load_with(nullptr, "release").config());
  CHECK(release.steps == 30);
  CHECK(release.contact_weight == 200.f);
  CHECK(release.smooth_weight == 400.f);
  CHECK(release.prior_weight == 0.f);
  CHECK(release.guidance_target == GuidanceTarget::State);
  // A bad value names its field.
  try {
    (void)load_with({{"steps", 0}}, "bad");
    FAIL("a manifest with config.sampler.steps = 0 loaded");
  } catch (const wf::FormatError& e) {
    MESSAGE(std::string(e.what()));
    CHECK(std::string(e.what()).find("config.sampler.steps") != std::string::npos);
  }
  CHECK_THROWS_AS((void)load_with({{"guidance_wrt", "x0"}}, "bad_target"), wf::FormatError);
  CHECK_THROWS_AS((void)load_with({{"prior_guidance", -1.0}}, "bad_prior"), wf::FormatError);
}
