// tests/kernels/test_layer_norm.cpp — layer norm: optimised row kernels vs the double reference,
// the reference backward vs central differences in double, the tape op vs nn.LayerNorm fixtures
// (tools/reference/fixtures_layer_norm.py), and 1 vs 2 OpenMP threads bit for bit.
#include <doctest/doctest.h>
#include <omp.h>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/autodiff/layer_norm.h"
#include "kernels/cpu.h"
#include "kernels/ops/layer_norm.h"
#include "kernels/ops/reference/layer_norm_ref.h"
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

using RowForward = LayerNormRowStats (*)(const float*, int64_t, const float*, const float*, float, float*);
using RowBackward = void (*)(const float*, const LayerNormRowStats&, const float*, int64_t, const float*, float*);

struct Variant {
  const char* name;
  RowForward forward;
  RowBackward backward;
  bool available;
};

std::vector<Variant> variants() {
  return {{"generic", layer_norm_forward_row_generic, layer_norm_backward_row_generic, true},
          {"avx512", layer_norm_forward_row_avx512, layer_norm_backward_row_avx512, isa_supported(Isa::Avx512)},
          {"avx2", layer_norm_forward_row_avx2, layer_norm_backward_row_avx2, isa_supported(Isa::Avx2)}};
}

}  // namespace

TEST_CASE("layer_norm row kernels match the double reference (odd sizes, values up to 1e4)") {
  uint64_t seed = 100;
  for (const Variant& var : variants()) {
    if (!var.available) {
      MESSAGE("SKIP: layer norm variant " << var.name << " not supported on this CPU");
      continue;
    }
    for (int64_t d : {1, 3, 17, 255, 512, 1000, 1024})
      for (float scale : {1.f, 1e4f})
        for (float offset : {0.f, 1e3f})
          for (bool affine : {true, false}) {
            CAPTURE(std::string(var.name));
            CAPTURE(d);
            CAPTURE(scale);
            CAPTURE(offset);
            CAPTURE(affine);
            const int64_t rows = 3;
            Tensor x = test::random_tensor({rows, d}, ++seed, -scale, scale);
            for (int64_t i = 0; i < x.numel(); ++i) x.data()[i] += offset;
            Tensor gamma = test::random_tensor({d}, ++seed, 0.5f, 1.5f), beta = test::random_tensor({d}, ++seed);
            Tensor dy = test::random_tensor({rows, d}, ++seed);
            const float eps = affine ? 1e-5f : 1e-6f;
            const float* g = affine ? gamma.data() : nullptr;
            const float* bta = affine ? beta.data() : nullptr;
            // Reference in double on the same float inputs.
            std::vector<double> xd = to_double(x), gd = to_double(gamma), bd = to_double(beta), dyd = to_double(dy);
            std::vector<double> yref(size_t(rows * d)), mref(static_cast<size_t>(rows)),
                rref(static_cast<size_t>(rows)), dxref(size_t(rows * d));
            layer_norm_forward_ref<double>(xd.data(), rows, d, affine ? gd.data() : nullptr,
                                           affine ? bd.data() : nullptr, eps, yref.data(), mref.data(), rref.data());
            layer_norm_backward_ref<double>(xd.data(), mref.data(), rref.data(), dyd.data(), rows, d,
                                            affine ? gd.data() : nullptr, dxref.data());
            Tensor y({rows, d});
            std::vector<double> mean(static_cast<size_t>(rows));
            Tensor dx = Tensor::full({rows, d}, 0.25f);  // the backward ADDS: start from a non-zero value
            for (int64_t i = 0; i < rows; ++i) {
              const LayerNormRowStats st = var.forward(x.data() + i * d, d, g, bta, eps, y.data() + i * d);
              var.backward(x.data() + i * d, st, dy.data() + i * d, d, g, dx.data() + i * d);
              mean[size_t(i)] = st.mean();
            }
            std::vector<double> yf = to_double(y), dxf = to_double(dx);
            for (double& v : dxf) v -= 0.25;
            const auto fr = test::compare(yf.data(), yref.data(), rows * d);
            CHECK_MESSAGE(fr.max_abs_diff <= 1e-5 * fr.max_abs_ref, fr.str());
            const auto br = test::compare(dxf.data(), dxref.data(), rows * d);
            CHECK_MESSAGE(br.max_abs_diff <= 1e-4 * br.max_abs_ref + 1e-6, br.str());
            const auto mr = test::compare(mean.data(), mref.data(), rows);
            CHECK_MESSAGE(mr.max_abs_diff <= 1e-6 * mr.max_abs_ref + 1e-6 * scale, mr.str());
          }
  }
}

TEST_CASE("layer_norm reference backward matches central differences in double") {
  for (bool affine : {true, false})
    for (int64_t d : {1, 2, 7, 33}) {
      CAPTURE(affine);
      CAPTURE(d);
      const int64_t rows = 2;
      std::vector<double> x = test::random_doubles(size_t(rows * d), 7 + uint64_t(d), -2, 2);
      std::vector<double> gamma = test::random_doubles(size_t(d), 8, 0.5, 1.5),
                          beta = test::random_doubles(size_t(d), 9);
      std::vector<double> r = test::random_doubles(size_t(rows * d), 10);
      const double eps = 1e-5;
      const double* g = affine ? gamma.data() : nullptr;
      const double* b = affine ? beta.data() : nullptr;
      auto loss = [&](const std::vector<double>& xin) {
        std::vector<double> y(xin.size());
        layer_norm_forward_ref<double>(xin.data(), rows, d, g, b, eps, y.data(), nullptr, nullptr);
        double l = 0;
        for (size_t i = 0; i < y.size(); ++i) l += y[i] * r[i];
        return l;
      };
      std::vector<double> y(x.size()), mean(static_cast<size_t>(rows)), rstd(static_cast<size_t>(rows)),
          dx(x.size(), 0.0);
      layer_norm_forward_ref<double>(x.data(), rows, d, g, b, eps, y.data(), mean.data(), rstd.data());
      layer_norm_backward_ref<double>(x.data(), mean.data(), rstd.data(), r.data(), rows, d, g, dx.data());
      const std::vector<double> numeric = test::numeric_gradient(
          x, [&] { return loss(x); }, 1e-6);
      const auto rep = test::compare(dx.data(), numeric.data(), int64_t(x.size()));
      // d = 1: the output is the constant β, the gradient is exactly 0.
      CHECK_MESSAGE(rep.max_abs_diff <= 1e-7 * rep.max_abs_ref + 1e-8, rep.str());
    }
}

TEST_CASE("layer_norm tape op matches torch.nn.LayerNorm fixtures") {
  struct Case {
    const char* name;
    float eps;
  };
  for (const Case& c : {Case{"layer_norm_affine_512", 1e-5f}, Case{"layer_norm_affine_1024", 1e-5f},
                        Case{"layer_norm_affine_12", 1e-5f}, Case{"layer_norm_plain_512", 1e-6f},
                        Case{"layer_norm_plain_offset_256", 1e-6f}}) {
    CAPTURE(c.name);
    wf::NpzReader npz(test::fixture_path(std::string("kernels/") + c.name + ".npz"));
    const Tensor x = npz.read("x").to_tensor(), y_ref = npz.read("y").to_tensor(), r = npz.read("r").to_tensor(),
                 dx_ref = npz.read("dx").to_tensor();
    const Tensor gamma = npz.has("gamma") ? npz.read("gamma").to_tensor() : Tensor();
    const Tensor beta = npz.has("beta") ? npz.read("beta").to_tensor() : Tensor();
    Tape tape;
    Var vx = tape.input(x, true);
    Var vy = layer_norm(tape, vx, gamma, beta, c.eps);
    tape.backward(vy, &r);  // dL/dy = r for L = Σ y·r
    const auto fr = test::compare(tape.value(vy), y_ref);
    CHECK_MESSAGE(fr.max_abs_diff <= 1e-5 * fr.max_abs_ref, fr.str());
    const auto br = test::compare(tape.grad(vx), dx_ref);
    CHECK_MESSAGE(br.max_abs_diff <= 1e-4 * br.max_abs_ref, br.str());
  }
}

TEST_CASE("layer_norm tape op accumulates when its input is used twice, and skips constant inputs") {
  const Tensor x = test::random_tensor({4, 20}, 3), r = test::random_tensor({4, 20}, 4);
  Tape tape;
  Var vx = tape.input(x, true);
  Var a = layer_norm(tape, vx, Tensor(), Tensor(), 1e-6f);
  Var b = layer_norm(tape, vx, Tensor(), Tensor(), 1e-6f);
  // s = a + b, recorded by hand.
  Tensor sv = tape.arena().alloc({4, 20});
  for (int64_t i = 0; i < sv.numel(); ++i) sv.data()[i] = tape.value(a).data()[i] + tape.value(b).data()[i];
  Var s = tape.record(sv, {a, b}, [a, b](Tape& t, const Tensor& dy) {
    for (Var v : {a, b})
      if (Tensor* g = t.grad_for(v))
        for (int64_t i = 0; i < dy.numel(); ++i) g->data()[i] += dy.data()[i];
  });
  tape.backward(s, &r);
  Tape once;
  Var ox = once.input(x, true);
  Var oy = layer_norm(once, ox, Tensor(), Tensor(), 1e-6f);
  once.backward(oy, &r);
  for (int64_t i = 0; i < x.numel(); ++i)
    CHECK(tape.grad(vx).data()[i] == doctest::Approx(2 * once.grad(ox).data()[i]).epsilon(1e-6));
  Tape constant;
  Var cx = constant.input(x, false);
  Var cy = layer_norm(constant, cx, Tensor(), Tensor(), 1e-6f);
  CHECK(!constant.needs_grad(cy));
  CHECK_THROWS_AS(layer_norm(constant, cx, Tensor({19}), Tensor(), 1e-5f), std::invalid_argument);
}

TEST_CASE("layer_norm gives the same bits with 1 and 2 OpenMP threads") {
  const int64_t rows = 256, d = 512;  // the release's AdaLN shape: 2 persons × 128 frames
  const Tensor x = test::random_tensor({rows, d}, 5, -3.f, 3.f), dy = test::random_tensor({rows, d}, 6);
  const Tensor gamma = test::random_tensor({d}, 7), beta = test::random_tensor({d}, 8);
  Tensor y[2] = {Tensor({rows, d}), Tensor({rows, d})}, dx[2] = {Tensor({rows, d}), Tensor({rows, d})};
  std::vector<LayerNormRowStats> stats[2] = {std::vector<LayerNormRowStats>(rows),
                                             std::vector<LayerNormRowStats>(rows)};
  const int saved = omp_get_max_threads();
  for (int t = 0; t < 2; ++t) {
    omp_set_num_threads(t + 1);
    layer_norm_forward_f32(x.data(), rows, d, gamma.data(), beta.data(), 1e-6f, y[t].data(), stats[t].data());
    layer_norm_backward_f32(x.data(), stats[t].data(), dy.data(), rows, d, gamma.data(), dx[t].data());
  }
  omp_set_num_threads(saved);
  CHECK(std::memcmp(y[0].data(), y[1].data(), size_t(rows * d) * sizeof(float)) == 0);
  CHECK(std::memcmp(dx[0].data(), dx[1].data(), size_t(rows * d) * sizeof(float)) == 0);
  MESSAGE("layer norm variant: " << std::string(layer_norm_variant()));
}

TEST_CASE("layer_norm_modulated: the release's AdaLN, LN(x)·(1 + scale_t) + shift_t with frame t = row % period") {
  // Rows of 3 sequences × 5 frames; the modulation table has a row stride wider than 2d (as a slice of
  // a larger table would), [1 + scale | shift] per frame.
  for (int64_t d : {17, 512}) {
    CAPTURE(d);
    const int64_t period = 5, rows = 3 * period, stride = 2 * d + 7;
    const Tensor x = test::random_tensor({rows, d}, 11, -4.f, 4.f);
    const Tensor table = test::random_tensor({period, stride}, 12, -0.5f, 0.5f);  // scale and shift
    Tensor mod({period, stride});                                                 // [1 + scale | shift]
    for (int64_t t = 0; t < period; ++t)
      for (int64_t e = 0; e < stride; ++e) mod.at(t, e) = table.at(t, e) + (e < d ? 1.f : 0.f);
    Tensor y({rows, d});
    layer_norm_modulated_forward_f32(x.data(), rows, d, 1e-6f, mod.data(), mod.data() + d, stride, period, y.data());
    // Reference in double: the non-affine LN, then ·(1 + scale) + shift of the row's frame.
    std::vector<double> xd = to_double(x), xhat(size_t(rows * d)), ref(size_t(rows * d));
    std::vector<double> m(static_cast<size_t>(rows)), r(static_cast<size_t>(rows));
    layer_norm_forward_ref<double>(xd.data(), rows, d, nullptr, nullptr, 1e-6, xhat.data(), m.data(), r.data());
    for (int64_t i = 0; i < rows; ++i)
      for (int64_t e = 0; e < d; ++e) {
        const int64_t t = i % period;
        ref[size_t(i * d + e)] = xhat[size_t(i * d + e)] * (1.0 + double(table.at(t, e))) + double(table.at(t, d + e));
      }
    const std::vector<double> yd = to_double(y);
    const auto rep = test::compare(yd.data(), ref.data(), rows * d);
    CHECK_MESSAGE(rep.max_abs_diff <= 1e-5 * rep.max_abs_ref, rep.str());
    // Row 7 is frame 2: moving frame 2's table changes row 7 and leaves row 6 (frame 1) alone.
    Tensor mod2 = mod.clone();
    for (int64_t e = 0; e < 2 * d; ++e) mod2.at(2, e) += 0.25f;
    Tensor y2({rows, d});
    layer_norm_modulated_forward_f32(x.data(), rows, d, 1e-6f, mod2.data(), mod2.data() + d, stride, period, y2.data());
    CHECK(std::memcmp(y.data() + 6 * d, y2.data() + 6 * d, sizeof(float) * size_t(d)) == 0);
    CHECK(std::memcmp(y.data() + 7 * d, y2.data() + 7 * d, sizeof(float) * size_t(d)) != 0);
  }
  float v = 0;
  CHECK_THROWS_AS(layer_norm_modulated_forward_f32(&v, 1, 1, 1e-6f, nullptr, &v, 2, 1, &v), std::invalid_argument);
  CHECK_THROWS_AS(layer_norm_modulated_forward_f32(&v, 1, 1, 1e-6f, &v, &v, 2, 0, &v), std::invalid_argument);
}
