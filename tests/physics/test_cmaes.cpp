// tests/physics/test_cmaes.cpp — our CMA-ES against the figures pycma 4.4.0 gives with its defaults (active
// covariance update, its c_σ and c_μ; the Active variant here): the strategy parameters at n = 10 and the median
// evaluations to a target over 20 seeds, within ±20 %. The setup is pycma's x0 = (1, …, 1), σ0 = 1 (with it pycma
// 4.4.0 gives sphere n = 10 1630 evaluations, the figure quoted). Then bounds, stopping, determinism, IPOP.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "physics/cmaes.h"

using namespace stacom::physics;

namespace {

double sphere(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v * v;
  return s;
}
double ellipsoid(const std::vector<double>& x) {  // condition 1e6
  double s = 0;
  const double n = double(x.size());
  for (size_t i = 0; i < x.size(); ++i) s += std::pow(1e6, double(i) / (n - 1)) * x[i] * x[i];
  return s;
}
double rosenbrock(const std::vector<double>& x) {
  double s = 0;
  for (size_t i = 0; i + 1 < x.size(); ++i) s += 100 * std::pow(x[i + 1] - x[i] * x[i], 2) + std::pow(1 - x[i], 2);
  return s;
}
double rastrigin(const std::vector<double>& x) {
  double s = 10.0 * double(x.size());
  for (double v : x) s += v * v - 10 * std::cos(2 * 3.14159265358979323846 * v);
  return s;
}

struct Runs {
  double median = 0;
  int successes = 0;
};
template <class F>
Runs median_evaluations(const F& f, int n, double target, int seeds = 20, CmaesVariant variant = CmaesVariant::Active,
                        std::vector<double> lower = {}, std::vector<double> upper = {}) {
  std::vector<double> evaluations;
  Runs r;
  for (int seed = 1; seed <= seeds; ++seed) {
    CmaesOptions o;
    o.mean.assign(size_t(n), 1.0);
    o.sigma = 1.0;
    o.seed = uint64_t(seed);
    o.f_target = target;
    o.variant = variant;
    o.lower = lower;
    o.upper = upper;
    o.tol_x = 0;
    o.tol_fun = 0;
    o.max_evaluations = 1'000'000;
    const CmaesResult res = cmaes_minimize(f, o);
    if (res.stop == CmaesStop::FTarget) {
      ++r.successes;
      evaluations.push_back(double(res.evaluations));
    }
  }
  if (!evaluations.empty()) {
    std::sort(evaluations.begin(), evaluations.end());
    const size_t k = evaluations.size();
    r.median = k % 2 ? evaluations[k / 2] : 0.5 * (evaluations[k / 2 - 1] + evaluations[k / 2]);
  }
  return r;
}

void check_within(double ours, double pycma) {
  MESSAGE("median evaluations: ours " << ours << ", pycma 4.4.0 " << pycma << " (ratio " << ours / pycma << ")");
  CHECK(ours >= 0.8 * pycma);
  CHECK(ours <= 1.2 * pycma);
}

}  // namespace

TEST_CASE("cmaes: the default strategy parameters at n = 10 are pycma 4.4.0's") {
  const CmaesParams p = cmaes_default_params(10);
  CHECK(p.lambda == 10);
  CHECK(p.mu == 5);
  CHECK(p.mu_eff == doctest::Approx(3.16730).epsilon(2e-6));
  CHECK(std::fabs(p.c_c - 0.294990) < 1e-6);
  CHECK(std::fabs(p.c_sigma - 0.319614) < 1e-6);
  CHECK(std::fabs(p.c_1 - 0.0152838) < 1e-6);
  CHECK(std::fabs(p.c_mu - 0.0235518) < 1e-6);
  CHECK(std::fabs(p.d_sigma - 1.319614) < 1e-6);
  // pycma 4.4.0's RecombinationWeights(10), active: five positive summing to 1, five negative to −(1 + c1/cμ).
  const double pycma_weights[10] = {
      0.45627264690340597,  0.2707530970017852,   0.16223111715866978,  0.08523354710016448,  0.025509591835974777,
      -0.08001260758087224, -0.22176416099914653, -0.34455494178482093, -0.45286408637842196, -0.5497499176973853};
  for (int i = 0; i < 10; ++i) CHECK(std::fabs(p.weights[size_t(i)] - pycma_weights[i]) < 1e-12);
  // The tutorial's Table 1 as written: positive weights only, c_σ with n + μ_eff + 5.
  const CmaesParams t = cmaes_default_params(10, 0, CmaesVariant::Tutorial);
  CHECK(std::fabs(t.c_sigma - 5.1672993 / 18.1672993) < 1e-6);
  for (int i = 5; i < 10; ++i) CHECK(t.weights[size_t(i)] == 0.0);
  CHECK_THROWS_AS(cmaes_default_params(0), std::invalid_argument);
}

TEST_CASE("cmaes: median evaluations to the target over 20 seeds within 20 % of pycma 4.4.0") {
  check_within(median_evaluations(sphere, 10, 1e-10).median, 1630);
  check_within(median_evaluations(sphere, 20, 1e-10).median, 3078);
  check_within(median_evaluations(ellipsoid, 10, 1e-10).median, 4310);
  check_within(median_evaluations(ellipsoid, 20, 1e-10).median, 13182);
  const Runs rosen = median_evaluations(rosenbrock, 10, 1e-12);
  check_within(rosen.median, 5510);
  MESSAGE("Rosenbrock n = 10: " << rosen.successes << " of 20 reach 1e-12");
  CHECK(rosen.successes >= 17);  // pycma: 97 % (the rest end in the local minimum near x₀ = −1)
  // The bounded sphere: optimum 0.5 in [0, 1]^10 (pycma with its boundary transform: 1590).
  const auto shifted = [](const std::vector<double>& x) {
    double s = 0;
    for (double v : x) s += (v - 0.5) * (v - 0.5);
    return s;
  };
  check_within(median_evaluations(shifted, 10, 1e-10, 20, CmaesVariant::Active, std::vector<double>(10, 0.0),
                                  std::vector<double>(10, 1.0))
                   .median,
               1590);
  // The tutorial's positive-weight variant converges too (no pycma figure to compare: pycma runs the active one).
  const Runs tutorial = median_evaluations(sphere, 10, 1e-10, 20, CmaesVariant::Tutorial);
  MESSAGE("tutorial variant, sphere n = 10: median " << tutorial.median << " evaluations");
  CHECK(tutorial.successes == 20);
  CHECK(tutorial.median < 1.5 * 1630);
}

TEST_CASE("cmaes: candidates stay in the box (clipped, as the release does); a pinned coordinate is not searched") {
  {
    CmaesOptions o;
    o.mean = {0.0, 0.0, 0.0, 0.0};
    o.sigma = 0.3;
    o.lower = {-0.15, 0.0, -0.6, -0.5};
    o.upper = {0.15, 0.0, 0.6, 0.5};
    o.lambda = 12;
    o.max_generations = 20;
    Cmaes es(o);
    while (!es.stopped()) {
      const auto& X = es.ask();
      std::vector<double> f;
      for (const auto& x : X) {
        for (size_t i = 0; i < x.size(); ++i) {
          CHECK(x[i] >= o.lower[i]);
          CHECK(x[i] <= o.upper[i]);
        }
        CHECK(x[1] == 0.0);
        f.push_back((x[0] - 0.1) * (x[0] - 0.1) + (x[2] + 0.59) * (x[2] + 0.59) + x[3] * x[3]);
      }
      es.tell(f);
    }
    CHECK(es.stop_reason() == CmaesStop::MaxGenerations);
    CHECK(es.evaluations() == 240);
    CHECK(es.best_value() < 0.01);
    CHECK(es.params().n == 3);  // the pinned coordinate is not searched
    CHECK(es.mean()[1] == 0.0);
  }
  CmaesOptions pinned;
  pinned.mean = {0.0};
  pinned.lower = pinned.upper = {0.0};
  CHECK_THROWS_AS(Cmaes{pinned}, std::invalid_argument);
}

TEST_CASE("cmaes: the same seed gives the same search, bit for bit; stops are named") {
  CmaesOptions o;
  o.mean = std::vector<double>(6, 1.0);
  o.sigma = 0.5;
  o.seed = 42;
  o.f_target = 1e-8;
  const CmaesResult a = cmaes_minimize(ellipsoid, o), b = cmaes_minimize(ellipsoid, o);
  CHECK(a.x == b.x);
  CHECK(a.evaluations == b.evaluations);
  CHECK(a.stop == CmaesStop::FTarget);
  o.seed = 43;
  CHECK(cmaes_minimize(ellipsoid, o).x != a.x);
  CHECK(std::string(cmaes_stop_name(CmaesStop::TolX)) == "tolx");

  // TolX on a flat function, MaxEvaluations by budget, Diverged on NaN.
  CmaesOptions flat;
  flat.mean = {0.0, 0.0};
  flat.sigma = 1e-13;
  const CmaesResult tolx = cmaes_minimize([](const std::vector<double>&) { return 1.0; }, flat);
  CHECK(tolx.stop == CmaesStop::TolX);
  CmaesOptions budget = o;
  budget.max_evaluations = 60;
  budget.f_target = -1;
  CHECK(cmaes_minimize(sphere, budget).stop == CmaesStop::MaxEvaluations);
  const CmaesResult nan = cmaes_minimize([](const std::vector<double>&) { return std::nan(""); }, o);
  CHECK(nan.stop == CmaesStop::Diverged);
  CHECK_THROWS_AS(Cmaes(CmaesOptions{}), std::invalid_argument);
}

TEST_CASE("cmaes: IPOP restarts with a growing population find Rastrigin's global minimum") {
  int found = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    CmaesOptions o;
    o.mean = std::vector<double>(4, 3.0);
    o.sigma = 2.0;
    o.seed = seed;
    o.f_target = 1e-8;
    o.max_evaluations = 200'000;
    const CmaesResult r = cmaes_minimize(rastrigin, o, 9);
    if (r.stop == CmaesStop::FTarget) ++found;
    CHECK(r.runs >= 1);
  }
  CHECK(found >= 4);
}
