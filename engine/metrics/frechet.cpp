// engine/metrics/frechet.cpp — Gaussian statistics and the Fréchet distance of frechet.h, in double with
// Eigen's symmetric eigensolver.
#include "engine/metrics/frechet.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stacom::metrics {

namespace {

using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::Map<const Matrix> as_matrix(const GaussianStats& s) {
  return Eigen::Map<const Matrix>(s.covariance.data(), s.dim, s.dim);
}

void check_stats(const GaussianStats& s, const char* which) {
  if (s.dim < 1 || s.mean.size() != size_t(s.dim) || s.covariance.size() != size_t(s.dim * s.dim))
    throw std::invalid_argument(std::string("frechet_distance: ") + which +
                                ": mean (D,) and covariance (D, D) expected");
}

// The symmetric square root V·diag(√max(λ, 0))·Vᵀ of a symmetric positive semi-definite matrix.
Matrix psd_sqrt(const Matrix& m) {
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(m);
  const Eigen::VectorXd root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eig.eigenvectors() * root.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

GaussianStats gaussian_statistics(const double* features, int64_t n, int64_t dim) {
  if (n < 2 || dim < 1)
    throw std::invalid_argument("gaussian_statistics: need at least 2 feature vectors of dimension ≥ 1, got " +
                                std::to_string(n) + " × " + std::to_string(dim));
  for (int64_t i = 0; i < n * dim; ++i)
    if (!std::isfinite(features[i]))
      throw std::invalid_argument("gaussian_statistics: feature " + std::to_string(i / dim) + " is not finite");
  GaussianStats s;
  s.dim = dim;
  s.mean.assign(size_t(dim), 0.0);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t d = 0; d < dim; ++d) s.mean[size_t(d)] += features[i * dim + d];
  for (double& m : s.mean) m /= double(n);
  // Centred before the products (two passes): no cancellation when the mean is large against the spread.
  s.covariance.assign(size_t(dim * dim), 0.0);
  std::vector<double> centred(static_cast<size_t>(dim));  // (D,)
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t d = 0; d < dim; ++d) centred[size_t(d)] = features[i * dim + d] - s.mean[size_t(d)];
    for (int64_t r = 0; r < dim; ++r)
      for (int64_t c = 0; c < dim; ++c) s.covariance[size_t(r * dim + c)] += centred[size_t(r)] * centred[size_t(c)];
  }
  for (double& c : s.covariance) c /= double(n - 1);
  return s;
}

double frechet_distance(const GaussianStats& a, const GaussianStats& b) {
  check_stats(a, "first");
  check_stats(b, "second");
  if (a.dim != b.dim)
    throw std::invalid_argument("frechet_distance: dimensions differ (" + std::to_string(a.dim) + " vs " +
                                std::to_string(b.dim) + ")");
  double mean_term = 0;
  for (int64_t d = 0; d < a.dim; ++d)
    mean_term += (a.mean[size_t(d)] - b.mean[size_t(d)]) * (a.mean[size_t(d)] - b.mean[size_t(d)]);
  const Matrix sa = as_matrix(a), sb = as_matrix(b);
  const Matrix root_a = psd_sqrt(sa);
  const Matrix inner = root_a * sb * root_a;  // symmetric PSD, eigenvalues of Σ₁Σ₂
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(0.5 * (inner + inner.transpose()), Eigen::EigenvaluesOnly);
  const double trace_root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().sum();
  // Round-off can leave a tiny negative value for identical inputs: a squared distance is ≥ 0.
  return std::max(0.0, mean_term + sa.trace() + sb.trace() - 2.0 * trace_root);
}

double motion_fid(const MotionFeatureExtractor& extractor, const std::vector<const output::MotionFile*>& generated,
                  const std::vector<const output::MotionFile*>& reference) {
  const int64_t dim = extractor.feature_dim();
  auto features_of = [&](const std::vector<const output::MotionFile*>& files) {
    std::vector<double> f;  // f: (n, D)
    for (const output::MotionFile* m : files)
      for (int64_t s = 0; s < m->samples; ++s) {
        const std::vector<double> v = extractor.extract(*m, s);
        if (int64_t(v.size()) != dim)
          throw std::runtime_error("motion_fid: extractor " + extractor.name() + " returned " +
                                   std::to_string(v.size()) + " features, declared " + std::to_string(dim));
        f.insert(f.end(), v.begin(), v.end());
      }
    return f;
  };
  const std::vector<double> g = features_of(generated), r = features_of(reference);
  return frechet_distance(gaussian_statistics(g.data(), int64_t(g.size()) / dim, dim),
                          gaussian_statistics(r.data(), int64_t(r.size()) / dim, dim));
}

}  // namespace stacom::metrics
