// tests/kernels/test_softmax.cpp — softmax: optimised rows vs the double reference (odd sizes,
// logits up to ±1e4, −inf entries), the reference backward vs central differences in double, the
// tape op vs F.softmax fixtures (tools/reference/fixtures_layer_norm.py), 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "kernels/autodiff/softmax.h"
#include "kernels/cpu.h"
#include "kernels/ops/reference/softmax_ref.h"
#include "kernels/ops/softmax.h"
#include "kernels/tape.h"
#include "tests/gradient_check.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;

namespace {

std::vector<double> to_double(const Tensor& t) {
  std::vector<double> v(size_t(t.numel()));
  for (int64_t i = 0; i < t.numel(); ++i) v[size_t(i)] = t.data()[i];
  return v;
}

struct Variant {
  const char* name;
  void (*forward)(const float*, int64_t, float*);
  void (*backward)(const float*, const float*, int64_t, float*);
  bool available;
};

std::vector<Variant> variants() {
  return {{"generic", softmax_row_generic, softmax_backward_row_generic, true},
          {"avx512", softmax_row_avx512, softmax_backward_row_avx512, isa_supported(Isa::Avx512)},
          {"avx2", softmax_row_avx2, softmax_backward_row_avx2, isa_supported(Isa::Avx2)}};
}

}  // namespace

TEST_CASE("softmax row kernels match the double reference (odd sizes, logits up to 1e4, -inf entries)") {
  uint64_t seed = 200;
  const float neg_inf = -std::numeric_limits<float>::infinity();
  for (const Variant& var : variants()) {
    if (!var.available) {
      MESSAGE("SKIP: softmax variant " << var.name << " not supported on this CPU");
      continue;
    }
    for (int64_t n : {1, 3, 17, 129, 255, 1000})
      for (float scale : {1.f, 30.f, 1e4f})
        for (bool masked : {false, true}) {
          CAPTURE(std::string(var.name));
          CAPTURE(n);
          CAPTURE(scale);
          CAPTURE(masked);
          const int64_t rows = 4;
          Tensor x = test::random_tensor({rows, n}, ++seed, -scale, scale);
          if (masked)  // every third entry masked, never a whole row (entry 1 of each row stays)
            for (int64_t i = 0; i < rows; ++i)
              for (int64_t j = 0; j < n; j += 3) x.at(i, j) = n > 1 ? neg_inf : x.at(i, j);
          const Tensor dy = test::random_tensor({rows, n}, ++seed);
          std::vector<double> xd = to_double(x), dyd = to_double(dy), yref(size_t(rows * n)), dxref(size_t(rows * n));
          softmax_forward_ref<double>(xd.data(), rows, n, yref.data());
          softmax_backward_ref<double>(yref.data(), dyd.data(), rows, n, dxref.data());
          Tensor y({rows, n}), dx = Tensor::full({rows, n}, 0.5f);  // the backward ADDS
          for (int64_t i = 0; i < rows; ++i) {
            var.forward(x.data() + i * n, n, y.data() + i * n);
            var.backward(y.data() + i * n, dy.data() + i * n, n, dx.data() + i * n);
          }
          std::vector<double> dxf = to_double(dx);
          for (double& v : dxf) v -= 0.5;
          const auto fr = test::compare(to_double(y).data(), yref.data(), rows * n);
          CHECK_MESSAGE(fr.max_abs_diff <= 1e-5 * fr.max_abs_ref, fr.str());
          const auto br = test::compare(dxf.data(), dxref.data(), rows * n);
          CHECK_MESSAGE(br.max_abs_diff <= 1e-4 * br.max_abs_ref + 1e-7, br.str());
          if (masked && n > 1)
            for (int64_t i = 0; i < rows; ++i) CHECK(y.at(i, 0) == 0.f);  // exactly 0, not tiny
          for (int64_t i = 0; i < rows; ++i) {
            double sum = 0;
            for (int64_t j = 0; j < n; ++j) sum += y.at(i, j);
            CHECK(sum == doctest::Approx(1.0).epsilon(1e-6));
          }
        }
    // In place (y = x), as attention uses it.
    Tensor x = test::random_tensor({1, 129}, 9, -5, 5), y({1, 129});
    var.forward(x.data(), 129, y.data());
    var.forward(x.data(), 129, x.data());
    CHECK(std::memcmp(x.data(), y.data(), 129 * sizeof(float)) == 0);
    // A row that is -inf everywhere, or holds a NaN, gives NaN (as torch), never a crash.
    Tensor bad = Tensor::full({1, 5}, neg_inf), out({1, 5});
    var.forward(bad.data(), 5, out.data());
    CHECK(std::isnan(out.at(0, 2)));
    bad = test::random_tensor({1, 20}, 10);
    bad.at(0, 17) = std::numeric_limits<float>::quiet_NaN();
    Tensor out2({1, 20});
    var.forward(bad.data(), 20, out2.data());
    CHECK(std::isnan(out2.at(0, 0)));
  }
}

TEST_CASE("softmax reference backward matches central differences in double") {
  for (int64_t n : {1, 2, 5, 40}) {
    CAPTURE(n);
    const int64_t rows = 3;
    std::vector<double> x = test::random_doubles(size_t(rows * n), 30 + uint64_t(n), -4, 4);
    std::vector<double> r = test::random_doubles(size_t(rows * n), 31);
    auto loss = [&](const std::vector<double>& xin) {
      std::vector<double> y(xin.size());
      softmax_forward_ref<double>(xin.data(), rows, n, y.data());
      double l = 0;
      for (size_t i = 0; i < y.size(); ++i) l += y[i] * r[i];
      return l;
    };
    std::vector<double> y(x.size()), dx(x.size(), 0.0);
    softmax_forward_ref<double>(x.data(), rows, n, y.data());
    softmax_backward_ref<double>(y.data(), r.data(), rows, n, dx.data());
    const std::vector<double> numeric = test::numeric_gradient(
        x, [&] { return loss(x); }, 1e-6);
    const auto rep = test::compare(dx.data(), numeric.data(), int64_t(x.size()));
    CHECK_MESSAGE(rep.max_abs_diff <= 1e-7 * rep.max_abs_ref + 1e-9, rep.str());
  }
}

TEST_CASE("softmax tape op matches F.softmax fixtures") {
  for (const char* name : {"softmax_129", "softmax_large_17", "softmax_masked_33"}) {
    CAPTURE(name);
    wf::NpzReader npz(test::fixture_path(std::string("kernels/") + name + ".npz"));
    const Tensor x = npz.read("x").to_tensor(), y_ref = npz.read("y").to_tensor(), r = npz.read("r").to_tensor(),
                 dx_ref = npz.read("dx").to_tensor();
    Tape tape;
    Var vx = tape.input(x, true);
    Var vy = softmax(tape, vx);
    tape.backward(vy, &r);
    const auto fr = test::compare(tape.value(vy), y_ref);
    CHECK_MESSAGE(fr.max_abs_diff <= 1e-5 * fr.max_abs_ref, fr.str());
    const auto br = test::compare(tape.grad(vx), dx_ref);
    CHECK_MESSAGE(br.max_abs_diff <= 1e-4 * br.max_abs_ref, br.str());
  }
}

TEST_CASE("softmax gives the same bits with 1 and 2 OpenMP threads") {
  const int64_t rows = 8 * 128, n = 129;  // the release's attention rows: 8 heads × 128 queries, 129 keys
  const Tensor x = test::random_tensor({rows, n}, 11, -8, 8), dy = test::random_tensor({rows, n}, 12);
  Tensor y[2] = {Tensor({rows, n}), Tensor({rows, n})}, dx[2] = {Tensor({rows, n}), Tensor({rows, n})};
  const int saved = omp_get_max_threads();
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    softmax_forward_f32(x.data(), rows, n, y[t].data());
    softmax_backward_f32(y[t].data(), dy.data(), rows, n, dx[t].data());
  }
  omp_set_num_threads(saved);
  CHECK(std::memcmp(y[0].data(), y[1].data(), size_t(rows * n) * sizeof(float)) == 0);
  CHECK(std::memcmp(dx[0].data(), dx[1].data(), size_t(rows * n) * sizeof(float)) == 0);
  MESSAGE("softmax variant: " << std::string(softmax_variant()));
}

TEST_CASE("softmax_rows: several strided rows at once give each row's softmax_row_f32 bits") {
  // 11 rows (two groups of four and three left over) of 129 logits (attention's 128 keys + the zero
  // key) in rows 136 floats apart; row 5 holds a NaN, row 6 is all −inf (both NaN rows out), row 2
  // has −inf entries (masked keys).
  const int64_t rows = 11, n = 129, ld = 136;
  Tensor x = test::random_tensor({rows, ld}, 31, -8.f, 8.f);
  const float inf = std::numeric_limits<float>::infinity();
  x.at(2, 3) = x.at(2, 100) = -inf;
  x.at(5, 17) = std::numeric_limits<float>::quiet_NaN();
  for (int64_t j = 0; j < n; ++j) x.at(6, j) = -inf;
  Tensor one = x.clone(), many = x.clone(), out({rows, ld});
  for (int64_t i = 0; i < rows; ++i) softmax_row_f32(&one.at(i, 0), n, &one.at(i, 0));
  softmax_rows_f32(x.data(), ld, rows, n, out.data(), ld);      // out of place
  softmax_rows_f32(many.data(), ld, rows, n, many.data(), ld);  // in place
  for (int64_t i = 0; i < rows; ++i) {
    CAPTURE(i);
    CHECK(std::memcmp(&one.at(i, 0), &out.at(i, 0), sizeof(float) * size_t(n)) == 0);
    CHECK(std::memcmp(&one.at(i, 0), &many.at(i, 0), sizeof(float) * size_t(n)) == 0);
  }
  CHECK(std::isnan(out.at(5, 0)));
  CHECK(std::isnan(out.at(6, 0)));
  CHECK(out.at(2, 3) == 0.f);
  double sum = 0;
  for (int64_t j = 0; j < n; ++j) sum += out.at(0, j);
  CHECK(std::fabs(sum - 1.0) <= 1e-5);
}

namespace {

struct ColumnVariant {
  const char* name;
  void (*columns)(float*, int64_t, int64_t, int64_t, bool, float*, float*);
  bool available;
};

std::vector<ColumnVariant> column_variants() {
  return {{"generic", softmax_columns_generic, true},
          {"avx512", softmax_columns_avx512, isa_supported(Isa::Avx512)},
          {"avx2", softmax_columns_avx2, isa_supported(Isa::Avx2)}};
}

}  // namespace

TEST_CASE("softmax columns (attention's transposed logits): e·(1/Σ) = the double reference's softmax of each column") {
  // Column c of x is one query's logits over `rows` keys; with zero_logit one more logit 0 (add_zero_attn).
  const float neg_inf = -std::numeric_limits<float>::infinity();
  uint64_t seed = 700;
  for (const ColumnVariant& var : column_variants()) {
    if (!var.available) {
      MESSAGE("SKIP: softmax columns variant " << var.name << " not supported on this CPU");
      continue;
    }
    for (int64_t rows : {1, 3, 17, 128, 129})
      for (int64_t cols : {1, 5, 16, 29, 32})
        for (bool zero_logit : {false, true})
          for (float scale : {1.f, 30.f, 1e4f}) {
            CAPTURE(std::string(var.name));
            CAPTURE(rows);
            CAPTURE(cols);
            CAPTURE(zero_logit);
            CAPTURE(scale);
            const int64_t ld = 32;
            Tensor x = test::random_tensor({rows, ld}, ++seed, -scale, scale);
            for (int64_t r = 0; r < rows; r += 4)  // masked keys; every column keeps a finite logit unless rows = 1
              for (int64_t c = 0; c < cols; ++c)
                if (rows > 1 && (r + c) % 3 == 0) x.at(r, c) = neg_inf;
            // The reference: each column as a row (plus the zero logit), softmaxed in double.
            const int64_t n = rows + (zero_logit ? 1 : 0);
            std::vector<double> rows_d(size_t(cols * n)), ref(size_t(cols * n));
            for (int64_t c = 0; c < cols; ++c) {
              for (int64_t r = 0; r < rows; ++r) rows_d[size_t(c * n + r)] = x.at(r, c);
              if (zero_logit) rows_d[size_t(c * n + rows)] = 0.0;
            }
            softmax_forward_ref<double>(rows_d.data(), cols, n, ref.data());
            Tensor inv({ld}), ze({ld});
            var.columns(x.data(), ld, rows, cols, zero_logit, inv.data(), ze.data());
            std::vector<double> got(size_t(cols * n));
            bool dead_zero = true;
            for (int64_t c = 0; c < ld; ++c) {
              if (c >= cols) {
                for (int64_t r = 0; r < rows; ++r) dead_zero = dead_zero && x.at(r, c) == 0.f;
                dead_zero = dead_zero && inv.at(c) == 0.f && ze.at(c) == 0.f;
                continue;
              }
              for (int64_t r = 0; r < rows; ++r) got[size_t(c * n + r)] = double(x.at(r, c)) * double(inv.at(c));
              if (zero_logit)
                got[size_t(c * n + rows)] = double(ze.at(c)) * double(inv.at(c));
              else
                CHECK(ze.at(c) == 0.f);
            }
            CHECK(dead_zero);
            const auto cmp = test::compare(got.data(), ref.data(), cols * n);
            CHECK_MESSAGE(cmp.max_abs_diff <= 1e-5 * cmp.max_abs_ref, cmp.str());
          }
  }
}

TEST_CASE("softmax columns: a column with a NaN, a +inf or only -inf logits is NaN, as torch's softmax row") {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (const ColumnVariant& var : column_variants()) {
    if (!var.available) continue;
    CAPTURE(std::string(var.name));
    const int64_t rows = 9, ld = 16;
    Tensor x = test::random_tensor({rows, ld}, 31);
    x.at(4, 0) = nan;                                      // column 0: one NaN
    x.at(2, 1) = inf;                                      // column 1: +inf
    for (int64_t r = 0; r < rows; ++r) x.at(r, 2) = -inf;  // column 2: every key masked
    Tensor inv({ld}), ze({ld});
    var.columns(x.data(), ld, rows, 4, false, inv.data(), ze.data());
    for (int64_t c = 0; c < 3; ++c) {
      CAPTURE(c);
      bool any_nan = std::isnan(inv.at(c));
      for (int64_t r = 0; r < rows; ++r) any_nan = any_nan || std::isnan(x.at(r, c) * inv.at(c));
      CHECK(any_nan);
    }
    CHECK(std::isfinite(inv.at(3)));
    // With the zero logit, a column of masked keys is the zero key's alone: every e is 0, Σ = 1.
    Tensor y = Tensor::full({rows, ld}, -inf);
    var.columns(y.data(), ld, rows, 1, true, inv.data(), ze.data());
    CHECK(inv.at(0) == 1.f);
    CHECK(ze.at(0) == 1.f);
    for (int64_t r = 0; r < rows; ++r) CHECK(y.at(r, 0) == 0.f);
  }
}
