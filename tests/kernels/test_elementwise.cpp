// tests/kernels/test_elementwise.cpp — broadcasting arithmetic and unary ops: optimised vs reference
// (bitwise for the broadcast reductions, which share the summation order), gradients vs central
// differences in double, tape ops vs torch fixtures, 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include <cstring>

#include "kernels/autodiff/elementwise.h"
#include "kernels/ops/elementwise.h"
#include "kernels/ops/reference/elementwise_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

namespace {
struct ShapePair {
  Shape a, b;
};
// The patterns the models use plus awkward ones: same shape, trailing (T, D) + (D), middle
// (B, T, D)·(B, 1, D), outer (T, 1)·(1, D), scalar-like (1) against 4-D, broadcasting on both sides.
const ShapePair kPairs[] = {
    {{17, 3}, {17, 3}},  {{255, 17}, {17}},         {{3, 17, 5}, {3, 1, 5}}, {{17, 1}, {1, 255}},
    {{1}, {2, 3, 4, 5}}, {{2, 1, 4, 1}, {3, 1, 6}}, {{1000}, {1000}},        {{1, 1}, {3, 1}},
};
const BinaryOp kOps[] = {BinaryOp::Add, BinaryOp::Sub, BinaryOp::Mul, BinaryOp::Div};

Tensor divisor_safe(const Shape& s, uint64_t seed) {
  Tensor t = test::random_tensor(s, seed, 0.5f, 2.5f);
  Tensor sign = test::random_tensor(s, seed + 1);
  for (int64_t i = 0; i < t.numel(); ++i)
    if (sign.data()[i] < 0) t.data()[i] = -t.data()[i];
  return t;
}
}  // namespace

TEST_CASE("broadcast: shapes and errors") {
  const Broadcast bc = make_broadcast({2, 1, 4}, {3, 1});
  CHECK(bc.out_shape == Shape({2, 3, 4}));
  CHECK_THROWS_WITH_AS(make_broadcast({2, 3}, {4}), doctest::Contains("not compatible"), std::invalid_argument);
}

TEST_CASE("binary ops: optimised vs reference, values to ±1e4") {
  for (const ShapePair& p : kPairs)
    for (BinaryOp op : kOps) {
      const Broadcast bc = make_broadcast(p.a, p.b);
      const Tensor a = test::wide_range_tensor(p.a, 1);
      const Tensor b = op == BinaryOp::Div ? divisor_safe(p.b, 2) : test::wide_range_tensor(p.b, 2);
      const Tensor dy = test::random_tensor(bc.out_shape, 3);
      Tensor y(bc.out_shape), yr(bc.out_shape), da(p.a), db(p.b), dar(p.a), dbr(p.b);
      binary_forward_f32(op, a.data(), b.data(), bc, y.data());
      ref::binary_forward_ref<float>(op, a.data(), b.data(), bc, yr.data());
      binary_backward_f32(op, a.data(), b.data(), dy.data(), bc, da.data(), db.data());
      ref::binary_backward_ref<float>(op, a.data(), b.data(), dy.data(), bc, dar.data(), dbr.data(), a.numel(),
                                      b.numel());
      INFO(binary_op_name(op) << " " << p.a.str() << " with " << p.b.str());
      // Same arithmetic in the same order: equal bit for bit.
      CHECK(std::memcmp(y.data(), yr.data(), size_t(y.numel()) * 4) == 0);
      CHECK(std::memcmp(da.data(), dar.data(), size_t(da.numel()) * 4) == 0);
      CHECK(std::memcmp(db.data(), dbr.data(), size_t(db.numel()) * 4) == 0);
    }
}

TEST_CASE("binary ops: gradients vs central differences in double") {
  for (const ShapePair& p : kPairs) {
    if (p.a.numel() + p.b.numel() > 400) continue;  // keep the finite-difference loop small
    for (BinaryOp op : kOps) {
      const Broadcast bc = make_broadcast(p.a, p.b);
      const size_t na = size_t(p.a.numel()), nb = size_t(p.b.numel());
      std::vector<double> ab = test::random_doubles(na + nb, 5);
      if (op == BinaryOp::Div)
        for (size_t i = na; i < na + nb; ++i) ab[i] = ab[i] < 0 ? ab[i] - 0.5 : ab[i] + 0.5;
      const std::vector<double> r = test::random_doubles(size_t(bc.numel()), 6);
      const auto f = [&](const std::vector<double>& in) {
        std::vector<double> y(r.size());
        ref::binary_forward_ref<double>(op, in.data(), in.data() + na, bc, y.data());
        return y;
      };
      std::vector<double> g(na + nb, 0.0);
      ref::binary_backward_ref<double>(op, ab.data(), ab.data() + na, r.data(), bc, g.data(), g.data() + na,
                                       int64_t(na), int64_t(nb));
      INFO(binary_op_name(op) << " " << p.a.str() << " with " << p.b.str());
      CHECK(test::gradient_check(f, ab, r, g) <= 1e-7);
    }
  }
}

TEST_CASE("binary ops: tape ops vs torch fixtures") {
  struct Case {
    const char* name;
    BinaryOp op;
  };
  for (Case c : {Case{"binary_add_trailing", BinaryOp::Add}, Case{"binary_sub_same", BinaryOp::Sub},
                 Case{"binary_mul_middle", BinaryOp::Mul}, Case{"binary_div_outer", BinaryOp::Div},
                 Case{"binary_mul_scalar_left", BinaryOp::Mul}}) {
    const auto z = test::open_kernel_fixture(c.name);
    const Tensor a = test::fixture_tensor(z, "a"), b = test::fixture_tensor(z, "b"), r = test::fixture_tensor(z, "r");
    Tape tape;
    const Var va = tape.input(a, true), vb = tape.input(b, true);
    const Var vy = binary(tape, c.op, va, vb);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(c.name) + " y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(va), test::fixture_tensor(z, "da"), test::kGradTol, std::string(c.name) + " da");
    test::check_close(tape.grad(vb), test::fixture_tensor(z, "db"), test::kGradTol, std::string(c.name) + " db");
  }
}

TEST_CASE("unary ops: optimised vs reference, gradients vs central differences, torch fixtures") {
  struct Case {
    const char* fixture;
    UnaryOp op;
    bool positive;  // domain x > 0
  };
  const Case cases[] = {{"unary_exp", UnaryOp::Exp, false},
                        {"unary_log", UnaryOp::Log, true},
                        {"unary_sqrt", UnaryOp::Sqrt, true},
                        {"unary_square", UnaryOp::Square, false},
                        {"unary_reciprocal", UnaryOp::Reciprocal, true},
                        {"unary_clamp_min", UnaryOp::ClampMin, false},
                        {"unary_abs", UnaryOp::Abs, false},
                        {"unary_neg", UnaryOp::Neg, false},
                        {"unary_scale", UnaryOp::Scale, false}};
  for (const Case& c : cases) {
    const auto z = test::open_kernel_fixture(c.fixture);
    const float p = test::fixture_tensor(z, "p").data()[0];
    INFO(unary_op_name(c.op));
    // Optimised vs reference (same float arithmetic → identical).
    const int64_t n = 1000;
    const Tensor x = c.positive ? test::random_tensor({n}, 1, 0.01f, 50.f) : test::random_tensor({n}, 1, -20.f, 20.f);
    const Tensor dy = test::random_tensor({n}, 2);
    Tensor y({n}), yr({n}), dx({n}), dxr({n});
    unary_forward_f32(c.op, p, x.data(), n, y.data());
    ref::unary_forward_ref<float>(c.op, p, x.data(), n, yr.data());
    unary_backward_f32(c.op, p, x.data(), y.data(), dy.data(), n, dx.data());
    ref::unary_backward_ref<float>(c.op, p, x.data(), dy.data(), n, dxr.data());
    CHECK(std::memcmp(y.data(), yr.data(), size_t(n) * 4) == 0);
    CHECK(std::memcmp(dx.data(), dxr.data(), size_t(n) * 4) == 0);
    // Central differences (away from the kinks of abs / clamp_min).
    std::vector<double> xd = test::random_doubles(31, 3, c.positive ? 0.2 : -3.0, 3.0);
    for (double& v : xd)
      if (std::fabs(v - double(p)) < 1e-3 || std::fabs(v) < 1e-3) v += 0.01;
    const std::vector<double> r = test::random_doubles(31, 4);
    const auto f = [&](const std::vector<double>& in) {
      std::vector<double> out(in.size());
      ref::unary_forward_ref<double>(c.op, double(p), in.data(), int64_t(in.size()), out.data());
      return out;
    };
    std::vector<double> g(xd.size(), 0.0);
    ref::unary_backward_ref<double>(c.op, double(p), xd.data(), r.data(), int64_t(xd.size()), g.data());
    CHECK(test::gradient_check(f, xd, r, g) <= 1e-7);
    // Torch.
    const Tensor fx = test::fixture_tensor(z, "x"), fr = test::fixture_tensor(z, "r");
    Tape tape;
    const Var vx = tape.input(fx, true);
    const Var vy = unary(tape, c.op, vx, p);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(c.fixture) + " y");
    tape.backward(vy, &fr);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, std::string(c.fixture) + " dx");
  }
}

TEST_CASE("elementwise: a Var used twice accumulates (x·x + x)") {
  Tape tape;
  const Tensor x = test::random_tensor({5}, 1);
  const Var vx = tape.input(x, true);
  const Var vy = add(tape, mul(tape, vx, vx), vx);
  tape.backward(vy);
  for (int i = 0; i < 5; ++i) CHECK(tape.grad(vx).data()[i] == doctest::Approx(2.0 * x.data()[i] + 1.0));
}

TEST_CASE("elementwise: 1 vs 2 threads bit for bit") {
  const Shape sa{4, 64, 512}, sb{4, 1, 512};  // (B, T, D) · (B, 1, D): above the parallel threshold
  const Tensor a = test::random_tensor(sa, 1), b = test::random_tensor(sb, 2), dy = test::random_tensor(sa, 3);
  const Broadcast bc = make_broadcast(sa, sb);
  for (BinaryOp op : kOps)
    test::check_threads_bitwise(
        [&](std::vector<float>& o) {
          o.assign(size_t(2 * sa.numel() + sb.numel()), 0.f);
          binary_forward_f32(op, a.data(), b.data(), bc, o.data());
          binary_backward_f32(op, a.data(), b.data(), dy.data(), bc, o.data() + sa.numel(), o.data() + 2 * sa.numel());
        },
        binary_op_name(op));
}
