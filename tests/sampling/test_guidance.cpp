// tests/sampling/test_guidance.cpp — the guidance losses: smoothness and wrist-contact gradients against central
// differences in double, the smoothness gradient and the masked contact gradient against the PyTorch reference
// sampler's fixtures (release_models.guided_sample on the synthetic body), per-sample normalisation, hand order,
// and 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <string>
#include <vector>

#include "engine/body/synthetic_body.h"
#include "engine/features/features.h"
#include "engine/sampling/guidance.h"
#include "tests/gradient_check.h"
#include "tests/sampling/fixture_arrays.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::sampling;
using features::kFeatureDim;

namespace {

std::vector<double> to_double(const Tensor& t) {
  const Tensor c = t.contiguous();
  return std::vector<double>(c.data(), c.data() + c.numel());
}

// Fails (with the fixture's story) if sampler_reduced.npz was made from another synthetic body.
void require_fresh_body_fixture(const wf::NpzReader& z) {
  const body::BodyModel& m = body::default_body_model();
  const std::vector<float> fp = z.read("body_fingerprint").to_float32();
  double vt = 0, w = 0, sd = 0;
  for (float x : m.v_template) vt += x;
  for (float x : m.weights) w += x;
  const body::SyntheticBody b = body::make_synthetic_body();
  for (float x : b.arrays.at("shapedirs").to_float32()) sd += std::fabs(x);
  REQUIRE_MESSAGE(std::fabs(fp[0] - vt) < 1e-3 * std::max(1.0, std::fabs(vt)),
                  "sampler_reduced.npz is stale: regenerate it (tools/reference/fixtures_release.py)");
  REQUIRE(std::fabs(fp[1] - w) < 1e-3 * w);
  REQUIRE(std::fabs(fp[2] - sd) < 1e-3 * sd);
}

}  // namespace

TEST_CASE("guidance: smoothness gradient equals central differences (double)") {
  const int64_t S = 2, T = 5;
  std::vector<double> x = test::random_doubles(S * T * 2 * kFeatureDim, 31);
  const std::vector<uint8_t> valid = {1, 1, 0, 1, 1};
  std::vector<double> grad(x.size(), 0.0);
  smooth_loss_grad<double>(x.data(), S, T, valid, grad.data());
  double worst = 0;
  const auto loss = [&] { return smooth_loss_grad<double>(x.data(), S, T, valid, nullptr); };
  for (size_t i = 0; i < x.size(); i += 7)
    worst = std::max(worst, std::fabs(test::partial_difference(x, i, loss, 1e-6) - grad[i]));
  CHECK(worst < 1e-7);
  // Frame 2 is invalid: its pairs (1,2), (2,3) carry no gradient, and the betas never do.
  CHECK(grad[(2 * 2) * kFeatureDim + 3] == 0.0);
  CHECK(grad[0 * kFeatureDim + 150] == 0.0);
}

TEST_CASE("guidance: wrist contact gradient equals central differences (double), both hand orders") {
  const int64_t S = 2, T = 3, K = features::kHalpeKeypoints;
  std::vector<double> kp = test::random_doubles(S * T * 2 * K * 3, 41);
  const std::vector<double> c = test::random_doubles(T * 2 * 2 * 3, 42);
  std::vector<double> w = test::random_doubles(T * 2 * 2, 43, 0.0, 1.0);
  w[0] = w[1] = 0.0;  // instance (t 0, a 0) inactive
  w[5] = 0.0;         // one hand off
  for (features::HandOrder order : {features::HandOrder::Storage, features::HandOrder::Release}) {
    std::vector<double> g(kp.size(), 0.0);
    wrist_contact_loss_grad<double>(kp.data(), S, T, c.data(), w.data(), order, g.data());
    double worst = 0;
    const auto loss = [&] {
      return wrist_contact_loss_grad<double>(kp.data(), S, T, c.data(), w.data(), order, nullptr);
    };
    const std::vector<double> numeric = test::numeric_gradient(kp, loss, 1e-6);
    for (size_t i = 0; i < kp.size(); ++i) worst = std::max(worst, std::fabs(numeric[i] - g[i]));
    CHECK(worst < 1e-7);
    // Only the wrists of the mapped slots move: storage slot 0 = Halpe 9 (left).
    const int left = features::halpe_keypoint_for_slot(0, order);
    const int64_t inst = 1;  // (t 0, a 1), both hands on
    CHECK(g[(inst * K + left) * 3] != 0.0);
    CHECK(g[(inst * K + 4) * 3] == 0.0);
  }
}

TEST_CASE("guidance: smoothness gradient at x_1 matches torch (sampler_smooth_reduced.npz)") {
  const wf::NpzReader z(test::fixture_path("release/sampler_smooth_reduced.npz"));
  const Tensor x1 = z.read("x_step1").to_tensor();             // (1, 32, 2, 235)
  const Tensor ref = z.read("smooth_grad_step1").to_tensor();  // (1, 32, 2, 235)
  Tensor g(x1.shape());
  smooth_loss_grad<float>(x1.data(), 1, 32, {}, g.data());
  const test::DiffReport d = test::compare(g, ref);
  CHECK_MESSAGE(d.max_abs_diff <= 1e-5 * d.max_abs_ref,
                d.str());  // the sampler's tolerance is 1e-3·max|ref|; float sums agree far better
}

TEST_CASE("guidance: masked contact gradient at x0 matches torch on the synthetic body (sampler_reduced.npz)") {
  const wf::NpzReader z(test::fixture_path("release/sampler_reduced.npz"));
  require_fresh_body_fixture(z);
  const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
  const Tensor x0 = in.read("x0").to_tensor();  // (1, 32, 2, 235)
  const Tensor mean = in.read("global_mean").to_tensor(), std = in.read("global_std").to_tensor();
  const Tensor points = test::read_as(in, "contact_points", {32, 2, 2, 3});
  const Tensor valid = test::read_as(in, "contact_valid", {32, 2, 2});
  for (const auto& [order, key] : {std::pair{features::HandOrder::Storage, "contact_grad_step0"},
                                   std::pair{features::HandOrder::Release, "contact_grad_step0_release_order"}}) {
    const ContactTarget target{&points, &valid, order};
    Tensor g;
    contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), x0, mean, std, target, g);
    apply_contact_mask(g);
    const Tensor ref = z.read(key).to_tensor();
    const test::DiffReport d = test::compare(g, ref);
    const std::string report = std::string(key) + ": " + d.str();
    CHECK_MESSAGE(d.max_abs_diff <= 1e-3 * d.max_abs_ref, report);
    MESSAGE(report);
  }
}

TEST_CASE("guidance: contact gradient is per sample and identical with 1 and 2 threads") {
  const wf::NpzReader in(test::fixture_path("release/sampler_inputs.npz"));
  const Tensor x0 = in.read("x0").to_tensor();  // (1, 32, 2, 235)
  const Tensor mean = in.read("global_mean").to_tensor(), std = in.read("global_std").to_tensor();
  const Tensor points = test::read_as(in, "contact_points", {32, 2, 2, 3});
  const Tensor valid = test::read_as(in, "contact_valid", {32, 2, 2});
  const ContactTarget target{&points, &valid, features::HandOrder::Storage};
  // Batch of two: sample 0 = x0, sample 1 = a perturbed copy.
  Tensor batch({2, 32, 2, kFeatureDim});
  const Tensor noise = test::random_tensor({32, 2, kFeatureDim}, 51, -0.3f, 0.3f);
  for (int64_t i = 0; i < x0.numel(); ++i) {
    batch.data()[i] = x0.data()[i];
    batch.data()[x0.numel() + i] = x0.data()[i] + noise.data()[i];
  }
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  Tensor g1, alone;
  const float l1 =
      contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), batch, mean, std, target, g1);
  contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), x0, mean, std, target, alone);
  omp_set_num_threads(2);
  Tensor g2;
  const float l2 =
      contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), batch, mean, std, target, g2);
  omp_set_num_threads(threads);
  CHECK(l1 == l2);
  CHECK(test::compare(g1, g2).max_abs_diff == 0.0);
  // Sample 0 of the batch equals x0 run alone (guidance normalised per sample).
  CHECK(test::compare(g1.data(), alone.data(), alone.numel()).max_abs_diff == 0.0);
  // The unmasked gradient reaches the betas (fed normalised) but never the Halpe dims.
  const std::vector<double> g = to_double(g1);
  bool betas_reached = false, halpe_reached = false;
  for (size_t r = 0; r < g.size() / kFeatureDim; ++r) {
    for (int b = 0; b < 10; ++b) betas_reached = betas_reached || g[r * kFeatureDim + 144 + b] != 0.0;
    halpe_reached = halpe_reached || g[r * kFeatureDim + 200] != 0.0;
  }
  CHECK(betas_reached);
  CHECK_FALSE(halpe_reached);
  // No validity anywhere: no loss, no gradient (the release's "loss is None").
  const Tensor none({32, 2, 2});
  Tensor untouched;
  CHECK(contact_loss_grad(body::default_body_model(), body::default_halpe_plan(), x0, mean, std,
                          ContactTarget{&points, &none, features::HandOrder::Storage}, untouched) == 0.f);
  CHECK(untouched.empty());
}
