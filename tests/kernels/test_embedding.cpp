// tests/kernels/test_embedding.cpp — the sinusoidal embeddings: kernels vs the double formulas, the time
// embedding's gradient vs central differences in double, both vs the release's torch formulas (fixtures),
// and thread independence.
#include <doctest/doctest.h>

#include <cmath>

#include "kernels/autodiff/embedding.h"
#include "kernels/ops/embedding.h"
#include "kernels/ops/reference/embedding_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

TEST_CASE("positional encoding: float32 table vs the double formula") {
  const int64_t max_len = 1000, d = 512;
  const Tensor pe = positional_encoding_table(max_len, d);
  std::vector<double> pr(size_t(max_len * d));
  ref::positional_encoding_ref<double>(max_len, d, pr.data());
  // torch forms pos·div in float32: the argument carries a relative error ≈ 2^-24 (and div its own
  // float32 rounding), so the error grows with pos: |Δ| ≤ 3·2^-24·pos·div + 2^-24, div ≤ 1.
  double worst = 0;
  for (int64_t pos = 0; pos < max_len; ++pos)
    for (int64_t j = 0; j < d; ++j) {
      const double bound = 3.0 * std::ldexp(1.0, -24) * double(pos) + std::ldexp(1.0, -24);
      worst = std::fmax(worst, std::fabs(double(pe.at(pos, j)) - pr[size_t(pos * d + j)]) / bound);
    }
  INFO("worst error / bound " << worst);
  CHECK(worst <= 1.0);
  CHECK_THROWS_AS(positional_encoding_table(4, 3), std::invalid_argument);
}

TEST_CASE("timestep embedding: float32 kernel vs double formula, gradient vs central differences") {
  for (int64_t dim : {4, 16, 256}) {
    const std::vector<double> t = {0.0, 0.1, 0.5, 0.999, 2.5};
    std::vector<float> tf(t.begin(), t.end());
    std::vector<float> y(t.size() * size_t(dim));
    std::vector<double> yr(y.size());
    timestep_embedding_forward_f32(tf.data(), int64_t(t.size()), dim, y.data());
    ref::timestep_embedding_forward_ref<double>(t.data(), int64_t(t.size()), dim, yr.data());
    for (size_t i = 0; i < y.size(); ++i) CHECK(std::fabs(double(y[i]) - yr[i]) <= 1e-6);
    const std::vector<double> r = test::random_doubles(y.size(), 3);
    const auto f = [&](const std::vector<double>& in) {
      std::vector<double> out(in.size() * size_t(dim));
      ref::timestep_embedding_forward_ref<double>(in.data(), int64_t(in.size()), dim, out.data());
      return out;
    };
    std::vector<double> g(t.size(), 0.0);
    ref::timestep_embedding_backward_ref<double>(t.data(), r.data(), int64_t(t.size()), dim, g.data());
    CHECK(test::gradient_check(f, t, r, g) <= 1e-8);
    // The float kernel's backward against the double reference's.
    std::vector<float> rf(r.begin(), r.end()), gf(t.size(), 0.f);
    timestep_embedding_backward_f32(tf.data(), rf.data(), int64_t(t.size()), dim, gf.data());
    for (size_t i = 0; i < t.size(); ++i) CHECK(double(gf[i]) == doctest::Approx(g[i]).epsilon(1e-5).scale(1.0));
  }
}

TEST_CASE("embeddings vs the release's torch formulas (fixtures)") {
  {
    const auto z = test::open_kernel_fixture("embed_positional_5000x512");
    const std::vector<int64_t> positions = test::fixture_ints(z, "positions");
    const Tensor want = test::fixture_tensor(z, "y");
    const Tensor pe = positional_encoding_table(5000, 512);
    Tensor got(want.shape());
    for (size_t i = 0; i < positions.size(); ++i)
      for (int64_t j = 0; j < 512; ++j) got.at(int64_t(i), j) = pe.at(positions[i], j);
    // Rows up to 128 (the window) within the required 1e-5·max|ref|; far rows (1000, 4999) have
    // arguments up to 5000 rad where one float32 ulp of pos·div is 5e-4, and torch's float32 exp may
    // differ from ours by an ulp there, so they are checked on their own at that float32 resolution.
    const int64_t window_rows = 9;  // positions[0..8] ≤ 128
    test::check_close(got.slice(0, 0, window_rows), want.slice(0, 0, window_rows), test::kForwardTol,
                      "positional encoding, window rows");
    for (size_t i = size_t(window_rows); i < positions.size(); ++i) {
      double worst = 0;
      for (int64_t j = 0; j < 512; ++j)
        worst = std::fmax(worst, std::fabs(got.at(int64_t(i), j) - want.at(int64_t(i), j)));
      INFO("position " << positions[i] << ": max|diff| " << worst);
      CHECK(worst <= 2.0 * std::ldexp(1.0, -24) * double(positions[i]) * 2.0);
    }
  }
  {
    const auto z = test::open_kernel_fixture("embed_timestep_256");
    const Tensor t = test::fixture_tensor(z, "t"), r = test::fixture_tensor(z, "r");
    Tape tape;
    const Var vt = tape.input(t, true);
    const Var vy = timestep_embedding(tape, vt, 256);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, "timestep embedding y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vt), test::fixture_tensor(z, "dt"), test::kGradTol, "timestep embedding dt");
  }
}

TEST_CASE("positional encoding: 1 vs 2 threads bit for bit") {
  test::check_threads_bitwise(
      [](std::vector<float>& o) {
        o.assign(size_t(5000 * 512), 0.f);
        positional_encoding_f32(5000, 512, o.data());
      },
      "positional encoding 5000 × 512");
}
