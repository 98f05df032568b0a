// tests/kernels/test_loss.cpp — MSE / L1 losses: optimised vs reference, gradients vs central
// differences in double, tape ops vs torch F.mse_loss / F.l1_loss fixtures, 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include "kernels/autodiff/loss.h"
#include "kernels/ops/loss.h"
#include "kernels/ops/reference/loss_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

TEST_CASE("loss: optimised vs reference, values to ±1e4") {
  for (int64_t n : {1, 3, 17, 255, 1000, 50000})
    for (LossKind kind : {LossKind::Mse, LossKind::L1})
      for (Reduction red : {Reduction::Mean, Reduction::Sum}) {
        const Tensor a = test::wide_range_tensor({n}, 1), b = test::wide_range_tensor({n}, 2);
        const float got = loss_forward_f32(kind, red, a.data(), b.data(), n);
        const double want =
            ref::loss_forward_ref<double>(kind, red, test::to_double(a).data(), test::to_double(b).data(), n);
        INFO("n " << n << " kind " << int(kind) << " red " << int(red));
        CHECK(double(got) == doctest::Approx(want).epsilon(1e-7));
        Tensor da({n}), db({n}), dar({n}), dbr({n});
        loss_backward_f32(kind, red, a.data(), b.data(), n, 0.75f, da.data(), db.data());
        ref::loss_backward_ref<float>(kind, red, a.data(), b.data(), n, 0.75f, dar.data(), dbr.data());
        CHECK(test::compare(da, dar).relative() <= 1e-6);
        CHECK(test::compare(db, dbr).relative() <= 1e-6);
      }
}

TEST_CASE("loss: gradients vs central differences in double") {
  const size_t n = 23;
  for (LossKind kind : {LossKind::Mse, LossKind::L1})
    for (Reduction red : {Reduction::Mean, Reduction::Sum}) {
      const std::vector<double> ab = test::random_doubles(2 * n, 3);  // [a | b]; no a_i = b_i for L1's kink
      const std::vector<double> r = {1.3};
      const auto f = [&](const std::vector<double>& in) {
        return std::vector<double>{ref::loss_forward_ref<double>(kind, red, in.data(), in.data() + n, int64_t(n))};
      };
      std::vector<double> g(2 * n, 0.0);
      ref::loss_backward_ref<double>(kind, red, ab.data(), ab.data() + n, int64_t(n), 1.3, g.data(), g.data() + n);
      CHECK(test::gradient_check(f, ab, r, g) <= 1e-8);
    }
}

TEST_CASE("loss: tape ops vs torch fixtures") {
  struct Case {
    const char* name;
    bool mse;
    Reduction red;
  };
  for (Case c : {Case{"loss_mse_mean", true, Reduction::Mean}, Case{"loss_mse_sum", true, Reduction::Sum},
                 Case{"loss_l1_mean", false, Reduction::Mean}, Case{"loss_l1_sum", false, Reduction::Sum}}) {
    const auto z = test::open_kernel_fixture(c.name);
    const Tensor a = test::fixture_tensor(z, "a"), b = test::fixture_tensor(z, "b");
    Tape tape;
    const Var va = tape.input(a, true), vb = tape.input(b, true);
    const Var vy = c.mse ? mse_loss(tape, va, vb, c.red) : l1_loss(tape, va, vb, c.red);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y").reshape(Shape()), test::kForwardTol,
                      std::string(c.name) + " y");
    tape.backward(vy);
    test::check_close(tape.grad(va), test::fixture_tensor(z, "da"), test::kGradTol, std::string(c.name) + " da");
    test::check_close(tape.grad(vb), test::fixture_tensor(z, "db"), test::kGradTol, std::string(c.name) + " db");
  }
  Tape tape;
  CHECK_THROWS_WITH_AS(mse_loss(tape, tape.input(Tensor({2, 3}), true), tape.input(Tensor({3, 2}), true)),
                       doctest::Contains("differ"), std::invalid_argument);
}

TEST_CASE("loss: 1 vs 2 threads bit for bit") {
  const int64_t n = 200001;
  const Tensor a = test::random_tensor({n}, 1), b = test::random_tensor({n}, 2);
  for (LossKind kind : {LossKind::Mse, LossKind::L1})
    test::check_threads_bitwise(
        [&](std::vector<float>& o) {
          o.assign(size_t(2 * n + 1), 0.f);
          o[0] = loss_forward_f32(kind, Reduction::Mean, a.data(), b.data(), n);
          loss_backward_f32(kind, Reduction::Mean, a.data(), b.data(), n, 1.f, o.data() + 1, o.data() + 1 + n);
        },
        kind == LossKind::Mse ? "mse" : "l1");
}
