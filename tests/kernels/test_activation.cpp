// tests/kernels/test_activation.cpp — activations: the vector kernels (GELU erf, SiLU, sigmoid on
// AVX-512 / AVX2 / generic) against the double reference, every activation's backward against central differences in double, the tape op
// against torch fixtures (F.gelu erf/tanh, F.silu, F.relu, F.leaky_relu, sigmoid, tanh, F.logsigmoid),
// and 1 vs 2 threads bit for bit.
#include <doctest/doctest.h>

#include <cmath>

#include "kernels/autodiff/activation.h"
#include "kernels/cpu.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/reference/activation_ref.h"
#include "tests/kernels/test_dense_support.h"

using namespace stacom;

namespace {

const Activation kAll[] = {Activation::GeluErf,   Activation::GeluTanh, Activation::Silu, Activation::Relu,
                           Activation::LeakyRelu, Activation::Sigmoid,  Activation::Tanh, Activation::LogSigmoid};

}  // namespace

TEST_CASE(
    "vector kernels (GELU erf, SiLU, sigmoid) on every ISA against the double reference, sizes 1..20000, values to "
    "±1e4") {
  for (Isa isa : {Isa::Generic, Isa::Avx2, Isa::Avx512}) {
    if (!isa_supported(isa)) {
      MESSAGE("skipping ", isa_name(isa), ": not supported by this CPU");
      continue;
    }
    for (Activation act : {Activation::GeluErf, Activation::Silu, Activation::Sigmoid})
      for (int64_t n : {1, 3, 17, 255, 1000, 20000}) {
        const Tensor x =
            n == 1000 ? test::wide_range_tensor({n}, 40 + n) : test::random_tensor({n}, 40 + n, -12.f, 12.f);
        Tensor y({n}), dx({n});
        const Tensor dy = test::random_tensor({n}, 90 + n);
        activation_forward_f32(isa, act, x.data(), n, y.data());
        activation_backward_f32(isa, act, x.data(), y.data(), dy.data(), n, dx.data());
        constexpr double eps = 5.9604644775390625e-08;  // 2^-24
        double worst_fwd = 0, worst_bwd = 0;
        for (int64_t i = 0; i < n; ++i) {
          const double xv = x.data()[i], g = std::fabs(double(dy.data()[i]));
          const double yr = ref::activation_ref<double>(act, xv, 0.0);
          const double dr = double(dy.data()[i]) * ref::activation_derivative_ref<double>(act, xv, 0.0);
          double bound_y = 0, bound_d = 0;
          if (act == Activation::GeluErf) {
            // A&S 7.1.26 bounds |erf error| by 1.5e-7: Φ within 7.5e-8, y = x·Φ within 7.5e-8·|x|,
            // plus float32 rounding of y; the derivative Φ + x·φ gets the same order per term.
            bound_y = 1.5e-7 * std::fabs(xv) + 4 * eps * std::fabs(yr);
            bound_d = g * 3e-7 * (1.0 + std::fabs(xv) * std::exp(-0.5 * xv * xv));
          } else {
            // exp within ~2 ulp (Cephes polynomial), then one add, one divide, one multiply: 8 ulp of the
            // terms; e^x is clamped at e^-87 (≈ 1.6e-38) far out, hence the absolute floor.
            const double s = ref::sigmoid_ref<double>(xv);
            bound_y = 8 * eps * std::fabs(yr) + 1e-35 * (1 + std::fabs(xv));
            const double terms = act == Activation::Silu ? s + std::fabs(xv) * s * (1 - s) + s * s * std::fabs(xv) : s;
            bound_d = g * (8 * eps * terms + 1e-35 * (1 + std::fabs(xv)));
          }
          worst_fwd = std::fmax(worst_fwd, std::fabs(double(y.data()[i]) - yr) / (bound_y + 1e-300));
          worst_bwd = std::fmax(worst_bwd, std::fabs(double(dx.data()[i]) - dr) / (bound_d + 1e-300));
        }
        INFO(isa_name(isa) << " " << activation_name(act) << " n=" << n << " worst forward error / bound = "
                           << worst_fwd << ", backward error / bound = " << worst_bwd);
        CHECK(worst_fwd <= 1.0);
        CHECK(worst_bwd <= 1.0);
      }
  }
}

TEST_CASE("activations: float kernels against the double reference (scalar loops)") {
  for (Activation act : kAll) {
    const int64_t n = 1000;
    const Tensor x = test::random_tensor({n}, 7, -20.f, 20.f);
    Tensor y({n});
    activation_forward_f32(act, x.data(), n, y.data(), 0.2f);
    double worst = 0, scale = 0;
    for (int64_t i = 0; i < n; ++i) {
      const double r = ref::activation_ref<double>(act, x.data()[i], 0.2);
      worst = std::fmax(worst, std::fabs(double(y.data()[i]) - r));
      scale = std::fmax(scale, std::fabs(r));
    }
    INFO(activation_name(act) << ": max|diff| = " << worst << ", max|ref| = " << scale);
    CHECK(worst <= 1e-6 * scale);
  }
}

TEST_CASE("activations: backward against central differences in double") {
  for (Activation act : kAll) {
    // Keep away from the kinks of ReLU / LeakyReLU, where the derivative is not defined.
    std::vector<double> x = test::random_doubles(41, 3, -6.0, 6.0);
    for (double& v : x)
      if (std::fabs(v) < 1e-3) v = 0.5;
    const std::vector<double> r = test::random_doubles(41, 4);
    const auto f = [act](const std::vector<double>& in) {
      std::vector<double> out(in.size());
      ref::activation_forward_ref<double>(act, in.data(), int64_t(in.size()), out.data(), 0.2);
      return out;
    };
    std::vector<double> g(x.size(), 0.0);
    ref::activation_backward_ref<double>(act, x.data(), r.data(), int64_t(x.size()), g.data(), 0.2);
    const double err = test::gradient_check(f, x, r, g);
    INFO(activation_name(act) << ": relative gradient error " << err);
    CHECK(err <= 1e-7);
  }
}

TEST_CASE("activations: tape op against torch fixtures") {
  struct Case {
    const char* fixture;
    Activation act;
  };
  const Case cases[] = {{"act_gelu_erf", Activation::GeluErf},
                        {"act_gelu_erf_1024", Activation::GeluErf},
                        {"act_gelu_tanh", Activation::GeluTanh},
                        {"act_silu", Activation::Silu},
                        {"act_relu", Activation::Relu},
                        {"act_leaky_relu", Activation::LeakyRelu},
                        {"act_sigmoid", Activation::Sigmoid},
                        {"act_tanh", Activation::Tanh},
                        {"act_log_sigmoid", Activation::LogSigmoid}};
  for (const Case& c : cases) {
    const auto z = test::open_kernel_fixture(c.fixture);
    const Tensor x = test::fixture_tensor(z, "x"), r = test::fixture_tensor(z, "r");
    const float slope = test::fixture_tensor(z, "p").data()[0];
    Tape tape;
    const Var vx = tape.input(x, true);
    const Var vy = activation(tape, vx, c.act, slope);
    test::check_close(tape.value(vy), test::fixture_tensor(z, "y"), test::kForwardTol, std::string(c.fixture) + " y");
    tape.backward(vy, &r);
    test::check_close(tape.grad(vx), test::fixture_tensor(z, "dx"), test::kGradTol, std::string(c.fixture) + " dx");
  }
}

TEST_CASE("activations: 1 vs 2 threads bit for bit") {
  const int64_t n = 100003;  // several chunks and a ragged tail
  const Tensor x = test::random_tensor({n}, 11, -10.f, 10.f), dy = test::random_tensor({n}, 12);
  for (Activation act : kAll) {
    test::check_threads_bitwise(
        [&](std::vector<float>& out) {
          out.assign(size_t(2 * n), 0.f);
          activation_forward_f32(act, x.data(), n, out.data(), 0.2f);
          activation_backward_f32(act, x.data(), out.data(), dy.data(), n, out.data() + n, 0.2f);
        },
        activation_name(act));
  }
}
