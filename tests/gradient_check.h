// tests/gradient_check.h — central differences for the gradient tests of every suite: along a direction, one
// partial derivative, a whole numeric gradient, and the Σ f(x)·r check of the dense op tests. Each test keeps
// its own step and its own comparison; these only compute (f(+h) − f(−h)) / 2h the same way everywhere.
#pragma once

#include <cmath>
#include <cstddef>
#include <functional>
#include <vector>

namespace stacom::test {

// (f(h) − f(−h)) / (2h): the derivative at t = 0 of f(t), e.g. a loss at x + t·u (a directional derivative).
inline double central_difference(const std::function<double(double)>& f, double h) {
  const double up = f(h);
  const double down = f(-h);
  return (up - down) / (2 * h);
}

// ∂loss/∂x[i] by central differences: x[i] is set to x[i] ± h in place (loss reads x, e.g. through a lambda
// capture) and restored.
inline double partial_difference(std::vector<double>& x, size_t i, const std::function<double()>& loss, double h) {
  const double keep = x[i];
  const double d = central_difference(
      [&](double t) {
        x[i] = keep + t;
        return loss();
      },
      h);
  x[i] = keep;
  return d;
}

// Every partial derivative of loss at x (x restored on return).
inline std::vector<double> numeric_gradient(std::vector<double>& x, const std::function<double()>& loss, double h) {
  std::vector<double> g(x.size());
  for (size_t i = 0; i < x.size(); ++i) g[i] = partial_difference(x, i, loss, h);
  return g;
}

// Central differences of loss(x) = Σ f(x)·r, compared with the analytic gradient. f maps x (n) to y (m); grad is
// the analytic dloss/dx (n). Returns the worst |numeric − grad| / max|grad|.
inline double gradient_check(const std::function<std::vector<double>(const std::vector<double>&)>& f,
                             const std::vector<double>& x, const std::vector<double>& r,
                             const std::vector<double>& grad, double h = 1e-6) {
  std::vector<double> xp = x;
  const auto loss = [&] {
    const std::vector<double> y = f(xp);
    double l = 0;
    for (size_t j = 0; j < y.size(); ++j) l += y[j] * r[j];
    return l;
  };
  double worst = 0, scale = 0;
  for (double g : grad) scale = std::fmax(scale, std::fabs(g));
  for (size_t i = 0; i < x.size(); ++i)
    worst = std::fmax(worst, std::fabs(partial_difference(xp, i, loss, h) - grad[i]));
  return scale > 0 ? worst / scale : worst;
}

}  // namespace stacom::test
