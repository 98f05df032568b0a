// tests/models/test_discriminators.cpp — the release's body and interaction discriminators against the PyTorch
// reference's own modules (tools/reference/fixtures_release.py discriminator_case: full size, seeds 3 and 4,
// 8 inputs; the fixture's ≤ 1e-4·max|ref| on logits, scores, log D and ∇ log D), the hand-written backward
// against central differences of the naive double reference and the fused float path against that reference,
// batch 1 vs batch 8, log D at extreme scores, and loading errors naming the first mismatch.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "engine/models/discriminators.h"
#include "engine/models/test_models.h"
#include "tests/gradient_check.h"
#include "tests/test_support.h"
#include "weights_format/manifest.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::models;

namespace {

constexpr uint64_t kBodySeed = 3;                            // fixtures_release.py BODY_DISC_SEED
constexpr uint64_t kInteractionSeed = 4;                     // fixtures_release.py INTERACTION_DISC_SEED
constexpr int kRotDim = kBodyDiscJoints * kRotationEntries;  // 189

void check_close(const Tensor& got, const Tensor& ref, double tol, const std::string& what) {
  REQUIRE_MESSAGE(got.numel() == ref.numel(), what << ": " << got.shape().str() << " vs " << ref.shape().str());
  const test::DiffReport rep = test::compare(got.contiguous().data(), ref.contiguous().data(), got.numel());
  MESSAGE(what << ": " << rep.str());
  CHECK_MESSAGE(rep.max_abs_diff <= tol * rep.max_abs_ref, what << ": " << rep.str());
}

std::vector<double> as_double(const Tensor& t) { return std::vector<double>(t.data(), t.data() + t.numel()); }

// Central differences of Σ_n log D_n in double at a few input entries (each entry moves only its own row's
// log D), against the reference backward; returns the worst |numeric − analytic| / max|analytic|.
template <class Disc>
double central_difference_error(const Disc& disc, std::vector<double> x, int64_t n, int64_t width, int probes) {
  std::vector<double> log_d(static_cast<size_t>(n)), grad(x.size());
  disc.template log_d_grad_ref<double>(x.data(), n, log_d.data(), grad.data());
  double worst = 0, scale = 0;
  for (double g : grad) scale = std::max(scale, std::fabs(g));
  REQUIRE(scale > 0);
  const double h = 1e-6;
  std::vector<double> row_log_d(static_cast<size_t>(n));
  for (int p = 0; p < probes; ++p) {
    const size_t i = size_t((int64_t(p) * 7919) % (n * width));  // spread over rows and entries
    const size_t row = i / size_t(width);
    const auto loss = [&] {
      disc.template log_d_grad_ref<double>(x.data(), n, row_log_d.data(), nullptr);
      return row_log_d[row];
    };
    worst = std::max(worst, std::fabs(test::partial_difference(x, i, loss, h) - grad[i]));
  }
  return worst / scale;
}

// The discriminator's tensors in state_dict order, as a weights file stores them.
template <class Disc>
wf::NamedArrays arrays_of(const Disc& disc, const std::vector<wf::TensorSpec>& specs) {
  wf::NamedArrays arrays;
  for (const auto& s : specs) arrays.push_back({s.name, wf::NpyArray::from_tensor(disc.param(s.name))});
  return arrays;
}

std::string format_error_of(const std::function<void()>& load) {
  try {
    load();
  } catch (const wf::FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("discriminators: tensor lists match the release's counts and parameter totals") {
  // docs/RELEASE_NETWORKS.md §4: AMPDiscriminator 1,741,846 parameters in 52 entries; the interaction
  // discriminator 338,945 in 6.
  auto total = [](const std::vector<wf::TensorSpec>& specs) {
    int64_t n = 0;
    for (const auto& s : specs) {
      int64_t e = 1;
      for (int64_t d : s.shape) e *= d;
      n += e;
    }
    return n;
  };
  const auto body = body_disc_tensor_specs(BodyDiscConfig::full());
  const auto inter = interaction_disc_tensor_specs(InteractionDiscConfig::full());
  CHECK(body.size() == 52);
  CHECK(total(body) == 1741846);
  CHECK(inter.size() == 6);
  CHECK(total(inter) == 338945);
  CHECK(body.front().name == "D_conv1.weight");
  CHECK(body.front().shape == std::vector<int64_t>{32, 9, 1, 1});
  double weight_sum = 0;
  for (float w : BodyDiscConfig::full().joint_weights) weight_sum += w;
  CHECK(weight_sum == 25.0);
  CHECK(BodyDiscConfig::full().joint_weights[20] == 2.0f);
  CHECK(BodyDiscConfig::full().joint_weights[21] == 1.0f);
}

TEST_CASE("discriminators: full size vs PyTorch (discriminators.npz), <= 1e-4 max|ref|") {
  const wf::NpzReader z(test::fixture_path("release/discriminators.npz"));
  const AMPDiscriminator body = make_test_body_disc(BodyDiscConfig::full(), kBodySeed);
  const InteractionAMPDiscriminator inter = make_test_interaction_disc(InteractionDiscConfig::full(), kInteractionSeed);
  const Tensor rot = z.read("body_rotmats").to_tensor();  // (8, 21, 3, 3)
  const DiscOutput b = body.evaluate(rot, true);
  check_close(b.logits, z.read("body_logits").to_tensor(), 1e-4, "body_logits");
  check_close(b.score, z.read("body_score").to_tensor(), 1e-4, "body_score");
  check_close(b.log_d, z.read("body_log_d").to_tensor(), 1e-4, "body_log_d");
  check_close(b.grad, z.read("body_grad").to_tensor(), 1e-4, "body_grad");
  CHECK(b.grad.shape() == rot.shape());

  const Tensor feats = z.read("inter_features").to_tensor();  // (8, 404)
  const DiscOutput i = inter.evaluate(feats, true);
  check_close(i.logits, z.read("inter_logit").to_tensor(), 1e-4, "inter_logit");
  check_close(i.log_d, z.read("inter_log_d").to_tensor(), 1e-4, "inter_log_d");
  check_close(i.grad, z.read("inter_grad").to_tensor(), 1e-4, "inter_grad");
  // The interaction score is its logit.
  CHECK(std::memcmp(i.score.data(), i.logits.data(), sizeof(float) * 8) == 0);
}

TEST_CASE("discriminators: backward vs central differences (double reference); fused float vs reference") {
  // Reduced sizes keep the double reference fast; the full-size backward is covered by the fixture above.
  const AMPDiscriminator body = make_test_body_disc(BodyDiscConfig::reduced(), kBodySeed);
  const InteractionAMPDiscriminator inter =
      make_test_interaction_disc(InteractionDiscConfig::reduced(), kInteractionSeed);
  const int64_t n = 5;
  // Rotation-like inputs are not needed for the network: any 189-vector is a valid input.
  const Tensor rot = test::random_tensor({n, kRotDim}, 31);
  const Tensor feats = test::random_tensor({n, kInteractionFeatureDim}, 32, -2.f, 2.f);

  const double body_err = central_difference_error(body, as_double(rot), n, kRotDim, 60);
  const double inter_err = central_difference_error(inter, as_double(feats), n, kInteractionFeatureDim, 60);
  MESSAGE("central differences: body " << body_err << ", interaction " << inter_err);
  CHECK(body_err < 1e-7);
  CHECK(inter_err < 1e-7);

  // Fused float (GEMM) path against the double reference: values and gradients.
  auto compare_paths = [](const auto& disc, const Tensor& x, int64_t width, const std::string& what) {
    const int64_t rows = x.dim(0);
    std::vector<double> xd = as_double(x), log_d(static_cast<size_t>(rows)), grad(xd.size());
    disc.template log_d_grad_ref<double>(xd.data(), rows, log_d.data(), grad.data());
    const DiscOutput f = disc.evaluate(x, true);
    const test::DiffReport rv = test::compare(as_double(f.log_d).data(), log_d.data(), rows);
    const test::DiffReport rg = test::compare(as_double(f.grad).data(), grad.data(), rows * width);
    MESSAGE(what << " log D: " << rv.str() << "; grad: " << rg.str());
    CHECK(rv.max_abs_diff <= 1e-5 * rv.max_abs_ref);
    CHECK(rg.max_abs_diff <= 1e-5 * rg.max_abs_ref);
  };
  compare_paths(body, rot, kRotDim, "body");
  compare_paths(inter, feats, kInteractionFeatureDim, "interaction");
}

TEST_CASE("discriminators: batch of 8 equals 8 single calls; input layouts; bad shapes rejected") {
  const wf::NpzReader z(test::fixture_path("release/discriminators.npz"));
  const AMPDiscriminator body = make_test_body_disc(BodyDiscConfig::full(), kBodySeed);
  const InteractionAMPDiscriminator inter = make_test_interaction_disc(InteractionDiscConfig::full(), kInteractionSeed);
  const Tensor rot = z.read("body_rotmats").to_tensor();      // (8, 21, 3, 3)
  const Tensor feats = z.read("inter_features").to_tensor();  // (8, 404)
  const DiscOutput b8 = body.evaluate(rot, true);
  const DiscOutput i8 = inter.evaluate(feats, true);
  for (int64_t r = 0; r < 8; ++r) {
    const DiscOutput b1 = body.evaluate(rot.slice(0, r, r + 1), true);
    const DiscOutput i1 = inter.evaluate(feats.slice(0, r, r + 1), true);
    // The same rows through GEMMs of other heights: equal up to the kernels' blocking (no batch coupling).
    check_close(b1.logits, b8.logits.slice(0, r, r + 1), 1e-6, "body logits row " + std::to_string(r));
    check_close(b1.grad, b8.grad.slice(0, r, r + 1), 1e-6, "body grad row " + std::to_string(r));
    check_close(i1.log_d, i8.log_d.slice(0, r, r + 1), 1e-6, "interaction log D row " + std::to_string(r));
    check_close(i1.grad, i8.grad.slice(0, r, r + 1), 1e-6, "interaction grad row " + std::to_string(r));
  }
  // Rows differ: the batch is not collapsed.
  CHECK(b8.log_d.at(0) != b8.log_d.at(1));
  // (N, 21, 9) and (N, 189) are the same input.
  const DiscOutput flat = body.evaluate(rot.reshape({8, kRotDim}), false);
  CHECK(std::memcmp(flat.logits.data(), b8.logits.data(), sizeof(float) * 8 * 22) == 0);
  CHECK(flat.grad.empty());
  CHECK_THROWS_AS((void)body.evaluate(Tensor({8, 20, 9}), false), std::invalid_argument);
  CHECK_THROWS_AS((void)inter.evaluate(Tensor({8, 403}), false), std::invalid_argument);
  CHECK_THROWS_AS((void)inter.evaluate(Tensor({8, 2, 202}), false), std::invalid_argument);
}

TEST_CASE("discriminators: log D stays finite and exact at extreme scores") {
  const InteractionAMPDiscriminator inter =
      make_test_interaction_disc(InteractionDiscConfig::reduced(), kInteractionSeed);
  // Scaling a feature vector scales the network's pre-activations: large factors push |s| into the hundreds,
  // where log σ(s) computed naively as log(1/(1+e^−s)) gives −inf or 0 − rounding.
  const Tensor base = test::random_tensor({1, kInteractionFeatureDim}, 33);
  bool saw_negative = false, saw_positive = false;
  for (float factor : {1e3f, -1e3f, 1e4f, -1e4f}) {
    Tensor x = base.clone();
    for (int64_t i = 0; i < x.numel(); ++i) x.data()[i] *= factor;
    const DiscOutput o = inter.evaluate(x, true);
    const double s = o.score.at(0), log_d = o.log_d.at(0);
    INFO("factor " << factor << ": s " << s << ", log D " << log_d);
    REQUIRE(std::isfinite(log_d));
    if (s < -50) {
      saw_negative = true;
      CHECK(log_d == doctest::Approx(s).epsilon(1e-6));  // log σ(s) → s
    }
    if (s > 50) {
      saw_positive = true;
      CHECK(log_d <= 0.0);
      CHECK(log_d > -1e-20);  // log σ(s) = −log1p(e^−s) ≈ −e^−s
    }
    for (int64_t i = 0; i < o.grad.numel(); ++i) REQUIRE(std::isfinite(o.grad.data()[i]));
  }
  CHECK(saw_negative);
  CHECK(saw_positive);
}

TEST_CASE("discriminators: loading validates architecture, names and shapes, naming the first mismatch") {
  const BodyDiscConfig bcfg = BodyDiscConfig::reduced();
  const InteractionDiscConfig icfg = InteractionDiscConfig::reduced();
  const AMPDiscriminator body = make_test_body_disc(bcfg, kBodySeed);
  const InteractionAMPDiscriminator inter = make_test_interaction_disc(icfg, kInteractionSeed);
  wf::Manifest bm, im;
  bm.architecture = kBodyDiscArchitecture;
  bm.config = {{"num_joints", 21},
               {"channels", bcfg.channels},
               {"hidden_dim", bcfg.hidden_dim},
               {"joint_weights", bcfg.joint_weights}};
  im.architecture = kInteractionDiscArchitecture;
  im.config = {
      {"input_dim", icfg.input_dim}, {"hidden1", icfg.hidden1}, {"hidden2", icfg.hidden2}, {"negative_slope", 0.2}};
  const wf::NamedArrays barrays = arrays_of(body, body_disc_tensor_specs(bcfg));
  const wf::NamedArrays iarrays = arrays_of(inter, interaction_disc_tensor_specs(icfg));
  const std::string dir = test::temp_dir("models_disc_load");
  wf::write_weights(dir + "/body.npz", bm, barrays, true);
  wf::write_weights(dir + "/interaction", im, iarrays, false);  // a folder

  const AMPDiscriminator body2 = AMPDiscriminator::load(dir + "/body.npz");
  const InteractionAMPDiscriminator inter2 = InteractionAMPDiscriminator::load(dir + "/interaction");
  CHECK(body2.config().channels == bcfg.channels);
  CHECK(inter2.config().hidden1 == icfg.hidden1);
  const Tensor rot = test::random_tensor({3, kRotDim}, 34);
  const Tensor feats = test::random_tensor({3, kInteractionFeatureDim}, 35);
  CHECK(std::memcmp(body.evaluate(rot, true).grad.data(), body2.evaluate(rot, true).grad.data(),
                    sizeof(float) * 3 * kRotDim) == 0);
  CHECK(std::memcmp(inter.evaluate(feats, false).log_d.data(), inter2.evaluate(feats, false).log_d.data(),
                    sizeof(float) * 3) == 0);

  SUBCASE("missing tensor") {
    wf::NamedArrays missing;
    for (const auto& [name, array] : barrays)
      if (name != "pose_out.13.bias") missing.push_back({name, array});
    wf::write_weights(dir + "/missing.npz", bm, missing, true);
    const std::string what = format_error_of([&] { (void)AMPDiscriminator::load(dir + "/missing.npz"); });
    MESSAGE(what);
    CHECK(what.find("pose_out.13.bias") != std::string::npos);
  }
  SUBCASE("wrong shape") {
    wf::NamedArrays wrong = iarrays;
    for (auto& [name, array] : wrong)
      if (name == "net.2.weight" || name == "net.4.bias") array = wf::NpyArray::from_tensor(Tensor({3, 3}));
    wf::write_weights(dir + "/wrong.npz", im, wrong, true);
    const std::string what = format_error_of([&] { (void)InteractionAMPDiscriminator::load(dir + "/wrong.npz"); });
    MESSAGE(what);
    CHECK(what.find("net.2.weight") != std::string::npos);
    CHECK(what.find("net.4.bias") == std::string::npos);  // only the first mismatch
  }
  SUBCASE("a 2-D conv weight is not the release's (C, 9, 1, 1)") {
    wf::NamedArrays flat = barrays;
    for (auto& [name, array] : flat)
      if (name == "D_conv1.weight") array.shape = {bcfg.channels, 9};
    wf::write_weights(dir + "/flat.npz", bm, flat, true);
    const std::string what = format_error_of([&] { (void)AMPDiscriminator::load(dir + "/flat.npz"); });
    MESSAGE(what);
    CHECK(what.find("D_conv1.weight") != std::string::npos);
  }
  SUBCASE("wrong architecture") {
    const std::string what = format_error_of([&] { (void)AMPDiscriminator::load(dir + "/interaction"); });
    MESSAGE(what);
    CHECK(what.find("architecture") != std::string::npos);
    CHECK(what.find(kBodyDiscArchitecture) != std::string::npos);
    const std::string what2 = format_error_of([&] { (void)InteractionAMPDiscriminator::load(dir + "/body.npz"); });
    CHECK(what2.find("architecture") != std::string::npos);
  }
  SUBCASE("bad configuration values") {
    wf::Manifest bad = bm;
    bad.config["joint_weights"] = std::vector<float>(5, 1.f);
    wf::write_weights(dir + "/weights.npz", bad, barrays, true);
    CHECK(format_error_of([&] { (void)AMPDiscriminator::load(dir + "/weights.npz"); }).find("config.joint_weights") !=
          std::string::npos);
    wf::Manifest slope = im;
    slope.config["negative_slope"] = -0.2;
    wf::write_weights(dir + "/slope.npz", slope, iarrays, true);
    CHECK(format_error_of([&] {
            (void)InteractionAMPDiscriminator::load(dir + "/slope.npz");
          }).find("config.negative_slope") != std::string::npos);
  }
}
