// tests/kernels/test_linear.cpp — the linear layer: optimised (gemm_f32) vs the naive reference, the
// input gradient vs central differences in double, the tape op vs torch nn.Linear fixtures, and
// 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include "kernels/autodiff/linear.h"
#include "kernels/ops/linear.h"
#include "kernels/ops/reference/linear_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

TEST_CASE("linear: optimised vs reference on odd sizes and values to ±1e4") {
  struct Dims {
    int64_t rows, in, out;
  };
  for (Dims d : {Dims{1, 1, 1}, Dims{3, 17, 5}, Dims{17, 3, 255}, Dims{255, 33, 17}, Dims{5, 1000, 3}}) {
    const Tensor x = test::wide_range_tensor({d.rows, d.in}, 1 + d.in);
    const Tensor w = test::random_tensor({d.out, d.in}, 2 + d.out), b = test::random_tensor({d.out}, 3);
    Tensor y({d.rows, d.out}), yr({d.rows, d.out});
    linear_forward_f32(x.data(), w.data(), b.data(), d.rows, d.in, d.out, y.data());
    // The reference in double, rounded: the float GEMM must agree to float32 accuracy.
    std::vector<double> xd = test::to_double(x), wd = test::to_double(w), bd = test::to_double(b);
    std::vector<double> yd(size_t(d.rows * d.out));
    ref::linear_forward_ref<double>(xd.data(), wd.data(), bd.data(), d.rows, d.in, d.out, yd.data());
    for (int64_t i = 0; i < yr.numel(); ++i) yr.data()[i] = float(yd[size_t(i)]);
    // Sums of K terms in float32: error ≤ K·ε·Σ|x·w|; relative to max|y| this stays far below 1e-5
    // only for moderate K, so bound it by the sum of magnitudes explicitly.
    double worst = 0;
    for (int64_t r = 0; r < d.rows; ++r)
      for (int64_t o = 0; o < d.out; ++o) {
        double mag = std::fabs(bd[size_t(o)]);
        for (int64_t k = 0; k < d.in; ++k) mag += std::fabs(xd[size_t(r * d.in + k)] * wd[size_t(o * d.in + k)]);
        const double err = std::fabs(double(y.at(r, o)) - yd[size_t(r * d.out + o)]);
        worst = std::fmax(worst, err / (double(d.in + 1) * 1.2e-7 * mag + 1e-30));
      }
    INFO("rows " << d.rows << " in " << d.in << " out " << d.out << ": worst error / (K·ε·Σ|x·w|) = " << worst);
    CHECK(worst <= 1.0);

    Tensor dx({d.rows, d.in});
    const Tensor dy = test::random_tensor({d.rows, d.out}, 9);
    linear_backward_input_f32(dy.data(), w.data(), d.rows, d.in, d.out, dx.data());
    std::vector<double> dyd = test::to_double(dy), dxd(size_t(d.rows * d.in), 0.0);
    ref::linear_backward_input_ref<double>(dyd.data(), wd.data(), d.rows, d.in, d.out, dxd.data());
    Tensor dxr({d.rows, d.in});
    for (int64_t i = 0; i < dxr.numel(); ++i) dxr.data()[i] = float(dxd[size_t(i)]);
    const test::DiffReport rep = test::compare(dx, dxr);
    INFO("backward: " << rep.str());
    CHECK(rep.relative() <= 1e-5);
  }
}

TEST_CASE("linear: input gradient vs central differences in double") {
  const int64_t rows = 3, in = 7, out = 5;
  const std::vector<double> x = test::random_doubles(size_t(rows * in), 1),
                            w = test::random_doubles(size_t(out * in), 2), b = test::random_doubles(size_t(out), 3),
                            r = test::random_doubles(size_t(rows * out), 4);
  const auto f = [&](const std::vector<double>& xin) {
    std::vector<double> y(size_t(rows * out));
    ref::linear_forward_ref<double>(xin.data(), w.data(), b.data(), rows, in, out, y.data());
    return y;
  };
  std::vector<double> g(size_t(rows * in), 0.0);
  ref::linear_backward_input_ref<double>(r.data(), w.data(), rows, in, out, g.data());
  CHECK(test::gradient_check(f, x, r, g) <= 1e-8);
}

TEST_CASE("linear: tape op vs torch nn.Linear fixtures") {
  for (const char* name : {"linear_2d", "linear_3d", "linear_nobias"}) {
    const auto z = test::open_kernel_fixture(name);
    const Tensor x = test::fixture_tensor(z, "x"), w = test::fixture_tensor(z, "weight"),
                 r = test::fixture_tensor(z, "r");
    const Tensor b = z.has("bias") ? test::fixture_tensor(z, "bias") : Tensor();
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = linear(tape, vx, w, b);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(name) + " y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, std::string(name) + " dx");
  }
}

TEST_CASE("linear: bad shapes are clear errors") {
  Tape tape;
  const Var vx = tape.input(Tensor({4, 6}), true);
  CHECK_THROWS_WITH_AS(linear(tape, vx, Tensor({3, 5})), doctest::Contains("in_features 5"), std::invalid_argument);
  CHECK_THROWS_AS(linear(tape, vx, Tensor({3, 6}), Tensor({4})), std::invalid_argument);
  CHECK_THROWS_AS(linear(tape, vx, Tensor({3, 6, 1})), std::invalid_argument);
}

TEST_CASE("linear: 1 vs 2 threads bit for bit") {
  const int64_t rows = 256, in = 96, out = 130;
  const Tensor x = test::random_tensor({rows, in}, 5), w = test::random_tensor({out, in}, 6),
               b = test::random_tensor({out}, 7);
  const Tensor dy = test::random_tensor({rows, out}, 8);
  test::check_threads_bitwise(
      [&](std::vector<float>& o) {
        o.assign(size_t(rows * out + rows * in), 0.f);
        linear_forward_f32(x.data(), w.data(), b.data(), rows, in, out, o.data());
        linear_backward_input_f32(dy.data(), w.data(), rows, in, out, o.data() + rows * out);
      },
      "linear forward + backward");
}
