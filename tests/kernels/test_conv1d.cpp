// tests/kernels/test_conv1d.cpp — 1-D convolution: optimised (GEMM kernel-1 path and direct general
// path) vs the naive reference, input gradient vs central differences in double, the tape op vs torch
// F.conv1d / nn.Conv1d fixtures, errors, and 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include "kernels/autodiff/conv1d.h"
#include "kernels/ops/conv1d.h"
#include "kernels/ops/reference/conv1d_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

namespace {
Conv1dShape shape_of(int64_t N, int64_t Cin, int64_t L, int64_t Cout, int64_t k, int64_t stride, int64_t pad,
                     int64_t dil) {
  Conv1dShape s;
  s.N = N, s.Cin = Cin, s.L = L, s.Cout = Cout, s.k = k, s.stride = stride, s.padding = pad, s.dilation = dil;
  return s;
}
const Conv1dShape kShapes[] = {
    shape_of(1, 1, 1, 1, 1, 1, 0, 1),    shape_of(2, 3, 17, 5, 1, 1, 0, 1),  // pointwise (GEMM path)
    shape_of(1, 17, 255, 3, 1, 1, 0, 1), shape_of(2, 3, 17, 4, 3, 1, 1, 1),  // general
    shape_of(1, 5, 255, 2, 5, 2, 2, 1),  shape_of(3, 2, 17, 3, 3, 3, 0, 2),
    shape_of(1, 3, 1000, 2, 1, 2, 1, 1),  // k = 1 with stride / padding: the general path
};
}  // namespace

TEST_CASE("conv1d: optimised vs reference (values to ±1e4)") {
  for (const Conv1dShape& s : kShapes) {
    const int64_t lout = s.out_len();
    const Tensor x = test::wide_range_tensor({s.N * s.Cin * s.L}, 1),
                 w = test::random_tensor({s.Cout * s.Cin * s.k}, 2), b = test::random_tensor({s.Cout}, 3),
                 dy = test::random_tensor({s.N * s.Cout * lout}, 4);
    Tensor y({s.N * s.Cout * lout}), yr({y.numel()}), dx({x.numel()}), dxr({x.numel()});
    conv1d_forward_f32(s, x.data(), w.data(), b.data(), y.data());
    conv1d_backward_input_f32(s, dy.data(), w.data(), dx.data());
    const std::vector<double> xd = test::to_double(x), wd = test::to_double(w), bd = test::to_double(b),
                              dyd = test::to_double(dy);
    std::vector<double> yd(size_t(y.numel())), dxd(size_t(x.numel()), 0.0);
    ref::conv1d_forward_ref<double>(s, xd.data(), wd.data(), bd.data(), yd.data());
    ref::conv1d_backward_input_ref<double>(s, dyd.data(), wd.data(), dxd.data());
    for (int64_t i = 0; i < y.numel(); ++i) yr.data()[i] = float(yd[size_t(i)]);
    for (int64_t i = 0; i < x.numel(); ++i) dxr.data()[i] = float(dxd[size_t(i)]);
    INFO("N " << s.N << " Cin " << s.Cin << " L " << s.L << " Cout " << s.Cout << " k " << s.k << " stride " << s.stride
              << " pad " << s.padding << " dil " << s.dilation << ": y " << test::compare(y, yr).str() << ", dx "
              << test::compare(dx, dxr).str());
    CHECK(test::compare(y, yr).relative() <= 1e-5);
    CHECK(test::compare(dx, dxr).relative() <= 1e-5);
  }
}

TEST_CASE("conv1d: input gradient vs central differences in double") {
  for (const Conv1dShape& s : {shape_of(2, 3, 11, 4, 3, 2, 1, 2), shape_of(1, 4, 9, 3, 1, 1, 0, 1)}) {
    const std::vector<double> x = test::random_doubles(size_t(s.N * s.Cin * s.L), 1),
                              w = test::random_doubles(size_t(s.Cout * s.Cin * s.k), 2),
                              b = test::random_doubles(size_t(s.Cout), 3),
                              r = test::random_doubles(size_t(s.N * s.Cout * s.out_len()), 4);
    const auto f = [&](const std::vector<double>& in) {
      std::vector<double> y(r.size());
      ref::conv1d_forward_ref<double>(s, in.data(), w.data(), b.data(), y.data());
      return y;
    };
    std::vector<double> g(x.size(), 0.0);
    ref::conv1d_backward_input_ref<double>(s, r.data(), w.data(), g.data());
    CHECK(test::gradient_check(f, x, r, g) <= 1e-8);
  }
}

TEST_CASE("conv1d: tape op vs torch fixtures") {
  for (const char* name : {"conv1d_general", "conv1d_k5_pad2", "conv1d_pointwise"}) {
    const auto z = test::open_kernel_fixture(name);
    const Tensor x = test::fixture_tensor(z, "x"), w = test::fixture_tensor(z, "weight"),
                 r = test::fixture_tensor(z, "r");
    const Tensor b = z.has("bias") ? test::fixture_tensor(z, "bias") : Tensor();
    const std::vector<int64_t> p = test::fixture_ints(z, "params");
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = conv1d(tape, vx, w, b, p[0], p[1], p[2]);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(name) + " y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, std::string(name) + " dx");
  }
}

TEST_CASE("conv1d: bad shapes are clear errors") {
  Tape tape;
  const Var vx = tape.input(Tensor({1, 3, 4}), true);
  CHECK_THROWS_WITH_AS(conv1d(tape, vx, Tensor({2, 4, 1})), doctest::Contains("channels"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(conv1d(tape, vx, Tensor({2, 3, 7})), doctest::Contains("does not fit"), std::invalid_argument);
  CHECK_THROWS_AS(conv1d(tape, vx, Tensor({2, 3, 1}), Tensor(), 0), std::invalid_argument);
}

TEST_CASE("conv1d: 1 vs 2 threads bit for bit") {
  for (const Conv1dShape& s : {shape_of(4, 32, 128, 32, 3, 1, 1, 1), shape_of(4, 9, 256, 32, 1, 1, 0, 1)}) {
    const int64_t lout = s.out_len();
    const Tensor x = test::random_tensor({s.N * s.Cin * s.L}, 1), w = test::random_tensor({s.Cout * s.Cin * s.k}, 2),
                 b = test::random_tensor({s.Cout}, 3), dy = test::random_tensor({s.N * s.Cout * lout}, 4);
    test::check_threads_bitwise(
        [&](std::vector<float>& o) {
          o.assign(size_t(s.N * s.Cout * lout + x.numel()), 0.f);
          conv1d_forward_f32(s, x.data(), w.data(), b.data(), o.data());
          conv1d_backward_input_f32(s, dy.data(), w.data(), o.data() + s.N * s.Cout * lout);
        },
        "conv1d k " + std::to_string(s.k));
  }
}
