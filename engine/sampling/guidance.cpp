// engine/sampling/guidance.cpp — contact and smoothness guidance losses with their gradients (see guidance.h).
#include "engine/sampling/guidance.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "engine/body/rotations.h"
#include "kernels/autodiff/shape.h"
#include "kernels/tape.h"

namespace stacom::sampling {

using features::kFeatureDim;

template <class T>
T smooth_loss_grad(const T* x, int64_t samples, int64_t frames, const std::vector<uint8_t>& frame_valid, T* grad) {
  constexpr int P = 2;
  const int64_t person_stride = kFeatureDim, frame_stride = P * kFeatureDim, sample_stride = frames * frame_stride;
  T total = 0;
  for (int64_t s = 0; s < samples; ++s) {
    // denom = Σ mask over (t, a) pairs, as release_models.smooth_loss.
    int64_t pairs = 0;
    for (int64_t t = 0; t + 1 < frames; ++t)
      if (frame_valid.empty() || (frame_valid[t] && frame_valid[t + 1])) pairs += P;
    if (pairs == 0) continue;  // the reference gives 0 (and no gradient) for a sample without a valid pair
    const T inv = T(1) / T(pairs);
    T sum = 0;
    for (int64_t t = 0; t + 1 < frames; ++t) {
      if (!frame_valid.empty() && !(frame_valid[t] && frame_valid[t + 1])) continue;
      for (int a = 0; a < P; ++a) {
        const T* x0 = x + s * sample_stride + t * frame_stride + a * person_stride;  // x_{t,a}: (F)
        const T* x1 = x0 + frame_stride;                                             // x_{t+1,a}
        for (int f = 0; f < kFeatureDim; ++f) {
          if (f >= features::kPoseDim && f < features::kTranslBegin) continue;  // betas are not smoothed
          const T d = x1[f] - x0[f];
          sum += d * d;
          if (grad) {
            // s = Σ d² with d = x_{t+1} − x_t: ∂/∂x_{t+1} = 2d, ∂/∂x_t = −2d, both scaled by 1/denom.
            T* g0 = grad + s * sample_stride + t * frame_stride + a * person_stride;
            g0[f] -= 2 * d * inv;
            g0[frame_stride + f] += 2 * d * inv;
          }
        }
      }
    }
    total += sum * inv;
  }
  return total;
}
template float smooth_loss_grad<float>(const float*, int64_t, int64_t, const std::vector<uint8_t>&, float*);
template double smooth_loss_grad<double>(const double*, int64_t, int64_t, const std::vector<uint8_t>&, double*);

template <class T>
T wrist_contact_loss_grad(const T* kp, int64_t samples, int64_t frames, const T* contact_points, const T* contact_valid,
                          features::HandOrder order, T* dkp) {
  constexpr int P = 2, H = 2, K = features::kHalpeKeypoints;
  const int halpe_of_slot[H] = {features::halpe_keypoint_for_slot(0, order),
                                features::halpe_keypoint_for_slot(1, order)};
  T total = 0;
  for (int64_t s = 0; s < samples; ++s) {
    int64_t active = 0;
    for (int64_t i = 0; i < frames * P; ++i) {
      T wsum = 0;
      for (int h = 0; h < H; ++h) wsum += contact_valid[i * H + h];
      if (wsum > 0) ++active;
    }
    const T inv_active = T(1) / T(std::max<int64_t>(active, 1));
    T sum = 0;
    for (int64_t i = 0; i < frames * P; ++i) {  // i = (t, a)
      const T* w = contact_valid + i * H;       // (2)
      const T wsum = w[0] + w[1];
      if (!(wsum > 0)) continue;
      const T denom = std::max(wsum, T(1e-6));
      const T* c = contact_points + i * H * 3;         // (2, 3)
      const T* k = kp + (s * frames * P + i) * K * 3;  // (26, 3)
      T n = 0;
      for (int h = 0; h < H; ++h) {
        const T* hand = k + halpe_of_slot[h] * 3;
        T sq = 0;
        for (int d = 0; d < 3; ++d) sq += (hand[d] - c[h * 3 + d]) * (hand[d] - c[h * 3 + d]);
        n += w[h] * sq;
        if (dkp) {
          // n = Σ_h w_h‖H_h − c_h‖² / denom, L = Σ n / #active → ∂L/∂H_h = 2 w_h (H_h − c_h) / (denom·#active).
          T* g = dkp + (s * frames * P + i) * K * 3 + halpe_of_slot[h] * 3;
          for (int d = 0; d < 3; ++d) g[d] += 2 * w[h] * (hand[d] - c[h * 3 + d]) / denom * inv_active;
        }
      }
      sum += n / denom;
    }
    total += sum * inv_active;
  }
  return total;
}
template float wrist_contact_loss_grad<float>(const float*, int64_t, int64_t, const float*, const float*,
                                              features::HandOrder, float*);
template double wrist_contact_loss_grad<double>(const double*, int64_t, int64_t, const double*, const double*,
                                                features::HandOrder, double*);

bool any_contact(const ContactTarget& target) {
  if (!target.valid || target.valid->empty()) return false;
  const Tensor v = target.valid->contiguous();
  for (int64_t i = 0; i < v.numel(); ++i)
    if (v.data()[i] > 0) return true;
  return false;
}

float contact_loss_grad(const body::BodyModel& model, const body::KeypointPlan& halpe, const Tensor& x_in,
                        const Tensor& mean_in, const Tensor& std_in, const ContactTarget& target, Tensor& grad) {
  if (x_in.ndim() != 4 || x_in.dim(2) != 2 || x_in.dim(3) != kFeatureDim)
    throw std::invalid_argument("contact guidance: x must be (S, T, 2, 235), got " + x_in.shape().str());
  const int64_t S = x_in.dim(0), T = x_in.dim(1), N = S * T * 2;
  if (!target.points || !target.valid || target.points->numel() != T * 12 || target.valid->numel() != T * 4)
    throw std::invalid_argument(
        "contact guidance: contact_points (T, 2, 2, 3) / contact_valid (T, 2, 2) must match "
        "the state's T = " +
        std::to_string(T));
  if (halpe.num_keypoints() != features::kHalpeKeypoints)
    throw std::invalid_argument("contact guidance: the keypoint plan must hold the 26 Halpe keypoints");
  if (!any_contact(target)) return 0.f;
  const Tensor x = x_in.contiguous(), mean = mean_in.contiguous(), std = std_in.contiguous();
  constexpr int J = features::kBodyJointsUsed;
  Tensor d6({N * J, 6});  // d6: (N·22, 6) de-normalised 6D of joints 0..21
  Tensor betas({N, 10});  // betas: (N, 10) raw normalised values (§7.11)
  Tensor transl({N, 3});  // transl: (N, 3) de-normalised
  for (int64_t n = 0; n < N; ++n) {
    const float* row = x.data() + n * kFeatureDim;
    for (int k = 0; k < J * 6; ++k) d6.data()[n * J * 6 + k] = row[k] * std.data()[k] + mean.data()[k];
    for (int b = 0; b < 10; ++b) betas.data()[n * 10 + b] = row[features::kBetasBegin + b];
    for (int c = 0; c < 3; ++c) {
      const int f = features::kTranslBegin + c;
      transl.data()[n * 3 + c] = row[f] * std.data()[f] + mean.data()[f];
    }
  }
  Tape tape;
  const Var v_d6 = tape.input(d6, true);
  const Var v_betas = tape.input(betas, true);
  const Var v_transl = tape.input(transl, true);
  // 6D → matrix → axis-angle → batch_rodrigues: the release's chain (its autograd runs through all of it).
  const Var rot = body::rot6d_to_matrix(tape, v_d6);
  const Var aa = body::matrix_to_axis_angle(tape, rot);
  const Var rod = reshape(tape, body::axis_angle_to_matrix(tape, aa), Shape{N, J, 9});  // (N, 22, 9)
  body::BodyRequest request;
  request.keypoints = &halpe;
  const body::BodyVars out = body::body_forward(tape, model, rod, v_betas, v_transl, request);
  const Tensor& kp = tape.value(out.keypoints);  // (N, 26, 3)
  Tensor dkp(kp.shape());                        // (N, 26, 3)
  const Tensor kpc = kp.contiguous(), cp = target.points->contiguous(), cv = target.valid->contiguous();
  const float loss =
      wrist_contact_loss_grad<float>(kpc.data(), S, T, cp.data(), cv.data(), target.hand_order, dkp.data());
  tape.backward(out.keypoints, &dkp);
  const Tensor& g_d6 = tape.grad(v_d6);          // (N·22, 6)
  const Tensor& g_betas = tape.grad(v_betas);    // (N, 10)
  const Tensor& g_transl = tape.grad(v_transl);  // (N, 3)
  grad = Tensor(x.shape());                      // grad: (S, T, 2, F); joints 22/23 and Halpe dims stay 0
  for (int64_t n = 0; n < N; ++n) {
    float* g = grad.data() + n * kFeatureDim;
    // Inverts the de-normalisation d6 = x·std + mean (and transl likewise): dx = d(d6)·std.
    for (int k = 0; k < J * 6; ++k) g[k] = g_d6.data()[n * J * 6 + k] * std.data()[k];
    for (int b = 0; b < 10; ++b) g[features::kBetasBegin + b] = g_betas.data()[n * 10 + b];
    for (int c = 0; c < 3; ++c) {
      const int f = features::kTranslBegin + c;
      g[f] = g_transl.data()[n * 3 + c] * std.data()[f];
    }
  }
  return loss;
}

void apply_contact_mask(Tensor& grad) {
  const std::vector<uint8_t> keep = features::contact_gradient_mask();
  const int64_t rows = grad.numel() / kFeatureDim;
  float* g = grad.data();  // g: (rows, F) contiguous
  for (int64_t r = 0; r < rows; ++r)
    for (int f = 0; f < kFeatureDim; ++f)
      if (!keep[f]) g[r * kFeatureDim + f] = 0.f;
}

}  // namespace stacom::sampling
