// physics/cmaes.h — the CMA-ES of the stability stage: the covariance matrix adaptation evolution strategy of
// N. Hansen, "The CMA Evolution Strategy: A Tutorial" (arXiv:1604.00772, 2016; cited below as T), with
// cumulative step-size adaptation, rank-one and rank-μ updates, box bounds, named stopping criteria, a seed and
// restarts with growing population (IPOP, Auger & Hansen 2005). Written here; plain data in and out.
//
// Two variants of the default strategy parameters (cmaes_default_params):
//   - Active (the default): T's Table 1 with negative weights for the worse half (active covariance update,
//     T eq. 46-47 and 53), with pycma 4.4.0's c_σ = (μ_eff + 2) / (n + μ_eff + 3) and
//     c_μ = min(1 − c_1, 2 (μ_eff − 1.75 + 1/μ_eff) / ((n + 2)² + μ_eff)), the defaults pycma runs;
//   - Tutorial: T's Table 1 as written, positive weights only (w_i = 0 for i > μ), c_σ = (μ_eff + 2) /
//     (n + μ_eff + 5).
// Bounds: each sample is clipped into the box and the clipped point is both evaluated and told, as the release
// does; but a coordinate whose lower and upper bound are equal is pinned and left out of the search (the search
// runs in the free coordinates, with the parameters of their number), where the release searched it too and its
// zero steps shrank σ (RELEASE_PHYSICS.md §3). Measured on the sphere with optimum 0.5 in [0, 1]^10 from x₀ = 1,
// σ₀ = 1: 1540 evaluations (pycma's transform: 1590); mirroring into the box instead took 3400 and failed 3 of
// 20 seeds (the mirrored landscape is periodic: a σ as wide as the box straddles its copies).
//
// Use: Cmaes es(options); while (!es.stopped()) { auto& X = es.ask(); ... f[k] = cost(X[k]); es.tell(f); }
// The candidates of one ask() are independent: evaluate them in parallel; the results do not depend on it.
#pragma once

#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace stacom::physics {

enum class CmaesVariant { Active, Tutorial };

// The strategy's constants for dimension n (immutable once made).
struct CmaesParams {
  int n = 0;
  int lambda = 0;               // population
  int mu = 0;                   // parents
  std::vector<double> weights;  // (λ) recombination weights: the first μ positive summing to 1, then ≤ 0
  double mu_eff = 0;            // variance effective selection mass of the positive weights
  double c_c = 0, c_sigma = 0;  // cumulation for the rank-one path and for the step-size path
  double c_1 = 0, c_mu = 0;     // learning rates of the rank-one and rank-μ updates
  double d_sigma = 0;           // damping of the step size
  double chi_n = 0;             // E‖N(0, I)‖ ≈ √n (1 − 1/(4n) + 1/(21n²))
  CmaesVariant variant = CmaesVariant::Active;
};
// T Table 1 (with the variant's c_σ, c_μ and weights above). lambda ≤ 0: 4 + ⌊3 ln n⌋. Throws
// std::invalid_argument for n < 1 or λ < 2.
CmaesParams cmaes_default_params(int n, int lambda = 0, CmaesVariant variant = CmaesVariant::Active);

enum class CmaesStop {
  None,
  FTarget,         // the best value reached ftarget
  MaxEvaluations,  // the evaluation budget is spent
  MaxGenerations,  // the generation budget is spent
  TolX,            // every coordinate's standard deviation σ·√C_ii and σ·p_c below tol_x
  TolFun,          // the values of the last generations and of this one span less than tol_fun
  ConditionCov,    // the covariance's condition number above 1e14
  Diverged,        // a non-finite value in the state (or every value of a generation non-finite)
};
const char* cmaes_stop_name(CmaesStop stop);

struct CmaesOptions {
  std::vector<double> mean;  // x₀ (n)
  double sigma = 0.3;        // σ₀
  uint64_t seed = 1;         // the sampler's seed: the same seed, the same search
  int lambda = 0;            // ≤ 0: the default population
  CmaesVariant variant = CmaesVariant::Active;
  std::vector<double> lower, upper;  // box bounds (n each) or empty; lower == upper pins a coordinate
  // Stopping (any that applies ends the run; 0 or ∞ switches a criterion off).
  int64_t max_evaluations = 0;  // 0: 1e3 · (n + 5)² / √λ (pycma's default)
  int64_t max_generations = 0;  // 0: no limit
  double f_target = -std::numeric_limits<double>::infinity();
  double tol_x = 1e-11;
  double tol_fun = 1e-11;  // over the last 10 + ⌈30 n / λ⌉ generations' best values and this one's
};

class Cmaes {
 public:
  explicit Cmaes(const CmaesOptions& options);  // throws std::invalid_argument for bad options

  // The λ candidates to evaluate (within the bounds), valid until the next ask().
  const std::vector<std::vector<double>>& ask();
  // Their values, in the order of ask() (lower is better); non-finite values rank last.
  void tell(const std::vector<double>& values);

  bool stopped() const { return stop_ != CmaesStop::None; }
  CmaesStop stop_reason() const { return stop_; }

  const CmaesParams& params() const { return p_; }               // of the free coordinates (p_.n of them)
  const std::vector<double>& best_x() const { return best_x_; }  // the best candidate evaluated (within bounds)
  double best_value() const { return best_f_; }
  int64_t evaluations() const { return evaluations_; }
  int64_t generation() const { return generation_; }
  double sigma() const { return sigma_; }
  std::vector<double> mean() const;  // the distribution's mean, all n coordinates (pinned ones at their bound)

 private:
  CmaesParams p_;
  CmaesOptions o_;
  Eigen::VectorXd m_, pc_, ps_;
  Eigen::MatrixXd C_, B_, invsqrtC_;
  Eigen::VectorXd D_;
  double sigma_ = 0;
  std::mt19937_64 rng_;
  std::vector<int> free_;                        // the searched coordinates (not pinned)
  std::vector<Eigen::VectorXd> genotypes_;       // λ sampled points in the free coordinates, clipped
  std::vector<std::vector<double>> phenotypes_;  // what ask() returns: all n coordinates
  std::vector<double> best_x_;
  double best_f_ = std::numeric_limits<double>::infinity();
  std::vector<double> history_;  // best value of each generation
  int64_t evaluations_ = 0, generation_ = 0;
  int64_t tolfun_window_ = 10;
  bool asked_ = false;
  CmaesStop stop_ = CmaesStop::None;

  double normal();
  void decompose();
  std::vector<double> to_full(const Eigen::VectorXd& x) const;  // free coordinates → all, pinned ones filled
};

// Runs to a stop; with restarts > 0, restarts from the initial mean with the population doubled (IPOP) while the
// stop is neither FTarget nor MaxEvaluations (the budget is over all runs). The seeds of run r are seed + r.
struct CmaesResult {
  std::vector<double> x;
  double value = 0;
  int64_t evaluations = 0;
  int runs = 0;
  CmaesStop stop = CmaesStop::None;
};
template <class Objective>
CmaesResult cmaes_minimize(const Objective& f, CmaesOptions options, int restarts = 0) {
  CmaesResult r;
  r.value = std::numeric_limits<double>::infinity();
  const int64_t budget = options.max_evaluations;
  for (int run = 0; run <= restarts; ++run) {
    Cmaes es(options);
    while (!es.stopped()) {
      const std::vector<std::vector<double>>& X = es.ask();
      std::vector<double> values(X.size());
      for (size_t k = 0; k < X.size(); ++k) values[k] = f(X[k]);
      es.tell(values);
    }
    r.evaluations += es.evaluations();
    ++r.runs;
    if (es.best_value() < r.value) r.value = es.best_value(), r.x = es.best_x();
    r.stop = es.stop_reason();
    if (r.stop == CmaesStop::FTarget || r.stop == CmaesStop::MaxEvaluations) break;
    if (budget > 0) {
      options.max_evaluations = budget - r.evaluations;
      if (options.max_evaluations <= 0) break;
    }
    options.lambda = 2 * es.params().lambda;
    options.seed += 1;
  }
  return r;
}

}  // namespace stacom::physics
