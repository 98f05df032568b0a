// physics/cmaes.cpp — CMA-ES after Hansen's tutorial (see cmaes.h; equation numbers are the tutorial's).
#include "physics/cmaes.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace stacom::physics {

CmaesParams cmaes_default_params(int n, int lambda, CmaesVariant variant) {
  if (n < 1) throw std::invalid_argument("cmaes: the dimension must be >= 1");
  CmaesParams p;
  p.n = n;
  p.variant = variant;
  p.lambda = lambda > 0 ? lambda : 4 + int(std::floor(3 * std::log(double(n))));
  if (p.lambda < 2) throw std::invalid_argument("cmaes: the population must be >= 2");
  p.mu = p.lambda / 2;
  // Raw weights w'_i = ln((λ + 1) / 2) − ln i (eq. 49).
  std::vector<double> raw(static_cast<size_t>(p.lambda));
  for (int i = 0; i < p.lambda; ++i) raw[size_t(i)] = std::log((p.lambda + 1) / 2.0) - std::log(double(i + 1));
  double pos = 0, pos2 = 0, neg = 0, neg2 = 0;
  for (int i = 0; i < p.lambda; ++i) {
    if (i < p.mu) {
      pos += raw[size_t(i)], pos2 += raw[size_t(i)] * raw[size_t(i)];
    } else if (raw[size_t(i)] < 0) {
      neg += raw[size_t(i)], neg2 += raw[size_t(i)] * raw[size_t(i)];
    }
  }
  p.mu_eff = pos * pos / pos2;
  const double mu_eff_neg = neg2 > 0 ? neg * neg / neg2 : 0;
  const double dn = n;
  p.c_c = (4 + p.mu_eff / dn) / (dn + 4 + 2 * p.mu_eff / dn);  // eq. 56
  p.c_1 = 2 / ((dn + 1.3) * (dn + 1.3) + p.mu_eff);            // eq. 57, α_cov = 2
  if (variant == CmaesVariant::Active) {
    p.c_sigma = (p.mu_eff + 2) / (dn + p.mu_eff + 3);
    p.c_mu = std::min(1 - p.c_1, 2 * (p.mu_eff - 1.75 + 1 / p.mu_eff) / ((dn + 2) * (dn + 2) + p.mu_eff));
  } else {
    p.c_sigma = (p.mu_eff + 2) / (dn + p.mu_eff + 5);                                                    // eq. 55
    p.c_mu = std::min(1 - p.c_1, 2 * (p.mu_eff - 2 + 1 / p.mu_eff) / ((dn + 2) * (dn + 2) + p.mu_eff));  // eq. 58
  }
  p.d_sigma = 1 + 2 * std::max(0.0, std::sqrt((p.mu_eff - 1) / (dn + 1)) - 1) + p.c_sigma;  // eq. 55
  p.chi_n = std::sqrt(dn) * (1 - 1 / (4 * dn) + 1 / (21 * dn * dn));
  p.weights.assign(static_cast<size_t>(p.lambda), 0.0);
  for (int i = 0; i < p.mu; ++i) p.weights[size_t(i)] = raw[size_t(i)] / pos;
  if (variant == CmaesVariant::Active && neg < 0) {
    // eq. 53: the negative weights sum to −min(α_μ⁻, α_μeff⁻, α_posdef⁻).
    const double alpha_mu = 1 + p.c_1 / p.c_mu, alpha_mu_eff = 1 + 2 * mu_eff_neg / (p.mu_eff + 2),
                 alpha_posdef = (1 - p.c_1 - p.c_mu) / (dn * p.c_mu);
    const double scale = std::min({alpha_mu, alpha_mu_eff, alpha_posdef}) / -neg;
    for (int i = p.mu; i < p.lambda; ++i) p.weights[size_t(i)] = raw[size_t(i)] * scale;
  }
  return p;
}

const char* cmaes_stop_name(CmaesStop stop) {
  switch (stop) {
    case CmaesStop::None:
      return "none";
    case CmaesStop::FTarget:
      return "ftarget";
    case CmaesStop::MaxEvaluations:
      return "maxfevals";
    case CmaesStop::MaxGenerations:
      return "maxiter";
    case CmaesStop::TolX:
      return "tolx";
    case CmaesStop::TolFun:
      return "tolfun";
    case CmaesStop::ConditionCov:
      return "conditioncov";
    case CmaesStop::Diverged:
      return "diverged";
  }
  return "?";
}

Cmaes::Cmaes(const CmaesOptions& options) : o_(options), rng_(options.seed) {
  const int n = int(options.mean.size());
  if (n < 1) throw std::invalid_argument("cmaes: the initial mean is empty");
  if (!(options.sigma > 0) || !std::isfinite(options.sigma)) throw std::invalid_argument("cmaes: sigma must be > 0");
  for (double v : options.mean)
    if (!std::isfinite(v)) throw std::invalid_argument("cmaes: the initial mean is not finite");
  const bool bounded = !options.lower.empty() || !options.upper.empty();
  if (bounded) {
    if (options.lower.size() != size_t(n) || options.upper.size() != size_t(n))
      throw std::invalid_argument("cmaes: lower and upper bounds need one value per dimension");
    for (int i = 0; i < n; ++i)
      if (!(options.lower[size_t(i)] <= options.upper[size_t(i)]))
        throw std::invalid_argument("cmaes: bound " + std::to_string(i) + " has lower > upper");
  }
  for (int i = 0; i < n; ++i)
    if (!bounded || options.lower[size_t(i)] < options.upper[size_t(i)]) free_.push_back(i);
  if (free_.empty()) throw std::invalid_argument("cmaes: every coordinate is pinned by its bounds");
  const int k = int(free_.size());
  p_ = cmaes_default_params(k, options.lambda, options.variant);
  m_ = Eigen::VectorXd(k);
  for (int j = 0; j < k; ++j) {
    const int i = free_[size_t(j)];
    m_[j] = bounded ? std::clamp(options.mean[size_t(i)], options.lower[size_t(i)], options.upper[size_t(i)])
                    : options.mean[size_t(i)];
  }
  pc_ = Eigen::VectorXd::Zero(k);
  ps_ = Eigen::VectorXd::Zero(k);
  C_ = Eigen::MatrixXd::Identity(k, k);
  B_ = Eigen::MatrixXd::Identity(k, k);
  invsqrtC_ = Eigen::MatrixXd::Identity(k, k);
  D_ = Eigen::VectorXd::Ones(k);
  sigma_ = options.sigma;
  if (o_.max_evaluations <= 0)
    o_.max_evaluations = int64_t(1e3 * double(k + 5) * double(k + 5) / std::sqrt(double(p_.lambda)));
  tolfun_window_ = 10 + int64_t(std::ceil(30.0 * k / p_.lambda));
}

double Cmaes::normal() {
  // Box–Muller on 53-bit uniforms from mt19937_64: the same numbers on every platform (std::normal_distribution
  // is implementation-defined).
  const double u1 = (double(rng_() >> 11) + 0.5) * 0x1.0p-53, u2 = double(rng_() >> 11) * 0x1.0p-53;
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * 3.14159265358979323846 * u2);
}

std::vector<double> Cmaes::to_full(const Eigen::VectorXd& x) const {
  std::vector<double> out = o_.mean;
  for (size_t j = 0; j < free_.size(); ++j) out[size_t(free_[j])] = x[Eigen::Index(j)];
  if (!o_.lower.empty())
    for (size_t i = 0; i < out.size(); ++i) out[i] = std::clamp(out[i], o_.lower[i], o_.upper[i]);
  return out;
}

const std::vector<std::vector<double>>& Cmaes::ask() {
  if (stopped()) throw std::logic_error("cmaes: ask() after the search stopped");
  const int n = p_.n;
  genotypes_.assign(static_cast<size_t>(p_.lambda), Eigen::VectorXd(n));
  phenotypes_.assign(static_cast<size_t>(p_.lambda), {});
  Eigen::VectorXd z(n);
  for (int k = 0; k < p_.lambda; ++k) {
    for (int i = 0; i < n; ++i) z[i] = normal();
    Eigen::VectorXd x = m_ + sigma_ * (B_ * D_.cwiseProduct(z));  // eq. 38–40
    phenotypes_[size_t(k)] = to_full(x);
    for (int j = 0; j < n; ++j) x[j] = phenotypes_[size_t(k)][size_t(free_[size_t(j)])];  // clipped: told as such
    genotypes_[size_t(k)] = x;
  }
  asked_ = true;
  return phenotypes_;
}

void Cmaes::decompose() {
  C_ = 0.5 * (C_ + C_.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C_);
  B_ = eig.eigenvectors();
  D_ = eig.eigenvalues().cwiseMax(1e-300).cwiseSqrt();
  invsqrtC_ = B_ * D_.cwiseInverse().asDiagonal() * B_.transpose();
}

void Cmaes::tell(const std::vector<double>& values) {
  if (!asked_) throw std::logic_error("cmaes: tell() without ask()");
  if (values.size() != size_t(p_.lambda)) throw std::invalid_argument("cmaes: tell() needs one value per candidate");
  asked_ = false;
  const int n = p_.n, lambda = p_.lambda;
  evaluations_ += lambda;
  ++generation_;

  // Rank: lower first, non-finite last, ties by index (stable).
  std::vector<int> order(static_cast<size_t>(lambda));
  std::iota(order.begin(), order.end(), 0);
  const auto key = [&](int k) {
    return std::isfinite(values[size_t(k)]) ? values[size_t(k)] : std::numeric_limits<double>::infinity();
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) < key(b); });
  if (!std::isfinite(values[size_t(order[0])])) {
    stop_ = CmaesStop::Diverged;
    return;
  }
  if (values[size_t(order[0])] < best_f_) best_f_ = values[size_t(order[0])], best_x_ = phenotypes_[size_t(order[0])];

  // Selection and recombination (eq. 41–42), step-size path and step size (eq. 43–44), rank-one path (eq. 45),
  // covariance with the active (negative) weights rescaled (eq. 46–47).
  std::vector<Eigen::VectorXd> y(static_cast<size_t>(lambda));
  for (int r = 0; r < lambda; ++r) y[size_t(r)] = (genotypes_[size_t(order[r])] - m_) / sigma_;
  Eigen::VectorXd yw = Eigen::VectorXd::Zero(n);
  for (int r = 0; r < p_.mu; ++r) yw += p_.weights[size_t(r)] * y[size_t(r)];
  m_ += sigma_ * yw;
  ps_ = (1 - p_.c_sigma) * ps_ + std::sqrt(p_.c_sigma * (2 - p_.c_sigma) * p_.mu_eff) * (invsqrtC_ * yw);
  const double ps_norm = ps_.norm();
  const bool hsig =
      ps_norm / std::sqrt(1 - std::pow(1 - p_.c_sigma, 2.0 * double(generation_))) < (1.4 + 2.0 / (n + 1)) * p_.chi_n;
  pc_ = (1 - p_.c_c) * pc_ + (hsig ? std::sqrt(p_.c_c * (2 - p_.c_c) * p_.mu_eff) : 0.0) * yw;
  const double delta = hsig ? 0.0 : p_.c_c * (2 - p_.c_c);
  const double weight_sum = std::accumulate(p_.weights.begin(), p_.weights.end(), 0.0);
  Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(n, n);
  for (int r = 0; r < lambda; ++r) {
    double w = p_.weights[size_t(r)];
    if (w == 0) continue;
    if (w < 0) w *= double(n) / std::max(1e-300, (invsqrtC_ * y[size_t(r)]).squaredNorm());
    rank_mu.noalias() += w * y[size_t(r)] * y[size_t(r)].transpose();
  }
  C_ = (1 + p_.c_1 * delta - p_.c_1 - p_.c_mu * weight_sum) * C_ + p_.c_1 * pc_ * pc_.transpose() + p_.c_mu * rank_mu;
  sigma_ *= std::exp(std::min(1.0, (p_.c_sigma / p_.d_sigma) * (ps_norm / p_.chi_n - 1)));
  decompose();

  // Stopping.
  history_.push_back(values[size_t(order[0])]);
  const bool finite = m_.allFinite() && std::isfinite(sigma_) && C_.allFinite();
  if (!finite) {
    stop_ = CmaesStop::Diverged;
  } else if (best_f_ <= o_.f_target) {
    stop_ = CmaesStop::FTarget;
  } else if (evaluations_ >= o_.max_evaluations) {
    stop_ = CmaesStop::MaxEvaluations;
  } else if (o_.max_generations > 0 && generation_ >= o_.max_generations) {
    stop_ = CmaesStop::MaxGenerations;
  } else {
    bool small = true;
    for (int i = 0; i < n && small; ++i)
      small = sigma_ * std::sqrt(C_(i, i)) < o_.tol_x && sigma_ * std::fabs(pc_[i]) < o_.tol_x;
    const double worst_now = key(order[size_t(lambda - 1)]);
    double lo = values[size_t(order[0])], hi = std::isfinite(worst_now) ? worst_now : lo;
    if (int64_t(history_.size()) >= tolfun_window_)
      for (size_t g = history_.size() - size_t(tolfun_window_); g < history_.size(); ++g)
        lo = std::min(lo, history_[g]), hi = std::max(hi, history_[g]);
    const double condition = (D_.maxCoeff() / D_.minCoeff()) * (D_.maxCoeff() / D_.minCoeff());
    if (small)
      stop_ = CmaesStop::TolX;
    else if (int64_t(history_.size()) >= tolfun_window_ && hi - lo < o_.tol_fun)
      stop_ = CmaesStop::TolFun;
    else if (condition > 1e14)
      stop_ = CmaesStop::ConditionCov;
  }
}

std::vector<double> Cmaes::mean() const { return to_full(m_); }

}  // namespace stacom::physics
