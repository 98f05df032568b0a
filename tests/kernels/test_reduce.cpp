// tests/kernels/test_reduce.cpp — sum / mean: optimised vs reference, backward vs central differences in
// double, tape ops vs torch fixtures, 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include "kernels/autodiff/reduce.h"
#include "kernels/ops/reduce.h"
#include "kernels/ops/reference/reduce_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

TEST_CASE("reduce: optimised vs reference over last, middle and first dims, values to ±1e4") {
  for (int64_t n : {1, 3, 17, 255, 1000})
    for (auto [outer, inner] : {std::pair<int64_t, int64_t>{1, 1}, {3, 1}, {1, 17}, {5, 3}})
      for (bool is_mean : {false, true}) {
        const Tensor x = test::wide_range_tensor({outer * n * inner}, 1 + n);
        Tensor y({outer * inner}), yr({outer * inner});
        reduce_dim_forward_f32(x.data(), outer, n, inner, is_mean, y.data());
        ref::reduce_dim_forward_ref<float>(x.data(), outer, n, inner, is_mean, yr.data());
        INFO("outer " << outer << " n " << n << " inner " << inner << " mean " << is_mean);
        // Both sum in double in the same order: identical.
        CHECK(test::compare(y, yr).max_abs_diff == 0.0);
        const Tensor dy = test::random_tensor({outer * inner}, 2);
        Tensor dx({x.numel()}), dxr({x.numel()});
        reduce_dim_backward_f32(dy.data(), outer, n, inner, is_mean, dx.data());
        ref::reduce_dim_backward_ref<float>(dy.data(), outer, n, inner, is_mean, dxr.data());
        CHECK(test::compare(dx, dxr).max_abs_diff == 0.0);  // both add dy/n, correctly rounded
      }
  // Full reduction: blocked double sums vs one double sum.
  const Tensor big = test::wide_range_tensor({100003}, 9);
  double exact = 0;
  for (int64_t i = 0; i < big.numel(); ++i) exact += double(big.data()[i]);
  CHECK(double(reduce_all_forward_f32(big.data(), big.numel(), false)) == doctest::Approx(exact).epsilon(1e-7));
  CHECK(double(reduce_all_forward_f32(big.data(), big.numel(), true)) ==
        doctest::Approx(exact / double(big.numel())).epsilon(1e-7));
}

TEST_CASE("reduce: backward vs central differences in double") {
  const int64_t outer = 2, n = 5, inner = 3;
  const std::vector<double> x = test::random_doubles(size_t(outer * n * inner), 1),
                            r = test::random_doubles(size_t(outer * inner), 2);
  for (bool is_mean : {false, true}) {
    const auto f = [&](const std::vector<double>& in) {
      std::vector<double> y(size_t(outer * inner));
      ref::reduce_dim_forward_ref<double>(in.data(), outer, n, inner, is_mean, y.data());
      return y;
    };
    std::vector<double> g(x.size(), 0.0);
    ref::reduce_dim_backward_ref<double>(r.data(), outer, n, inner, is_mean, g.data());
    CHECK(test::gradient_check(f, x, r, g) <= 1e-8);
  }
}

TEST_CASE("reduce: tape ops vs torch fixtures") {
  for (const char* name : {"reduce_sum_dim1", "reduce_mean_last_keep", "reduce_sum_dim0"}) {
    const auto z = test::open_kernel_fixture(name);
    const Tensor x = test::fixture_tensor(z, "x"), r = test::fixture_tensor(z, "r");
    const std::vector<int64_t> p = test::fixture_ints(z, "params");
    Tape tape;
    const Var vx = tape.input(x, true);
    const bool is_mean = std::string(name).find("mean") != std::string::npos;
    const Var vy = is_mean ? mean(tape, vx, int(p[0]), p[1] != 0) : sum(tape, vx, int(p[0]), p[1] != 0);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(name) + " y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, std::string(name) + " dx");
  }
  for (const char* name : {"reduce_sum_all", "reduce_mean_all"}) {
    const auto z = test::open_kernel_fixture(name);
    const Tensor x = test::fixture_tensor(z, "x");
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = std::string(name) == "reduce_mean_all" ? mean_all(tape, vx) : sum_all(tape, vx);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y").reshape(Shape()), test::kForwardTol,
                      std::string(name) + " y");
    tape.backward(vy);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, std::string(name) + " dx");
  }
}

TEST_CASE("reduce: bad dim is a clear error") {
  Tape tape;
  const Var vx = tape.input(Tensor({2, 3}), true);
  CHECK_THROWS_WITH_AS(sum(tape, vx, 2), doctest::Contains("dim 2 out of range"), std::invalid_argument);
}

TEST_CASE("reduce: 1 vs 2 threads bit for bit") {
  const Tensor x = test::random_tensor({64, 300, 40}, 3);
  test::check_threads_bitwise(
      [&](std::vector<float>& o) {
        o.assign(size_t(64 * 40 + 64 * 300 + 2), 0.f);
        reduce_dim_forward_f32(x.data(), 64, 300, 40, true, o.data());
        reduce_dim_forward_f32(x.data(), 64 * 300, 40, 1, false, o.data() + 64 * 40);
        o[size_t(64 * 40 + 64 * 300)] = reduce_all_forward_f32(x.data(), x.numel(), false);
        o[size_t(64 * 40 + 64 * 300 + 1)] = reduce_all_forward_f32(x.data(), x.numel(), true);
      },
      "reductions");
}
