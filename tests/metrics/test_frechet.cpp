// tests/metrics/test_frechet.cpp — the Fréchet distance of engine/metrics/frechet.h on Gaussians whose
// distance is known in closed form, and on samples drawn from them; the FID driver through a stand-in
// feature extractor.
#include <doctest/doctest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "engine/metrics/frechet.h"
#include "engine/random.h"

using namespace stacom;
using namespace stacom::metrics;

namespace {

GaussianStats stats(std::vector<double> mean, std::vector<double> cov) {
  GaussianStats s;
  s.dim = int64_t(mean.size());
  s.mean = std::move(mean);
  s.covariance = std::move(cov);
  return s;
}

// Features (n, 2) from N(mean, L·Lᵀ) with L lower-triangular [[a, 0], [b, c]].
std::vector<double> draw(int64_t n, double m0, double m1, double a, double b, double c, uint64_t seed) {
  Rng rng(seed);
  std::vector<double> f;
  for (int64_t i = 0; i < n; ++i) {
    const double z0 = rng.normal(), z1 = rng.normal();
    f.push_back(m0 + a * z0);
    f.push_back(m1 + b * z0 + c * z1);
  }
  return f;
}

// A stand-in extractor with a known output: (sample index, frame count).
class SampleIndexFeatures : public MotionFeatureExtractor {
 public:
  std::string name() const override { return "sample-index"; }
  int64_t feature_dim() const override { return 2; }
  std::vector<double> extract(const output::MotionFile& m, int64_t sample) const override {
    return {double(sample), double(m.frames)};
  }
};

}  // namespace

TEST_CASE("Frechet distance: identical Gaussians 0; commuting covariances ||dmu||^2 + sum (sigma1 - sigma2)^2") {
  const GaussianStats a = stats({1, 2, 3}, {4, 0, 0, 0, 9, 0, 0, 0, 0.25});
  CHECK(frechet_distance(a, a) == doctest::Approx(0.0).epsilon(1e-12));
  const GaussianStats b = stats({1.5, 2, 1}, {1, 0, 0, 0, 16, 0, 0, 0, 0.25});
  // ‖Δμ‖² = 0.25 + 4; Σ(σ₁ − σ₂)² = (2 − 1)² + (3 − 4)² + 0.
  CHECK(frechet_distance(a, b) == doctest::Approx(4.25 + 2.0).epsilon(1e-12));
  CHECK(frechet_distance(b, a) == doctest::Approx(frechet_distance(a, b)).epsilon(1e-12));
}

TEST_CASE("Frechet distance: non-commuting 2x2 covariances against Tr sqrt(M) = sqrt(tr M + 2 sqrt(det M))") {
  // For 2×2 M with eigenvalues λ₁, λ₂ ≥ 0: (√λ₁ + √λ₂)² = tr M + 2√det M. M = Σ₁Σ₂ has the eigenvalues of the
  // symmetric Σ₁^½Σ₂Σ₁^½, so Tr (Σ₁Σ₂)^½ = √(tr(Σ₁Σ₂) + 2√(det Σ₁ · det Σ₂)).
  const double s1[4] = {2.0, 0.7, 0.7, 1.0}, s2[4] = {0.5, -0.3, -0.3, 3.0};
  const double tr12 = s1[0] * s2[0] + s1[1] * s2[2] + s1[2] * s2[1] + s1[3] * s2[3];
  const double det = (s1[0] * s1[3] - s1[1] * s1[2]) * (s2[0] * s2[3] - s2[1] * s2[2]);
  const double expected =
      0.3 * 0.3 + 0.4 * 0.4 + (s1[0] + s1[3]) + (s2[0] + s2[3]) - 2 * std::sqrt(tr12 + 2 * std::sqrt(det));
  const GaussianStats a = stats({0, 0}, {s1[0], s1[1], s1[2], s1[3]});
  const GaussianStats b = stats({0.3, -0.4}, {s2[0], s2[1], s2[2], s2[3]});
  CHECK(frechet_distance(a, b) == doctest::Approx(expected).epsilon(1e-10));
  // A singular covariance (a degenerate Gaussian) is allowed.
  const GaussianStats flat = stats({0, 0}, {1, 1, 1, 1});
  CHECK(std::isfinite(frechet_distance(flat, b)));
  CHECK(frechet_distance(flat, flat) == doctest::Approx(0.0).epsilon(1e-9));
  CHECK_THROWS_AS(frechet_distance(a, stats({0}, {1})), std::invalid_argument);
}

TEST_CASE("Frechet distance from samples converges to the closed form") {
  // Σ₁ = L₁L₁ᵀ with L₁ = [[1.5, 0], [0.6, 0.8]], Σ₂ with L₂ = [[0.7, 0], [-0.4, 1.3]].
  const int64_t n = 40000;
  const std::vector<double> f1 = draw(n, 0.0, 1.0, 1.5, 0.6, 0.8, 11), f2 = draw(n, 0.5, 0.0, 0.7, -0.4, 1.3, 12);
  const GaussianStats a = gaussian_statistics(f1.data(), n, 2), b = gaussian_statistics(f2.data(), n, 2);
  CHECK(a.mean[0] == doctest::Approx(0.0).epsilon(0.02).scale(1));
  CHECK(a.covariance[0] == doctest::Approx(2.25).epsilon(0.03));
  CHECK(a.covariance[1] == doctest::Approx(0.9).epsilon(0.05));
  CHECK(a.covariance[1] == a.covariance[2]);
  const GaussianStats exact_a = stats({0, 1}, {2.25, 0.9, 0.9, 0.36 + 0.64});
  const GaussianStats exact_b = stats({0.5, 0}, {0.49, -0.28, -0.28, 0.16 + 1.69});
  const double exact = frechet_distance(exact_a, exact_b);
  // Statistical error of the estimate at n = 40000 is about 1e-2 here.
  CHECK(frechet_distance(a, b) == doctest::Approx(exact).epsilon(0.03));
  // Two samples of the same Gaussian: close to 0.
  const std::vector<double> f3 = draw(n, 0.0, 1.0, 1.5, 0.6, 0.8, 13);
  CHECK(frechet_distance(a, gaussian_statistics(f3.data(), n, 2)) < 0.01);
}

TEST_CASE("gaussian_statistics: unbiased covariance, input checks") {
  const double f[6] = {1, 2, 3, 4, 5, 9};  // 3 vectors of 2
  const GaussianStats s = gaussian_statistics(f, 3, 2);
  CHECK(s.mean[0] == doctest::Approx(3.0));
  CHECK(s.mean[1] == doctest::Approx(5.0));
  CHECK(s.covariance[0] == doctest::Approx(4.0));   // ((−2)² + 0 + 2²) / 2
  CHECK(s.covariance[1] == doctest::Approx(7.0));   // ((−2)(−3) + 0 + 2·4) / 2
  CHECK(s.covariance[3] == doctest::Approx(13.0));  // (9 + 1 + 16) / 2
  CHECK_THROWS_AS(gaussian_statistics(f, 1, 2), std::invalid_argument);
  const double bad[4] = {1, NAN, 2, 3};
  CHECK_THROWS_AS(gaussian_statistics(bad, 2, 2), std::invalid_argument);
}

TEST_CASE("motion_fid: features of every sample of every file, through the extractor interface") {
  // Features (s, T) for sample s of a T-frame file: 3 samples of 4 frames vs 3 samples of 7 frames have the same
  // spread on axis 0 and means 3 apart on axis 1 (no spread there): FID = 3² = 9.
  const output::MotionFile four = output::MotionFile::zeros(3, 4), seven = output::MotionFile::zeros(3, 7);
  const SampleIndexFeatures features;
  CHECK(motion_fid(features, {&four}, {&four}) == doctest::Approx(0.0).epsilon(1e-12));
  CHECK(motion_fid(features, {&four}, {&seven}) == doctest::Approx(9.0).epsilon(1e-12));
  // Two files of 3 samples against one: 6 vectors (0 1 2 0 1 2, variance 0.8) against 3 (variance 1):
  // (√1 − √0.8)² on axis 0.
  CHECK(motion_fid(features, {&four, &four}, {&four}) ==
        doctest::Approx(std::pow(1.0 - std::sqrt(0.8), 2)).epsilon(1e-9));
  // One sample is not a distribution.
  const output::MotionFile one = output::MotionFile::zeros(1, 4);
  CHECK_THROWS_AS(motion_fid(features, {&one}, {&four}), std::invalid_argument);
}
