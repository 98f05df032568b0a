// engine/sampling/sampler.cpp — the guided Euler sampler (see sampler.h).
#include "engine/sampling/sampler.h"

#include <stdexcept>

#include "engine/models/velocity_transformer.h"

namespace stacom::sampling {

float flow_time(int k, int steps) {
  // torch: ones(B)·k (float32) times dt = 1/K rounded to float32 by the tensor multiply.
  return static_cast<float>(k) * static_cast<float>(1.0 / steps);
}

double smooth_weight_at(int k, const SamplerOptions& options) {
  return k < options.steps - 2 ? static_cast<double>(options.smooth_weight) * (static_cast<double>(k) / options.steps)
                               : 0.0;
}

Tensor guided_velocity(const VelocityFn& velocity, const Tensor& x, int k, const GuidanceContext& context,
                       const SamplerOptions& options, Tensor* v_network, Tensor* contact_grad, Tensor* smooth_grad,
                       Tensor* prior_grad) {
  const int64_t S = x.dim(0), T = x.dim(1);
  const float t = flow_time(k, options.steps);
  const bool predicted_clean = options.guidance_target == GuidanceTarget::PredictedClean;
  Tensor v;  // v: (S, T, 2, F)
  VelocityLinearisation linearised;
  if (predicted_clean) {
    if (!context.velocity_vjp)
      throw std::invalid_argument(
          "sampler: guidance on the predicted clean sample needs GuidanceContext::velocity_vjp");
    linearised = context.velocity_vjp(x, t);
    v = linearised.v;
  } else {
    velocity(x, t, v);
  }
  if (v.shape() != x.shape())
    throw std::runtime_error("sampler: the velocity function returned " + v.shape().str() + " for x " +
                             x.shape().str());
  v = v.contiguous();
  if (v_network) *v_network = v.clone();
  float* pv = v.data();
  // The losses' argument: x itself, or x̂₁ = x + (1 − t)·f(x) (torch: xg + (1 − t)·v_graph, float32).
  const float one_minus_t = 1.f - t;
  Tensor x_hat;  // x_hat: (S, T, 2, F), only for PredictedClean
  if (predicted_clean) {
    const Tensor xc = x.contiguous();
    x_hat = Tensor(x.shape());
    for (int64_t i = 0; i < x_hat.numel(); ++i) x_hat.data()[i] = xc.data()[i] + one_minus_t * pv[i];
  }
  const Tensor& at = predicted_clean ? x_hat : x;
  // g = ∂L/∂(at) → ∂L/∂x in place: the identity for State; for x̂₁ also the path through the network,
  // g + (∂f/∂x)ᵀ·((1 − t)·g) (one pullback per loss, as torch's one autograd.grad per loss).
  auto to_state_gradient = [&](Tensor& g) {
    if (!predicted_clean) return;
    Tensor u(g.shape());  // u: (S, T, 2, F) the cotangent of f
    for (int64_t i = 0; i < u.numel(); ++i) u.data()[i] = one_minus_t * g.data()[i];
    const Tensor through = linearised.pullback(u);
    for (int64_t i = 0; i < g.numel(); ++i) g.data()[i] += through.data()[i];
  };
  ContactTarget target{context.contact_points, context.contact_valid, options.hand_order};
  if (options.contact_weight != 0.f && context.body && context.halpe && any_contact(target)) {
    Tensor g;  // g: (S, T, 2, F)
    contact_loss_grad(*context.body, *context.halpe, at, *context.mean, *context.std, target, g);
    to_state_gradient(g);
    apply_contact_mask(g);
    // v − 200·g_c: torch multiplies in float32 (the Python scalar becomes float32), then subtracts.
    for (int64_t i = 0; i < v.numel(); ++i) pv[i] = pv[i] - options.contact_weight * g.data()[i];
    if (contact_grad) *contact_grad = std::move(g);
  }
  const double w_s = smooth_weight_at(k, options);
  if (w_s > 0) {
    const Tensor xc = at.contiguous();
    Tensor g(x.shape());                    // g: (S, T, 2, F)
    const std::vector<uint8_t> every_pair;  // an empty mask: all frame pairs
    smooth_loss_grad<float>(xc.data(), S, T, options.mask_padded_frames ? context.frame_valid : every_pair, g.data());
    to_state_gradient(g);
    const float w = static_cast<float>(w_s);
    for (int64_t i = 0; i < v.numel(); ++i) pv[i] = pv[i] - w * g.data()[i];
    if (smooth_grad) *smooth_grad = std::move(g);
  }
  const PriorDiscriminators discs{context.body_disc, context.interaction_disc};
  if (options.prior_weight != 0.f && discs.any()) {
    if (!context.mean || !context.std) throw std::invalid_argument("sampler: the prior needs global_mean/global_std");
    Tensor g;  // g: (S, T, 2, F) ∂L_p/∂x_k
    prior_log_d_grad(discs, at, *context.mean, *context.std, context.frame_valid, &g);
    to_state_gradient(g);
    // v + η·g_p: guidance raises log D (release_models.guidance_step: v = v + prior_weight * grad_p, float32).
    for (int64_t i = 0; i < v.numel(); ++i) pv[i] = pv[i] + options.prior_weight * g.data()[i];
    if (prior_grad) *prior_grad = std::move(g);
  }
  return v;
}

SamplerOptions defaults_for(const models::VelocityConfig& config) {
  SamplerOptions o;
  o.steps = config.sampler.steps;
  o.integration_strength = config.sampler.integration_strength;
  o.contact_weight = config.sampler.contact_guidance;
  o.smooth_weight = config.sampler.smooth_guidance;
  o.prior_weight = config.sampler.prior_guidance;
  o.guidance_target =
      config.sampler.guidance_on_predicted_clean ? GuidanceTarget::PredictedClean : GuidanceTarget::State;
  return o;
}

StageHook identity_stage_hook() {
  return [](const StageInput& in, Tensor&) {
    StageResult r;
    r.name = "identity";
    r.log.push_back("stage hook at k = " + std::to_string(in.step) + ": identity (the state is left as it is)");
    return r;
  };
}

std::vector<std::vector<features::PersonParams>> decode_state(const StageInput& input, const Tensor& x) {
  if (!input.context || !input.context->mean || !input.context->std)
    throw std::invalid_argument("decode_state: the stage input has no normalisation statistics");
  if (x.ndim() != 4 || x.dim(2) != 2 || x.dim(3) != features::kFeatureDim)
    throw std::invalid_argument("decode_state: x must be (S, T, 2, 235), got " + x.shape().str());
  Tensor raw = x.clone();
  features::denormalise(raw, *input.context->mean, *input.context->std);
  std::vector<std::vector<features::PersonParams>> people(size_t(raw.dim(0)));
  for (int64_t s = 0; s < raw.dim(0); ++s)
    for (int64_t p = 0; p < 2; ++p)
      people[size_t(s)].push_back(features::decode_person(raw.select(0, s).select(1, p).contiguous()));
  return people;
}

void apply_held_frames(const HeldFrames& held, const Tensor& x0, float t, bool exact, Tensor& x) {
  const int64_t S = x.dim(0), T = x.dim(1), row = 2 * features::kFeatureDim;
  if (int64_t(held.weight.size()) != T || held.target.shape() != x.shape() || x0.shape() != x.shape())
    throw std::invalid_argument("sampler: held frames must match the state (S, T, 2, 235) and have T weights");
  for (int64_t s = 0; s < S; ++s)
    for (int64_t f = 0; f < T; ++f) {
      const float w = held.weight[size_t(f)];
      if (w <= 0.f) continue;
      const int64_t base = (s * T + f) * row;
      float* px = x.data() + base;
      const float* pt = held.target.data() + base;
      const float* pn = x0.data() + base;
      for (int64_t i = 0; i < row; ++i) {
        const float on_path = exact ? pt[i] : (1.f - t) * pn[i] + t * pt[i];
        px[i] = w >= 1.f ? on_path : w * on_path + (1.f - w) * px[i];
      }
    }
}

SampleResult guided_sample(const VelocityFn& velocity, const Tensor& x0, const GuidanceContext& context,
                           const SamplerOptions& options, const StageHook& hook, StageInput stage_input,
                           const HeldFrames* held) {
  if (x0.ndim() != 4 || x0.dim(2) != 2 || x0.dim(3) != features::kFeatureDim)
    throw std::invalid_argument("sampler: x0 must be (S, T, 2, 235), got " + x0.shape().str());
  if (options.steps < 1) throw std::invalid_argument("sampler: steps must be >= 1");
  if (!context.mean || !context.std) throw std::invalid_argument("sampler: global_mean/global_std are required");
  const StageHook stage = hook ? hook : identity_stage_hook();
  const float dt = static_cast<float>(1.0 / options.steps);
  SampleResult result;
  Tensor x = x0.clone();  // x: (S, T, 2, F) normalised
  if (options.record_steps) result.x_steps.push_back(x.clone());
  for (int k = 0; k < options.steps; ++k) {
    Tensor v_net, g_c, g_s, g_p;
    Tensor v = guided_velocity(velocity, x, k, context, options, options.record_steps ? &v_net : nullptr,
                               options.record_steps ? &g_c : nullptr, options.record_steps ? &g_s : nullptr,
                               options.record_steps ? &g_p : nullptr);
    float* px = x.data();
    const float* pv = v.data();
    // x_{k+1} = x_k + (s·v)·dt, in the release's order of float32 operations.
    for (int64_t i = 0; i < x.numel(); ++i) px[i] = px[i] + (pv[i] * options.integration_strength) * dt;
    const bool last = k == options.steps - 1;
    if (held) apply_held_frames(*held, x0, flow_time(k + 1, options.steps), last, x);
    if (k == options.steps - 2) {
      stage_input.step = k;
      stage_input.steps = options.steps;
      stage_input.context = &context;
      StageResult r = stage(stage_input, x);
      for (const std::string& line : r.log) result.log.push_back(line);
      for (const std::string& w : r.warnings) result.log.push_back("warning: " + w);
      result.stages.push_back(std::move(r));
      if (held) apply_held_frames(*held, x0, flow_time(k + 1, options.steps), last, x);
    }
    if (options.record_steps) {
      result.x_steps.push_back(x.clone());
      result.v_steps.push_back(std::move(v_net));
      result.contact_grads.push_back(std::move(g_c));
      result.smooth_grads.push_back(std::move(g_s));
      result.prior_grads.push_back(std::move(g_p));
    }
  }
  result.final_normalised = x.clone();
  features::denormalise(x, *context.mean, *context.std);
  result.out = std::move(x);
  return result;
}

Tensor make_noise(uint64_t seed, int64_t samples, int64_t frames, uint64_t stream_offset) {
  Tensor x({samples, frames, 2, features::kFeatureDim});  // x: (S, T, 2, F)
  const int64_t per_sample = frames * 2 * features::kFeatureDim;
  for (int64_t s = 0; s < samples; ++s) {
    Rng rng(seed, static_cast<uint64_t>(s) + stream_offset);
    for (int64_t i = 0; i < per_sample; ++i) x.data()[s * per_sample + i] = static_cast<float>(rng.normal());
  }
  return x;
}

}  // namespace stacom::sampling
