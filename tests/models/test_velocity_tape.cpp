// tests/models/test_velocity_tape.cpp — the velocity network on the autodiff tape
// (VelocityTransformer::velocity_tape): its forward against the fused inference path and the PyTorch fixtures
// (reduced and full size), its input gradient against PyTorch's autograd (velocity_reduced.npz dx_half_sq =
// ∂(½Σ f(x)²)/∂x, tools/reference/fixtures_release.py velocity_case; within 1e-4·max|ref|) and against a
// directional central difference; samples are independent on the tape; 1 vs 2 threads give the same bits.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <string>

#include "engine/models/test_models.h"
#include "engine/models/velocity_transformer.h"
#include "kernels/tape.h"
#include "tests/gradient_check.h"
#include "tests/sampling/fixture_arrays.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::models;

namespace {

constexpr uint64_t kVelocitySeed = 1;  // fixtures_release.py VELOCITY_SEED
constexpr int64_t kFrames = 128;       // window_inputs.npz

struct TapeWindow {
  Tensor obj_pose, obj_bps, contact_points, contact_valid, contact_normals, mean, std, x;
  float t = 0;
};

TapeWindow window_inputs() {
  const wf::NpzReader z(test::fixture_path("release/window_inputs.npz"));
  TapeWindow w;
  w.obj_pose = test::read_as(z, "obj_pose", {kFrames, 4, 4});
  w.obj_bps = test::read_as(z, "obj_bps", {1024});
  w.contact_points = test::read_as(z, "contact_points", {kFrames, 2, 2, 3});
  w.contact_valid = test::read_as(z, "contact_valid", {kFrames, 2, 2});
  w.contact_normals = test::read_as(z, "contact_normals", {kFrames, 2, 2, 3});
  w.mean = z.read("global_mean").to_tensor();
  w.std = z.read("global_std").to_tensor();
  w.x = test::read_as(z, "x", {1, kFrames, 2, kFeatureDim});
  w.t = z.read("t").to_tensor().data()[0];
  return w;
}

test::DiffReport check_close(const Tensor& got, const Tensor& ref, double tol, const std::string& what) {
  REQUIRE_MESSAGE(got.numel() == ref.numel(), what << ": " << got.shape().str() << " vs " << ref.shape().str());
  const Tensor g = got.contiguous(), r = ref.contiguous();
  const test::DiffReport rep = test::compare(g.data(), r.data(), g.numel());
  MESSAGE(what << ": " << rep.str() << " (relative " << rep.relative() << ")");
  CHECK_MESSAGE(rep.max_abs_diff <= tol * rep.max_abs_ref, what << ": " << rep.str());
  return rep;
}

// The conditioning of the window's first `frames` frames (shorter windows keep the gradient checks cheap).
VelocityTransformer::Window first_frames_window(const VelocityTransformer& net, const TapeWindow& in, int64_t frames) {
  auto head = [frames](const Tensor& t) { return t.slice(0, 0, frames).contiguous(); };
  return net.condition(head(in.obj_pose), in.obj_bps, head(in.contact_points), head(in.contact_valid),
                       head(in.contact_normals));
}

// f(x) on a fresh tape; with `half_sq_grad` also ∂(½Σ f²)/∂x (the backward seeded with dy = f).
Tensor tape_velocity(const VelocityTransformer& net, const VelocityTransformer::Window& w, const Tensor& x, float t,
                     Tensor* half_sq_grad) {
  Tape tape;
  const Var xv = tape.input(x, half_sq_grad != nullptr);
  const Var v = net.velocity_tape(tape, w, xv, t);
  const Tensor out = tape.value(v).clone();
  if (half_sq_grad) {
    tape.backward(v, &out);
    *half_sq_grad = tape.grad(xv).clone();
  }
  return out;
}

}  // namespace

TEST_CASE("velocity tape: reduced size, forward = fused path and PyTorch; dx of ½Σf² vs autograd <= 1e-4 max|ref|") {
  const TapeWindow in = window_inputs();
  const wf::NpzReader ref(test::fixture_path("release/velocity_reduced.npz"));
  const VelocityTransformer net = make_test_velocity(VelocityConfig::reduced(), kVelocitySeed, in.mean, in.std);
  const auto w = net.condition(in.obj_pose, in.obj_bps, in.contact_points, in.contact_valid, in.contact_normals);
  Tensor dx;
  const Tensor v_tape = tape_velocity(net, w, in.x, in.t, &dx);
  const Tensor v_fused = net.velocity(w, in.x, in.t);
  // The two paths run the same float32 kernels grouped differently (fused vs separate projections).
  check_close(v_tape, v_fused, 1e-5, "tape vs fused forward");
  check_close(v_tape, test::read_as(ref, "velocity", v_tape.shape()), 1e-4, "tape forward vs torch");
  check_close(dx, test::read_as(ref, "dx_half_sq", dx.shape()), 1e-4, "dx_half_sq vs torch");
}

TEST_CASE("velocity tape: full size (T = 128, 2 persons) forward vs fused path and PyTorch") {
  const TapeWindow in = window_inputs();
  const wf::NpzReader ref(test::fixture_path("release/velocity_full.npz"));
  const VelocityTransformer net = make_test_velocity(VelocityConfig::full(), kVelocitySeed, in.mean, in.std);
  const auto w = net.condition(in.obj_pose, in.obj_bps, in.contact_points, in.contact_valid, in.contact_normals);
  // needs_grad false: the tape records no closures and keeps no saved buffers (the inference cost only).
  const Tensor v_tape = tape_velocity(net, w, in.x, in.t, nullptr);
  Arena arena;
  Tensor v_fused;
  net.velocity(w, in.x, in.t, v_fused, arena);
  check_close(v_tape, v_fused, 1e-5, "full: tape vs fused forward");
  check_close(v_tape, test::read_as(ref, "velocity", v_tape.shape()), 1e-4, "full: tape forward vs torch");
}

TEST_CASE("velocity tape: gradient agrees with a directional central difference (reduced, 32 frames)") {
  // A shorter window of the same inputs keeps this cheap; L(x) = ½Σ f(x)², direction u random.
  const TapeWindow in = window_inputs();
  constexpr int64_t T = 32;
  const VelocityTransformer net = make_test_velocity(VelocityConfig::reduced(), kVelocitySeed, in.mean, in.std);
  const auto w = first_frames_window(net, in, T);
  const Tensor x = in.x.slice(1, 0, T).contiguous();  // x: (1, T, 2, 235)
  const Tensor u = test::random_tensor(x.shape(), 17);
  Tensor dx;
  tape_velocity(net, w, x, 0.4f, &dx);
  auto loss = [&](float step) {
    Tensor xs = x.clone();
    for (int64_t i = 0; i < xs.numel(); ++i) xs.data()[i] += step * u.data()[i];
    const Tensor v = net.velocity(w, xs, 0.4f);
    double l = 0;
    for (int64_t i = 0; i < v.numel(); ++i) l += 0.5 * double(v.data()[i]) * double(v.data()[i]);
    return l;
  };
  const float eps = 1e-2f;
  const double numeric = test::central_difference([&](double step) { return loss(float(step)); }, eps);
  double analytic = 0;
  for (int64_t i = 0; i < dx.numel(); ++i) analytic += double(dx.data()[i]) * double(u.data()[i]);
  MESSAGE("directional derivative: tape " << analytic << ", central difference " << numeric);
  CHECK(std::abs(analytic) > 1.0);  // a gradient that is not trivially zero
  CHECK(std::abs(analytic - numeric) <= 2e-3 * std::abs(numeric));
}

TEST_CASE("velocity tape: samples are independent; 1 vs 2 threads bit for bit") {
  const TapeWindow in = window_inputs();
  constexpr int64_t T = 32;
  const VelocityTransformer net = make_test_velocity(VelocityConfig::reduced(), kVelocitySeed, in.mean, in.std);
  const auto w = first_frames_window(net, in, T);
  const int64_t per_sample = T * 2 * kFeatureDim;
  Tensor x2({2, T, 2, kFeatureDim});  // x2: (2, T, 2, 235) the window's x and a perturbed copy
  const Tensor noise = test::random_tensor({per_sample}, 9, -0.5f, 0.5f);
  for (int64_t i = 0; i < per_sample; ++i) {
    x2.data()[i] = in.x.data()[i];
    x2.data()[per_sample + i] = in.x.data()[i] + noise.data()[i];
  }
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  Tensor dx1;
  const Tensor v1 = tape_velocity(net, w, x2, 0.25f, &dx1);
  omp_set_num_threads(2);
  Tensor dx2;
  const Tensor v2 = tape_velocity(net, w, x2, 0.25f, &dx2);
  omp_set_num_threads(saved);
  CHECK(std::memcmp(v1.data(), v2.data(), sizeof(float) * size_t(v1.numel())) == 0);
  CHECK(std::memcmp(dx1.data(), dx2.data(), sizeof(float) * size_t(dx1.numel())) == 0);
  for (int64_t s = 0; s < 2; ++s) {
    Tensor dx_single;
    const Tensor v_single = tape_velocity(net, w, x2.slice(0, s, s + 1).contiguous(), 0.25f, &dx_single);
    const test::DiffReport rv = test::compare(v_single.data(), v1.data() + s * per_sample, per_sample);
    const test::DiffReport rg = test::compare(dx_single.data(), dx1.data() + s * per_sample, per_sample);
    CHECK_MESSAGE(rv.max_abs_diff <= 1e-6 * rv.max_abs_ref, "sample " << s << " velocity: " << rv.str());
    CHECK_MESSAGE(rg.max_abs_diff <= 1e-6 * rg.max_abs_ref, "sample " << s << " gradient: " << rg.str());
  }
  // The two samples' gradients differ (no mixing of samples, no collapsed batch).
  const test::DiffReport d01 = test::compare(dx1.data(), dx1.data() + per_sample, per_sample);
  CHECK(d01.max_abs_diff > 1e-3 * d01.max_abs_ref);
}

TEST_CASE("velocity tape: a second backward after zero_grads (another seed) = a fresh recording's, bit for bit") {
  const TapeWindow in = window_inputs();
  constexpr int64_t T = 32;
  const VelocityTransformer net = make_test_velocity(VelocityConfig::reduced(), kVelocitySeed, in.mean, in.std);
  const auto w = first_frames_window(net, in, T);
  const Tensor x = in.x.slice(1, 0, T).contiguous();
  const Tensor u1 = test::random_tensor(x.shape(), 41), u2 = test::random_tensor(x.shape(), 42);
  const auto pullback = [&](Tape& tape, Var xv, Var v, const Tensor& u) {
    tape.backward(v, &u);
    return tape.grad(xv).clone();
  };
  Tape reused;
  const Var xv = reused.input(x, true);
  const Var v = net.velocity_tape(reused, w, xv, 0.35f);
  const Tensor g1 = pullback(reused, xv, v, u1);
  reused.zero_grads();
  const Tensor g2 = pullback(reused, xv, v, u2);
  Tape fresh;
  const Var xf = fresh.input(x, true);
  const Tensor g2_fresh = pullback(fresh, xf, net.velocity_tape(fresh, w, xf, 0.35f), u2);
  CHECK(std::memcmp(g2.data(), g2_fresh.data(), sizeof(float) * size_t(g2.numel())) == 0);
  // Without zero_grads the second pass would have added onto the first: the seeds differ, so do the results.
  CHECK(std::memcmp(g1.data(), g2.data(), sizeof(float) * size_t(g2.numel())) != 0);
}
