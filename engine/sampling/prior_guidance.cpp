// engine/sampling/prior_guidance.cpp — see prior_guidance.h. One templated body serves the fused float path
// (the discriminators' GEMM forward/backward) and the naive reference in any scalar type (their *_ref).
// The chain follows release_models.prior_log_d line by line: de-normalise, 6D → matrices of joints 1..21
// (body::rot6d_to_matrix, pytorch3d's Gram–Schmidt on rows), the body discriminator on every (s, t, a), the
// interaction discriminator on every (s, t), frame-weighted means; the backward runs the same steps in reverse.
#include "engine/sampling/prior_guidance.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "engine/body/rotations.h"
#include "engine/features/motion_layout.h"

namespace stacom::sampling {

namespace {

using features::kFeatureDim;
using features::kPersons;
using models::kBodyDiscJoints;
using models::kRotationEntries;
constexpr int64_t kRotDim = int64_t(kBodyDiscJoints) * kRotationEntries;  // 189
constexpr int64_t kPersonFeature = models::kInteractionPersonDim;         // 202 = 189 + 10 betas + 3 transl

void check_inputs(const PriorDiscriminators& d, int64_t samples, int64_t frames, const Tensor& mean, const Tensor& std,
                  const std::vector<uint8_t>& frame_valid) {
  if (samples < 1 || frames < 1) throw std::invalid_argument("prior guidance: x must be (S, T, 2, 235) with S, T >= 1");
  if (mean.numel() != kFeatureDim || std.numel() != kFeatureDim)
    throw std::invalid_argument("prior guidance: mean and std must hold 235 values");
  if (!frame_valid.empty() && int64_t(frame_valid.size()) != frames)
    throw std::invalid_argument("prior guidance: frame_valid has " + std::to_string(frame_valid.size()) +
                                " entries for " + std::to_string(frames) + " frames");
  if (d.interaction && d.interaction->config().input_dim != models::kInteractionFeatureDim)
    throw std::invalid_argument("prior guidance: the interaction discriminator must take the 404-d pair feature, not " +
                                std::to_string(d.interaction->config().input_dim));
}

// log D of n input rows of either discriminator (grad may be null): the fused float path or the naive reference.
template <class T, bool kFused, class Disc>
void disc_log_d(const Disc& d, const T* input, int64_t n, T* log_d, T* grad) {
  if constexpr (kFused) {
    Arena scratch;
    d.log_d_grad(input, n, log_d, grad, scratch);
  } else {
    d.template log_d_grad_ref<T>(input, n, log_d, grad);
  }
}

// x, grad: (S, T, 2, F). Returns Σ_s L_s (accumulated in double); per_sample (S) optional.
template <class T, bool kFused>
T prior_impl(const PriorDiscriminators& discs, const T* x, int64_t S, int64_t frames, const Tensor& mean_t,
             const Tensor& std_t, const std::vector<uint8_t>& frame_valid, T* grad, std::vector<float>* per_sample) {
  check_inputs(discs, S, frames, mean_t, std_t, frame_valid);
  const float* mu = mean_t.data();             // (235)
  const float* sigma = std_t.data();           // (235)
  const int64_t rows = S * frames * kPersons;  // one body row per (s, t, a)
  auto weight = [&](int64_t t) { return frame_valid.empty() || frame_valid[size_t(t)] ? T(1) : T(0); };
  T valid_frames = T(0);
  for (int64_t t = 0; t < frames; ++t) valid_frames += weight(t);
  const T frames_norm = std::max(valid_frames, T(1));  // w.sum(dim=1).clamp_min(1), the same for every sample
  auto real = [&](const T* xs, int i) { return xs[i] * T(sigma[i]) + T(mu[i]); };

  // Forward: the de-normalised 6D of joints 1..21 → matrices rot (rows, 21·9).
  std::vector<T> d6(static_cast<size_t>(rows * kBodyDiscJoints * 6));  // d6: (rows, 21, 6) de-normalised
  std::vector<T> rot(static_cast<size_t>(rows * kRotDim));             // rot: (rows, 21, 9)
  for (int64_t r = 0; r < rows; ++r) {
    const T* xs = x + r * kFeatureDim;
    for (int j = 0; j < kBodyDiscJoints; ++j) {
      T* d = &d6[size_t((r * kBodyDiscJoints + j) * 6)];
      for (int k = 0; k < 6; ++k) d[k] = real(xs, (j + 1) * 6 + k);
      body::rot6d_to_matrix(d, &rot[size_t(r * kRotDim + j * kRotationEntries)]);
    }
  }
  std::vector<double> totals(size_t(S), 0.0);
  std::vector<T> drot;   // drot: (rows, 21·9) ∂L/∂rot
  std::vector<T> dpair;  // dpair: (S·T, 404) ∂L/∂feature
  if (grad) drot.assign(rot.size(), T(0));

  if (discs.body) {
    std::vector<T> log_d(static_cast<size_t>(rows));
    std::vector<T> g(grad ? rot.size() : 0);
    disc_log_d<T, kFused>(*discs.body, rot.data(), rows, log_d.data(), grad ? g.data() : nullptr);
    for (int64_t r = 0; r < rows; ++r) {
      const int64_t s = r / (frames * kPersons), t = (r / kPersons) % frames;
      const T c = weight(t) / (T(kPersons) * frames_norm);  // (body·w).sum / (A·frames)
      totals[size_t(s)] += double(c * log_d[size_t(r)]);
      if (grad)
        for (int64_t i = 0; i < kRotDim; ++i) drot[size_t(r * kRotDim + i)] += c * g[size_t(r * kRotDim + i)];
    }
  }
  if (discs.interaction) {
    const int64_t pairs = S * frames;
    // feats: (S·T, 404) = [rot (189), betas (10), transl (3)] of person 0, then of person 1
    std::vector<T> feats(static_cast<size_t>(pairs * 2 * kPersonFeature));
    for (int64_t p = 0; p < pairs; ++p)
      for (int64_t a = 0; a < kPersons; ++a) {
        const int64_t r = p * kPersons + a;
        const T* xs = x + r * kFeatureDim;
        T* f = &feats[size_t((p * 2 + a) * kPersonFeature)];
        std::copy(&rot[size_t(r * kRotDim)], &rot[size_t(r * kRotDim)] + kRotDim, f);
        for (int i = 0; i < features::kNumBetas + features::kTranslDim; ++i)
          f[kRotDim + i] = real(xs, features::kBetasBegin + i);
      }
    std::vector<T> log_d(static_cast<size_t>(pairs));
    if (grad) dpair.assign(feats.size(), T(0));
    disc_log_d<T, kFused>(*discs.interaction, feats.data(), pairs, log_d.data(), grad ? dpair.data() : nullptr);
    for (int64_t p = 0; p < pairs; ++p) {
      const int64_t s = p / frames, t = p % frames;
      const T c = weight(t) / frames_norm;
      totals[size_t(s)] += double(c * log_d[size_t(p)]);
      if (!grad) continue;
      for (int64_t i = 0; i < 2 * kPersonFeature; ++i) dpair[size_t(p * 2 * kPersonFeature + i)] *= c;
      for (int64_t a = 0; a < kPersons; ++a) {
        const T* df = &dpair[size_t((p * 2 + a) * kPersonFeature)];
        T* dr = &drot[size_t((p * kPersons + a) * kRotDim)];
        for (int64_t i = 0; i < kRotDim; ++i) dr[i] += df[i];
      }
    }
  }

  double total = 0;
  for (double v : totals) total += v;
  if (per_sample) per_sample->assign(totals.begin(), totals.end());
  if (!grad) return T(total);

  // Backward: ∂L/∂rot → ∂L/∂(real 6D) through Gram–Schmidt; ∂L/∂(real betas, transl) from the pair feature;
  // real = x·std + mean → ∂L/∂x = ∂L/∂real · std. Every other dim is untouched by the prior: 0.
  std::fill(grad, grad + rows * kFeatureDim, T(0));
  for (int64_t r = 0; r < rows; ++r) {
    T* gx = grad + r * kFeatureDim;
    for (int j = 0; j < kBodyDiscJoints; ++j) {
      T dd6[6] = {T(0), T(0), T(0), T(0), T(0), T(0)};
      body::rot6d_to_matrix_backward(&d6[size_t((r * kBodyDiscJoints + j) * 6)],
                                     &drot[size_t(r * kRotDim + j * kRotationEntries)], dd6);
      for (int k = 0; k < 6; ++k) gx[(j + 1) * 6 + k] = dd6[k] * T(sigma[(j + 1) * 6 + k]);
    }
    if (discs.interaction) {
      const T* df = &dpair[size_t(r * kPersonFeature + kRotDim)];  // row r = (pair p, person a) in that order
      for (int i = 0; i < features::kNumBetas + features::kTranslDim; ++i)
        gx[features::kBetasBegin + i] = df[i] * T(sigma[features::kBetasBegin + i]);
    }
  }
  return T(total);
}

}  // namespace

float prior_log_d_grad(const PriorDiscriminators& discs, const Tensor& x_in, const Tensor& mean, const Tensor& std,
                       const std::vector<uint8_t>& frame_valid, Tensor* grad, std::vector<float>* per_sample) {
  if (x_in.ndim() != 4 || x_in.dim(2) != kPersons || x_in.dim(3) != kFeatureDim)
    throw std::invalid_argument("prior guidance: x must be (S, T, 2, 235), got " + x_in.shape().str());
  const Tensor x = x_in.contiguous(), mean_c = mean.contiguous(), std_c = std.contiguous();
  if (grad && grad->shape() != x.shape()) *grad = Tensor(x.shape());
  return prior_impl<float, true>(discs, x.data(), x.dim(0), x.dim(1), mean_c, std_c, frame_valid,
                                 grad ? grad->data() : nullptr, per_sample);
}

template <class T>
T prior_log_d_grad_ref(const PriorDiscriminators& discs, const T* x, int64_t samples, int64_t frames,
                       const Tensor& mean, const Tensor& std, const std::vector<uint8_t>& frame_valid, T* grad) {
  return prior_impl<T, false>(discs, x, samples, frames, mean.contiguous(), std.contiguous(), frame_valid, grad,
                              nullptr);
}

template float prior_log_d_grad_ref<float>(const PriorDiscriminators&, const float*, int64_t, int64_t, const Tensor&,
                                           const Tensor&, const std::vector<uint8_t>&, float*);
template double prior_log_d_grad_ref<double>(const PriorDiscriminators&, const double*, int64_t, int64_t, const Tensor&,
                                             const Tensor&, const std::vector<uint8_t>&, double*);

}  // namespace stacom::sampling
