// engine/metrics/frechet.h — the Fréchet distance between two Gaussians (the "FID" of motion generation,
// Heusel et al. 2017) and the interface of the motion feature extractor that FID needs.
//
// FID compares the distributions of features of generated and reference motions: fit a Gaussian to each
// set of feature vectors and take
//   d² = ‖μ₁ − μ₂‖² + Tr(Σ₁ + Σ₂ − 2·(Σ₁Σ₂)^½).
// The extractor is a trained network (text-to-motion work trains a motion encoder for it); the project ships
// none yet, so `stacom eval` reports FID as skipped and says why; the distance itself is implemented and tested
// here on Gaussians whose answer is known in closed form.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/output/motion_npz.h"

namespace stacom::metrics {

struct GaussianStats {
  int64_t dim = 0;
  std::vector<double> mean;        // (D,)
  std::vector<double> covariance;  // (D, D) row-major, symmetric
};

// Sample mean and unbiased sample covariance (divided by n − 1, as numpy.cov and the usual FID code do).
// features: (n, D), n ≥ 2. Throws std::invalid_argument on n < 2, D < 1 or non-finite values.
GaussianStats gaussian_statistics(const double* features, int64_t n, int64_t dim);

// d² above. Tr((Σ₁Σ₂)^½) is computed as Tr((A·Σ₂·A)^½) with A = Σ₁^½: A·Σ₂·A is symmetric positive
// semi-definite and has the eigenvalues of Σ₁Σ₂, so the trace is the sum of the square roots of its
// eigenvalues (negative round-off eigenvalues are taken as 0). Throws on a dimension mismatch.
double frechet_distance(const GaussianStats& a, const GaussianStats& b);

// Turns one sample of a motion file into a fixed-length feature vector. Implementations hold their own
// (immutable) weights; extract() may be called from several threads at once.
class MotionFeatureExtractor {
 public:
  virtual ~MotionFeatureExtractor() = default;
  virtual std::string name() const = 0;
  virtual int64_t feature_dim() const = 0;
  // features of sample `sample` of `motion` (its valid frames only): (feature_dim,)
  virtual std::vector<double> extract(const output::MotionFile& motion, int64_t sample) const = 0;
};

// FID between the samples of two sets of motion files (every sample of every file is one feature vector;
// each set needs at least 2 vectors).
double motion_fid(const MotionFeatureExtractor& extractor, const std::vector<const output::MotionFile*>& generated,
                  const std::vector<const output::MotionFile*>& reference);

}  // namespace stacom::metrics
