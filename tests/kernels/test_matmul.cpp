// tests/kernels/test_matmul.cpp — batched matmul: optimised vs reference for every transpose
// combination and shared operands, gradients vs central differences in double, the tape op vs torch
// torch.matmul fixtures, and 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include "kernels/autodiff/matmul.h"
#include "kernels/ops/matmul.h"
#include "kernels/ops/reference/matmul_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

namespace {
BmmShape make(int64_t batch, int64_t M, int64_t N, int64_t K, bool ta, bool tb, bool shared_b) {
  BmmShape s;
  s.batch = batch, s.M = M, s.N = N, s.K = K;
  s.ta = ta ? Trans::Yes : Trans::No;
  s.tb = tb ? Trans::Yes : Trans::No;
  s.stride_a = M * K;
  s.stride_b = shared_b ? 0 : K * N;
  return s;
}
}  // namespace

TEST_CASE("matmul: optimised vs reference, all transposes, shared B, odd sizes") {
  for (int64_t M : {1, 3, 17}) {
    for (int64_t K : {1, 17, 255}) {
      for (int combo = 0; combo < 8; ++combo) {
        const BmmShape s = make(3, M, 5, K, combo & 1, combo & 2, combo & 4);
        const Tensor A = test::random_tensor({s.batch * s.M * s.K}, 1 + combo);
        const Tensor B = test::random_tensor({(s.stride_b ? s.batch : 1) * s.K * s.N}, 2 + combo);
        const Tensor dC = test::random_tensor({s.batch * s.M * s.N}, 3 + combo);
        Tensor C({s.batch * s.M * s.N}), Cr({s.batch * s.M * s.N});
        Tensor dA({A.numel()}), dB({B.numel()}), dAr({A.numel()}), dBr({B.numel()});
        bmm_forward_f32(s, A.data(), B.data(), C.data());
        bmm_backward_f32(s, A.data(), B.data(), dC.data(), dA.data(), dB.data());
        // Reference in double.
        std::vector<double> a = test::to_double(A), b = test::to_double(B), dc = test::to_double(dC);
        std::vector<double> c(size_t(C.numel())), da(size_t(A.numel()), 0.0), db(size_t(B.numel()), 0.0);
        ref::bmm_forward_ref<double>(s, a.data(), b.data(), c.data());
        ref::bmm_backward_ref<double>(s, a.data(), b.data(), dc.data(), da.data(), db.data());
        for (int64_t i = 0; i < C.numel(); ++i) Cr.data()[i] = float(c[size_t(i)]);
        for (int64_t i = 0; i < A.numel(); ++i) dAr.data()[i] = float(da[size_t(i)]);
        for (int64_t i = 0; i < B.numel(); ++i) dBr.data()[i] = float(db[size_t(i)]);
        INFO("M " << M << " K " << K << " ta " << (combo & 1) << " tb " << ((combo >> 1) & 1) << " shared_b "
                  << ((combo >> 2) & 1));
        // Sums of up to 255·3 products of values in [−1, 1]: float32 error stays ≤ ~1e-5 of the largest.
        CHECK(test::compare(C, Cr).relative() <= 1e-5);
        CHECK(test::compare(dA, dAr).relative() <= 1e-5);
        CHECK(test::compare(dB, dBr).relative() <= 1e-5);
      }
    }
  }
}

TEST_CASE("matmul: gradients vs central differences in double") {
  for (int combo = 0; combo < 8; ++combo) {
    const BmmShape s = make(2, 3, 4, 5, combo & 1, combo & 2, combo & 4);
    const size_t na = size_t(s.batch * s.M * s.K), nb = size_t((s.stride_b ? s.batch : 1) * s.K * s.N);
    std::vector<double> ab = test::random_doubles(na + nb, 10 + combo);  // [a | b] packed: one input vector
    const std::vector<double> r = test::random_doubles(size_t(s.batch * s.M * s.N), 20 + combo);
    const auto f = [&](const std::vector<double>& in) {
      std::vector<double> c(r.size());
      ref::bmm_forward_ref<double>(s, in.data(), in.data() + na, c.data());
      return c;
    };
    std::vector<double> g(na + nb, 0.0);
    ref::bmm_backward_ref<double>(s, ab.data(), ab.data() + na, r.data(), g.data(), g.data() + na);
    INFO("combo " << combo);
    CHECK(test::gradient_check(f, ab, r, g) <= 1e-8);
  }
}

TEST_CASE("matmul: tape op vs torch.matmul fixtures") {
  for (const char* name : {"matmul_batched", "matmul_transposed", "matmul_trans_b", "matmul_shared_b"}) {
    const auto z = test::open_kernel_fixture(name);
    const Tensor a = test::fixture_tensor(z, "a"), b = test::fixture_tensor(z, "b"), r = test::fixture_tensor(z, "r");
    const std::vector<int64_t> tr = test::fixture_ints(z, "transpose");
    Tape tape;
    const Var va = tape.input(a, true), vb = tape.input(b, true);
    const Var vy = matmul(tape, va, vb, tr[0] != 0, tr[1] != 0);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(name) + " y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(va), test::fixture_tensor(z, "da"), test::kGradTol, std::string(name) + " da");
    test::check_close(tape.grad(vb), test::fixture_tensor(z, "db"), test::kGradTol, std::string(name) + " db");
  }
}

TEST_CASE("matmul: mismatched shapes are clear errors") {
  Tape tape;
  const Var a = tape.input(Tensor({2, 3, 4}), true), b = tape.input(Tensor({2, 5, 6}), true),
            c = tape.input(Tensor({3, 4, 6}), true);
  CHECK_THROWS_WITH_AS(matmul(tape, a, b), doctest::Contains("inner dimensions"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(matmul(tape, a, c), doctest::Contains("batch dims"), std::invalid_argument);
}

TEST_CASE("matmul: 1 vs 2 threads bit for bit") {
  const BmmShape s = make(8, 128, 129, 64, false, true, false);
  const Tensor A = test::random_tensor({s.batch * s.M * s.K}, 1), B = test::random_tensor({s.batch * s.K * s.N}, 2);
  const Tensor dC = test::random_tensor({s.batch * s.M * s.N}, 3);
  test::check_threads_bitwise(
      [&](std::vector<float>& o) {
        const int64_t nc = s.batch * s.M * s.N, na = A.numel();
        o.assign(size_t(nc + na + B.numel()), 0.f);
        bmm_forward_f32(s, A.data(), B.data(), o.data());
        bmm_backward_f32(s, A.data(), B.data(), dC.data(), o.data() + nc, o.data() + nc + na);
      },
      "bmm forward + backward");
}
