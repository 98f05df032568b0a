// tests/sampling/test_prior_guidance.cpp — the discriminator prior on the sampler state (prior_guidance.h) against
// the PyTorch reference (tools/reference/fixtures_release.py guidance_step_case: REDUCED discriminators seeds 3/4,
// state x0 of sampler_inputs.npz; its ≤ 1e-3·max|ref| on prior_log_d and prior_grad), the backward against central
// differences of the double reference, per-sample gradients, the frame mask, and its wiring into the sampler:
// v = v_network + η·∂L_p/∂x_k (the fixture's relation), η = 0 leaves v unchanged bit for bit, the step raises log D.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "engine/models/test_models.h"
#include "engine/sampling/prior_guidance.h"
#include "engine/sampling/sampler.h"
#include "tests/gradient_check.h"
#include "tests/sampling/fixture_arrays.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::sampling;
using features::kFeatureDim;

namespace {

constexpr uint64_t kBodySeed = 3, kInteractionSeed = 4, kVelocitySeed = 1;  // fixtures_release.py seeds
constexpr int kFixtureStep = 10;                                            // guidance_step_case: k = 10 of 30

struct Setup {
  Tensor x0, mean, std;  // x0 (1, 32, 2, 235) normalised
  models::AMPDiscriminator body = models::make_test_body_disc(models::BodyDiscConfig::reduced(), kBodySeed);
  models::InteractionAMPDiscriminator inter =
      models::make_test_interaction_disc(models::InteractionDiscConfig::reduced(), kInteractionSeed);
  PriorDiscriminators discs() const { return {&body, &inter}; }
};

Setup setup() {
  const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
  Setup s;
  s.x0 = in.read("x0").to_tensor();
  s.mean = in.read("global_mean").to_tensor();
  s.std = in.read("global_std").to_tensor();
  return s;
}

void check_close(const Tensor& ours, const Tensor& ref, double tolerance, const std::string& what) {
  REQUIRE(ours.numel() == ref.numel());
  const test::DiffReport d = test::compare(ours.contiguous().data(), ref.contiguous().data(), ours.numel());
  MESSAGE(what << ": " << d.str());
  CHECK_MESSAGE(d.max_abs_diff <= tolerance * d.max_abs_ref, what << ": " << d.str());
}

std::vector<double> as_double(const Tensor& t) { return std::vector<double>(t.data(), t.data() + t.numel()); }

bool dim_read_by_prior(int64_t dim) {
  return (dim >= 6 && dim < 22 * 6) || (dim >= features::kBetasBegin && dim < features::kHalpeBegin);
}

}  // namespace

TEST_CASE("prior guidance vs torch: log D and its gradient at x0 (guidance_step_reduced.npz), <= 1e-3 max|ref|") {
  const Setup s = setup();
  const wf::NpzReader z(test::fixture_path("release/guidance_step_reduced.npz"));
  Tensor grad;
  std::vector<float> per_sample;
  const float value = prior_log_d_grad(s.discs(), s.x0, s.mean, s.std, {}, &grad, &per_sample);
  const float ref_value = z.read("prior_log_d").to_tensor().at(0);
  MESSAGE("prior log D: ours " << value << ", torch " << ref_value);
  CHECK(std::fabs(value - ref_value) <= 1e-3 * std::fabs(ref_value));
  REQUIRE(per_sample.size() == 1);
  CHECK(per_sample[0] == doctest::Approx(value).epsilon(1e-6));
  check_close(grad, z.read("prior_grad").to_tensor(), 1e-3, "prior_grad");
  // Dims the prior never reads (root 6D, joints 22/23, Halpe) get exactly 0, as torch's autograd gives.
  bool zero_outside = true;
  for (int64_t r = 0; r < grad.numel() / kFeatureDim; ++r)
    for (int64_t d = 0; d < kFeatureDim; ++d)
      if (!dim_read_by_prior(d) && grad.data()[r * kFeatureDim + d] != 0.f) zero_outside = false;
  CHECK(zero_outside);
}

TEST_CASE("prior guidance: backward vs central differences (double reference); fused float vs reference") {
  const Setup s = setup();
  const Tensor x = s.x0.slice(1, 0, 6).contiguous();  // (1, 6, 2, 235): 6 frames keep the double reference fast
  const int64_t T = x.dim(1);
  const std::vector<uint8_t> valid = {1, 1, 0, 1, 1, 1};  // one masked frame: its gradient must vanish
  std::vector<double> xd = as_double(x), grad(xd.size());
  const double value = prior_log_d_grad_ref<double>(s.discs(), xd.data(), 1, T, s.mean, s.std, valid, grad.data());
  double scale = 0;
  for (double g : grad) scale = std::max(scale, std::fabs(g));
  REQUIRE(scale > 0);
  // Probes in joint 1, joint 21, the betas and the transl of both persons, and in frames 0, 2 (masked), 5.
  double worst = 0;
  const double h = 1e-6;
  const auto loss = [&] {
    return prior_log_d_grad_ref<double>(s.discs(), xd.data(), 1, T, s.mean, s.std, valid, nullptr);
  };
  for (int64_t frame : {0, 2, 5})
    for (int64_t person : {0, 1})
      for (int64_t dim : {6, 10, 125, 131, 144, 150, 154, 156}) {
        const size_t i = size_t((frame * 2 + person) * kFeatureDim + dim);
        worst = std::max(worst, std::fabs(test::partial_difference(xd, i, loss, h) - grad[i]));
      }
  MESSAGE("central differences: worst |numeric - analytic| / max|grad| = " << worst / scale);
  CHECK(worst / scale < 1e-6);
  for (int64_t i = 2 * 2 * kFeatureDim; i < 3 * 2 * kFeatureDim; ++i) REQUIRE(grad[size_t(i)] == 0.0);

  Tensor g;
  const float fused = prior_log_d_grad(s.discs(), x, s.mean, s.std, valid, &g);
  CHECK(fused == doctest::Approx(value).epsilon(1e-6));
  const test::DiffReport d = test::compare(as_double(g).data(), grad.data(), g.numel());
  MESSAGE("fused float vs double reference: " << d.str());
  CHECK(d.max_abs_diff <= 1e-5 * d.max_abs_ref);
  // The mask changes the value: the masked frame's log D is left out of the mean.
  CHECK(std::fabs(prior_log_d_grad(s.discs(), x, s.mean, s.std, {}, nullptr) - fused) > 1e-6);
}

TEST_CASE("prior guidance: each sample's gradient is its own; one discriminator alone") {
  const Setup s = setup();
  // Two samples: x0 and a perturbed copy.
  Tensor x2({2, 32, 2, kFeatureDim});
  const Tensor noise = test::random_tensor(s.x0.shape(), 41, -0.3f, 0.3f);
  for (int64_t i = 0; i < s.x0.numel(); ++i) {
    x2.data()[i] = s.x0.data()[i];
    x2.data()[s.x0.numel() + i] = s.x0.data()[i] + noise.data()[i];
  }
  Tensor g1, g2;
  std::vector<float> per_sample;
  const float v1 = prior_log_d_grad(s.discs(), s.x0, s.mean, s.std, {}, &g1);
  const float v2 = prior_log_d_grad(s.discs(), x2, s.mean, s.std, {}, &g2, &per_sample);
  REQUIRE(per_sample.size() == 2);
  CHECK(per_sample[0] == doctest::Approx(v1).epsilon(1e-6));
  CHECK(v2 == doctest::Approx(double(per_sample[0]) + per_sample[1]).epsilon(1e-6));
  CHECK(per_sample[1] != per_sample[0]);  // the perturbed sample scores differently
  // Sample 0 of the pair equals the single run (only the GEMMs' heights differ).
  const test::DiffReport d = test::compare(g2.data(), g1.data(), g1.numel());
  MESSAGE("sample 0 of 2 vs alone: " << d.str());
  CHECK(d.max_abs_diff <= 1e-6 * d.max_abs_ref);

  // Each discriminator alone; the two terms add up to the prior of both.
  Tensor gb, gi;
  const float vb = prior_log_d_grad({&s.body, nullptr}, s.x0, s.mean, s.std, {}, &gb);
  const float vi = prior_log_d_grad({nullptr, &s.inter}, s.x0, s.mean, s.std, {}, &gi);
  CHECK(double(vb) + vi == doctest::Approx(v1).epsilon(1e-6));
  double worst = 0, largest = 0;
  for (int64_t i = 0; i < g1.numel(); ++i) {
    worst = std::max(worst, double(std::fabs(gb.data()[i] + gi.data()[i] - g1.data()[i])));
    largest = std::max(largest, double(std::fabs(g1.data()[i])));
  }
  CHECK(worst <= 1e-6 * largest);
  // The body term never touches betas or transl; the interaction term does.
  bool body_zero = true, inter_nonzero = false;
  for (int64_t r = 0; r < 64; ++r)
    for (int64_t dim = features::kBetasBegin; dim < features::kHalpeBegin; ++dim) {
      body_zero = body_zero && gb.data()[r * kFeatureDim + dim] == 0.f;
      inter_nonzero = inter_nonzero || gi.data()[r * kFeatureDim + dim] != 0.f;
    }
  CHECK(body_zero);
  CHECK(inter_nonzero);
  CHECK(prior_log_d_grad({}, s.x0, s.mean, s.std, {}, nullptr) == 0.f);
  CHECK_THROWS_AS((void)prior_log_d_grad(s.discs(), Tensor({1, 32, 2, 234}), s.mean, s.std, {}, nullptr),
                  std::invalid_argument);
  CHECK_THROWS_AS((void)prior_log_d_grad(s.discs(), s.x0, s.mean, s.std, std::vector<uint8_t>(31, 1), nullptr),
                  std::invalid_argument);
}

TEST_CASE(
    "sampler: prior guidance in guided_velocity (v = v_network + eta * grad, eta = 0 bit for bit, raises log D)") {
  const Setup s = setup();
  const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
  const wf::NpzReader z(test::fixture_path("release/guidance_step_reduced.npz"));
  const Tensor pose = test::read_as(in, "obj_pose", {32, 4, 4});
  const Tensor bps = in.read("obj_bps").to_tensor().reshape({1024});
  const Tensor points = test::read_as(in, "contact_points", {32, 2, 2, 3});
  const Tensor valid = test::read_as(in, "contact_valid", {32, 2, 2});
  const Tensor normals = test::read_as(in, "contact_normals", {32, 2, 2, 3});
  const models::VelocityTransformer net =
      models::make_test_velocity(models::VelocityConfig::reduced(), kVelocitySeed, s.mean, s.std);
  const models::VelocityTransformer::Window window = net.condition(pose, bps, points, valid, normals);
  Arena scratch;
  const VelocityFn velocity = [&](const Tensor& x, float t, Tensor& v) { net.velocity(window, x, t, v, scratch); };

  GuidanceContext ctx;
  ctx.mean = &s.mean;
  ctx.std = &s.std;
  ctx.body_disc = &s.body;
  ctx.interaction_disc = &s.inter;
  SamplerOptions o;  // as the fixture: contact and smoothness off, prior on with η = 1
  o.contact_weight = 0.f;
  o.smooth_weight = 0.f;
  o.prior_weight = 1.f;

  Tensor v_net, g_c, g_s, g_p;
  const Tensor v = guided_velocity(velocity, s.x0, kFixtureStep, ctx, o, &v_net, &g_c, &g_s, &g_p);
  CHECK(g_c.empty());
  CHECK(g_s.empty());
  check_close(g_p, z.read("prior_grad").to_tensor(), 1e-3, "guided_velocity prior_grad");
  bool relation = true;
  for (int64_t i = 0; i < v.numel(); ++i) relation = relation && v.data()[i] == v_net.data()[i] + g_p.data()[i];
  CHECK(relation);

  // η scales the term; the sign raises log D: a small step along v − v_network increases L_p.
  o.prior_weight = 2.5f;
  Tensor v_net2, g_p2;
  const Tensor v2 = guided_velocity(velocity, s.x0, kFixtureStep, ctx, o, &v_net2, nullptr, nullptr, &g_p2);
  bool scaled = true;
  for (int64_t i = 0; i < v2.numel(); ++i) scaled = scaled && v2.data()[i] == v_net2.data()[i] + 2.5f * g_p2.data()[i];
  CHECK(scaled);
  // Step length ε chosen so that the first-order gain ε·η·‖g‖² is 1e-3·|L_p|, far above float rounding.
  const float before = prior_log_d_grad(s.discs(), s.x0, s.mean, s.std, {}, nullptr);
  double g_sq = 0;
  for (int64_t i = 0; i < g_p2.numel(); ++i) g_sq += double(g_p2.data()[i]) * g_p2.data()[i];
  const double eps = 1e-3 * std::fabs(before) / (2.5 * g_sq), predicted = eps * 2.5 * g_sq;
  Tensor stepped = s.x0.clone();
  for (int64_t i = 0; i < stepped.numel(); ++i)
    stepped.data()[i] += static_cast<float>(eps) * (v2.data()[i] - v_net2.data()[i]);
  const float after = prior_log_d_grad(s.discs(), stepped, s.mean, s.std, {}, nullptr);
  MESSAGE("L_p before " << before << ", after a step along eta * grad " << after << " (first order: +" << predicted
                        << ")");
  CHECK(after - before > 0.5 * predicted);

  // η = 0: the discriminators are ignored, v is the unguided velocity bit for bit.
  o.prior_weight = 0.f;
  Tensor g_p0;
  const Tensor v0 = guided_velocity(velocity, s.x0, kFixtureStep, ctx, o, nullptr, nullptr, nullptr, &g_p0);
  GuidanceContext plain;
  plain.mean = &s.mean;
  plain.std = &s.std;
  const Tensor v_plain = guided_velocity(velocity, s.x0, kFixtureStep, plain, o);
  CHECK(g_p0.empty());
  CHECK(std::memcmp(v0.data(), v_plain.data(), sizeof(float) * size_t(v0.numel())) == 0);
  CHECK(std::memcmp(v0.data(), v_net.data(), sizeof(float) * size_t(v0.numel())) == 0);

  // A short guided run records the prior gradient of every step.
  o.prior_weight = 1.f;
  o.steps = 3;
  o.record_steps = true;
  const SampleResult r = guided_sample(velocity, s.x0, ctx, o);
  REQUIRE(r.prior_grads.size() == 3);
  for (const Tensor& g : r.prior_grads) CHECK(g.shape() == s.x0.shape());
}
