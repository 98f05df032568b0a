// engine/models/contact_regressor.cpp — see contact_regressor.h. Module tree and forward from
// tools/reference/release_models.py ContactPointGenerator (docs/RELEASE_NETWORKS.md §2): the temporal
// encoder is torch's nn.TransformerEncoderLayer, post-norm, GELU (erf), no positional encoding, no mask.
#include "engine/models/contact_regressor.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "engine/models/weights_spec.h"
#include "kernels/arena.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/attention.h"
#include "kernels/ops/layer_norm.h"
#include "kernels/ops/linear.h"

namespace stacom::models {

namespace {

constexpr int kQueries = 4;  // person·2 + hand
constexpr int kObjectPoseDim = 12;

void gelu(float* x, int64_t n) { activation_forward_f32(Activation::GeluErf, x, n, x); }

}  // namespace

ContactConfig ContactConfig::full() { return ContactConfig{}; }
ContactConfig ContactConfig::reduced() {
  ContactConfig c;
  c.hidden_dim = 32;
  c.num_heads = 4;
  c.num_layers = 2;
  c.ff_size = 64;
  c.point_feat_dim = 16;
  return c;
}
ContactConfig ContactConfig::from_json(const nlohmann::json& config, const std::string& file) {
  if (!config.is_object()) throw wf::FormatError(file, "config", "expected an object");
  ContactConfig c;
  c.hidden_dim = config_int(config, "hidden_dim", c.hidden_dim, file);
  c.num_heads = config_int(config, "num_heads", c.num_heads, file);
  c.num_layers = config_int(config, "num_layers", c.num_layers, file);
  c.ff_size = config_int(config, "ff_size", c.ff_size, file);
  c.point_feat_dim = config_int(config, "point_feat_dim", c.point_feat_dim, file);
  c.point_input_dim = config_int(config, "point_input_dim", c.point_input_dim, file);
  c.bps_dim = config_int(config, "bps_dim", c.bps_dim, file);
  if (c.point_input_dim != 7) throw wf::FormatError(file, "config.point_input_dim", "expected 7");
  if (c.hidden_dim % c.num_heads != 0)
    throw wf::FormatError(file, "config.num_heads", "hidden_dim is not divisible by num_heads");
  if (config.contains("layer_norm_eps")) c.layer_norm_eps = config.at("layer_norm_eps").get<float>();
  return c;
}

std::vector<wf::TensorSpec> contact_tensor_specs(const ContactConfig& cfg) {
  const int64_t h = cfg.hidden_dim, pf = cfg.point_feat_dim;
  std::vector<wf::TensorSpec> s;
  // state_dict order: query_embed is the root's own parameter and comes first.
  s.push_back({"query_embed", {kQueries, h}});
  add_layer_norm(s, "pose_proj.0", kObjectPoseDim);
  add_linear(s, "pose_proj.1", kObjectPoseDim, h);
  add_layer_norm(s, "bps_proj.0", cfg.bps_dim);
  add_linear(s, "bps_proj.1", cfg.bps_dim, h);
  add_linear(s, "point_mlp.0", cfg.point_input_dim, pf);
  add_linear(s, "point_mlp.2", pf, pf);
  add_linear(s, "affordance_embed.0", 1, pf);
  add_linear(s, "affordance_context.0", pf, h);
  for (int i = 0; i < cfg.num_layers; ++i) {
    const std::string l = "temporal_encoder.layers." + std::to_string(i) + ".";
    add_mha(s, l + "self_attn", h);
    add_linear(s, l + "linear1", h, cfg.ff_size);
    add_linear(s, l + "linear2", cfg.ff_size, h);
    add_layer_norm(s, l + "norm1", h);
    add_layer_norm(s, l + "norm2", h);
  }
  add_linear(s, "query_mlp.0", 2 * h, h);
  add_linear(s, "query_mlp.2", h, h);
  add_linear(s, "point_head", h, 3);
  add_linear(s, "valid_head", h, 1);
  return s;
}

ContactRegressor::ContactRegressor(const ContactConfig& cfg, const TensorSource& source)
    : cfg_(cfg), params_(take_params(contact_tensor_specs(cfg), source, "contact regressor")) {}

ContactRegressor ContactRegressor::load(const wf::WeightsFile& file) {
  check_architecture(file, kContactArchitecture);
  const ContactConfig cfg = ContactConfig::from_json(file.manifest().config, file.path());
  file.validate(contact_tensor_specs(cfg));
  return ContactRegressor(cfg, file_tensors(file));
}
ContactRegressor ContactRegressor::load(const std::string& path) { return load(wf::WeightsFile::open(path)); }

const Tensor& ContactRegressor::param(const std::string& name) const {
  return find_param(params_, name, "contact regressor");
}

ContactRegressor::Output ContactRegressor::forward(const Tensor& obj_bps_in, const Tensor& obj_pose_in,
                                                   const Tensor& obj_points_in) const {
  const int64_t T = obj_pose_in.ndim() == 3 ? obj_pose_in.dim(0) : 0;
  if (T <= 0 || obj_pose_in.shape() != Shape{T, 4, 4})
    throw std::invalid_argument("contact regressor: obj_pose: expected (T, 4, 4), got " + obj_pose_in.shape().str());
  const int64_t B = cfg_.bps_dim, h = cfg_.hidden_dim, pf = cfg_.point_feat_dim;
  const bool bps_per_frame = obj_bps_in.ndim() == 2;
  if (obj_bps_in.shape() != (bps_per_frame ? Shape{T, B} : Shape{B}))
    throw std::invalid_argument("contact regressor: obj_bps: expected (" + std::to_string(B) + ") or (T, " +
                                std::to_string(B) + "), got " + obj_bps_in.shape().str());
  if (obj_points_in.ndim() != 3 || obj_points_in.dim(0) != T || obj_points_in.dim(2) != 7 || obj_points_in.dim(1) < 1)
    throw std::invalid_argument("contact regressor: obj_points: expected (T, N, 7), got " +
                                obj_points_in.shape().str());
  const int64_t N = obj_points_in.dim(1);
  const Tensor pose = obj_pose_in.contiguous(), bps_in = obj_bps_in.contiguous(), pts = obj_points_in.contiguous();
  Arena arena;
  const float eps = cfg_.layer_norm_eps;
  auto P = [&](const std::string& n) { return param(n).data(); };

  // frame_cond (T, h) = GELU(Linear(LN(pose12))) + GELU(Linear(LN(bps)))
  float* pose12 = arena.alloc({T, kObjectPoseDim}).data();  // pose12: (T, 12)
  float* bps = arena.alloc({T, B}).data();                  // bps: (T, bps_dim)
  for (int64_t t = 0; t < T; ++t) {
    const float* m = pose.data() + t * 16;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) pose12[t * 12 + r * 3 + k] = m[r * 4 + k];
    for (int r = 0; r < 3; ++r) pose12[t * 12 + 9 + r] = m[r * 4 + 3];
    std::memcpy(bps + t * B, bps_in.data() + (bps_per_frame ? t * B : 0), sizeof(float) * B);
  }
  float* normed = arena.alloc({T, std::max<int64_t>(B, 2 * h)}).data();  // normed: LN scratch
  float* frame = arena.alloc({T, h}).data();                             // frame: (T, h)
  float* tmp = arena.alloc({T, h}).data();                               // tmp: (T, h)
  layer_norm_forward_f32(pose12, T, kObjectPoseDim, P("pose_proj.0.weight"), P("pose_proj.0.bias"), eps, normed,
                         nullptr);
  linear_forward_f32(normed, P("pose_proj.1.weight"), P("pose_proj.1.bias"), T, kObjectPoseDim, h, frame);
  gelu(frame, T * h);
  layer_norm_forward_f32(bps, T, B, P("bps_proj.0.weight"), P("bps_proj.0.bias"), eps, normed, nullptr);
  linear_forward_f32(normed, P("bps_proj.1.weight"), P("bps_proj.1.bias"), T, B, h, tmp);
  gelu(tmp, T * h);
  for (int64_t i = 0; i < T * h; ++i) frame[i] += tmp[i];

  // point_feat (T·N, pf) = GELU(L2(GELU(L1(points)))) + GELU(Linear(affordance)); pooled with
  // weights affordance / (Σ affordance + 1e-6).
  const int64_t TN = T * N;
  float* pf1 = arena.alloc({TN, pf}).data();  // pf1: (T·N, pf)
  float* pf2 = arena.alloc({TN, pf}).data();  // pf2: (T·N, pf)
  float* aff = arena.alloc({TN}).data();      // aff: (T·N) clamped affordance
  for (int64_t i = 0; i < TN; ++i) aff[i] = std::clamp(pts.data()[i * 7 + 6], 0.f, 1.f);
  linear_forward_f32(pts.data(), P("point_mlp.0.weight"), P("point_mlp.0.bias"), TN, 7, pf, pf1);
  gelu(pf1, TN * pf);
  linear_forward_f32(pf1, P("point_mlp.2.weight"), P("point_mlp.2.bias"), TN, pf, pf, pf2);
  gelu(pf2, TN * pf);
  linear_forward_f32(aff, P("affordance_embed.0.weight"), P("affordance_embed.0.bias"), TN, 1, pf, pf1);
  gelu(pf1, TN * pf);
  float* pooled = arena.alloc({T, pf}).data();  // pooled: (T, pf)
  for (int64_t t = 0; t < T; ++t) {
    float total = 0.f;
    for (int64_t n = 0; n < N; ++n) total += aff[t * N + n];
    const float denom = total + 1e-6f;
    float* out = pooled + t * pf;
    for (int64_t e = 0; e < pf; ++e) out[e] = 0.f;
    for (int64_t n = 0; n < N; ++n) {
      const float wgt = aff[t * N + n] / denom;
      const float* a = pf2 + (t * N + n) * pf;
      const float* b = pf1 + (t * N + n) * pf;
      for (int64_t e = 0; e < pf; ++e) out[e] += (a[e] + b[e]) * wgt;
    }
  }
  linear_forward_f32(pooled, P("affordance_context.0.weight"), P("affordance_context.0.bias"), T, pf, h, tmp);
  gelu(tmp, T * h);
  for (int64_t i = 0; i < T * h; ++i) frame[i] += tmp[i];

  // Temporal encoder: post-norm layers x = LN1(x + SA(x)); x = LN2(x + FF(x)).
  float* x = frame;                                   // x: (T, h)
  float* sa = arena.alloc({T, h}).data();             // sa: (T, h)
  float* ff = arena.alloc({T, cfg_.ff_size}).data();  // ff: (T, ff)
  for (int i = 0; i < cfg_.num_layers; ++i) {
    const std::string l = "temporal_encoder.layers." + std::to_string(i) + ".";
    const MhaParams mp = mha_params_from_state_dict([&](const std::string& n) -> const Tensor& { return param(n); },
                                                    l + "self_attn", cfg_.num_heads, /*add_zero_attn=*/false);
    const Tensor xt = Tensor::wrap(x, {1, T, h});
    Tensor y = Tensor::wrap(sa, {1, T, h});
    mha_inference_f32(mp, xt, xt, xt, nullptr, y, arena);
    for (int64_t k = 0; k < T * h; ++k) sa[k] += x[k];
    layer_norm_forward_f32(sa, T, h, P(l + "norm1.weight"), P(l + "norm1.bias"), eps, x, nullptr);
    linear_forward_f32(x, P(l + "linear1.weight"), P(l + "linear1.bias"), T, h, cfg_.ff_size, ff);
    gelu(ff, T * cfg_.ff_size);
    linear_forward_f32(ff, P(l + "linear2.weight"), P(l + "linear2.bias"), T, cfg_.ff_size, h, sa);
    for (int64_t k = 0; k < T * h; ++k) sa[k] += x[k];
    layer_norm_forward_f32(sa, T, h, P(l + "norm2.weight"), P(l + "norm2.bias"), eps, x, nullptr);
  }

  // Queries: q (T·4, h) = GELU(L2(GELU(L1([encoded, query_embed[q]])))).
  float* qin = arena.alloc({T * kQueries, 2 * h}).data();  // qin: (T·4, 2h)
  const float* qe = P("query_embed");
  for (int64_t t = 0; t < T; ++t)
    for (int q = 0; q < kQueries; ++q) {
      float* row = qin + (t * kQueries + q) * 2 * h;
      std::memcpy(row, x + t * h, sizeof(float) * h);
      std::memcpy(row + h, qe + q * h, sizeof(float) * h);
    }
  float* q1 = arena.alloc({T * kQueries, h}).data();  // q1: (T·4, h)
  float* q2 = arena.alloc({T * kQueries, h}).data();  // q2: (T·4, h)
  linear_forward_f32(qin, P("query_mlp.0.weight"), P("query_mlp.0.bias"), T * kQueries, 2 * h, h, q1);
  gelu(q1, T * kQueries * h);
  linear_forward_f32(q1, P("query_mlp.2.weight"), P("query_mlp.2.bias"), T * kQueries, h, h, q2);
  gelu(q2, T * kQueries * h);
  Output out;
  out.points = Tensor({T, 2, 2, 3});
  out.logits = Tensor({T, 2, 2});
  linear_forward_f32(q2, P("point_head.weight"), P("point_head.bias"), T * kQueries, h, 3, out.points.data());
  linear_forward_f32(q2, P("valid_head.weight"), P("valid_head.bias"), T * kQueries, h, 1, out.logits.data());
  return out;
}

}  // namespace stacom::models
