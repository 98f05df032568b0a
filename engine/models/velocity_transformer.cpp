// engine/models/velocity_transformer.cpp — the release's velocity network (see velocity_transformer.h): its
// state_dict tensor list, loading, the conditioning of a window (§1.3), the time embedding and the entry
// points of the fused forward.
//
// Facts from docs/RELEASE_NETWORKS.md §1.1–1.4 and the PyTorch reference tools/reference/release_models.py
// (VelocityTransformer.condition_process / inference). The rest of the network lives beside it:
// velocity_config.cpp (VelocityConfig), velocity_packing.cpp (the packed weights), velocity_fused_forward.cpp
// (the fused forward, VelocityTransformer::run), velocity_tape.cpp (the forward on the autodiff tape).
#include "engine/models/velocity_transformer.h"

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include "engine/models/velocity_packing.h"
#include "engine/models/weights_spec.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/embedding.h"
#include "kernels/ops/layer_norm.h"
#include "kernels/ops/linear.h"

namespace stacom::models {

namespace {

using features::kHalpeDim;
using features::kNumBetas;
using features::kPoseDim;
using features::kTranslDim;

constexpr int kContactCondDim = 16;  // 12 points + 4 validities
constexpr int kObjectPoseDim = 12;   // R row-major (9) + translation (3)

std::string block_key(int i, const std::string& rest) { return "blocks." + std::to_string(i) + "." + rest; }

// Affine LayerNorm then Linear (the release's nn.Sequential(LayerNorm, Linear) projections).
void ln_linear(const float* x, int64_t rows, int64_t in, int64_t out, const Tensor& gamma, const Tensor& beta,
               float eps, const Tensor& w, const Tensor& b, float* normed, float* y) {
  layer_norm_forward_f32(x, rows, in, gamma.data(), beta.data(), eps, normed, nullptr);
  linear_forward_f32(normed, w.data(), b.data(), rows, in, out, y);
}

void require_shape(const Tensor& t, const Shape& s, const char* what) {
  if (t.shape() != s)
    throw std::invalid_argument(std::string("velocity transformer: ") + what + ": expected " + s.str() + ", got " +
                                t.shape().str());
}

}  // namespace

std::vector<wf::TensorSpec> velocity_tensor_specs(const VelocityConfig& cfg) {
  const int64_t d = cfg.d_model, c = cfg.cond_dim;
  std::vector<wf::TensorSpec> s;
  // state_dict order: the root's buffers, then the children in registration order (release_models.py).
  s.push_back({"global_mean", {kFeatureDim}});
  s.push_back({"global_std", {kFeatureDim}});
  s.push_back({"sequence_pos_encoder.pe", {cfg.max_len, d}});
  add_linear(s, "time_mlp.1", cfg.time_fourier_dim, d);
  add_linear(s, "time_mlp.3", d, d);
  add_linear(s, "motion_embed", kFeatureDim + 3, d);
  add_linear(s, "cond_fusion", 3 * c, c);
  add_linear(s, "feature_embed", c, d);
  for (int i = 0; i < cfg.num_layers; ++i) {
    add_linear(s, block_key(i, "sa_block.norm.emb_layers.1"), d, 2 * d);
    add_mha(s, block_key(i, "sa_block.attention"), d);
    for (const char* ca : {"ca_block", "object_ca_block"}) {
      add_linear(s, block_key(i, std::string(ca) + ".norm.emb_layers.1"), d, 2 * d);
      add_linear(s, block_key(i, std::string(ca) + ".xf_norm.emb_layers.1"), d, 2 * d);
      add_mha(s, block_key(i, std::string(ca) + ".attention"), d);
    }
    add_linear(s, block_key(i, "ffn.norm.emb_layers.1"), d, 2 * d);
    add_linear(s, block_key(i, "ffn.linear1"), d, cfg.ff_size);
    add_linear(s, block_key(i, "ffn.linear2"), cfg.ff_size, d);
  }
  add_linear(s, "out.linear", d, kFeatureDim);
  const int64_t object_cond_dim = kObjectPoseDim + cfg.bps_dim + kPersons * 2 * 7;
  add_layer_norm(s, "project.0", kObjectPoseDim);
  add_linear(s, "project.1", kObjectPoseDim, c);
  add_layer_norm(s, "bps_project.0", cfg.bps_dim);
  add_linear(s, "bps_project.1", cfg.bps_dim, c);
  add_layer_norm(s, "contact_project.0", kContactCondDim);
  add_linear(s, "contact_project.1", kContactCondDim, c);
  add_layer_norm(s, "object_feature_proj.0", object_cond_dim);
  add_linear(s, "object_feature_proj.1", object_cond_dim, d);
  add_linear(s, "object_feature_proj.3", d, d);
  add_layer_norm(s, "head.0", d);
  add_linear(s, "head.1", d, kPoseDim);
  add_layer_norm(s, "cam_head.0", d);
  add_linear(s, "cam_head.1", d, kTranslDim);
  add_layer_norm(s, "shape_head.0", d);
  add_linear(s, "shape_head.1", d, kNumBetas);
  add_layer_norm(s, "joints_head.0", d);
  add_linear(s, "joints_head.1", d, kHalpeDim);
  return s;
}

VelocityTransformer::VelocityTransformer(const VelocityConfig& cfg, const TensorSource& source)
    : cfg_(cfg), params_(take_params(velocity_tensor_specs(cfg), source, "velocity transformer")) {
  packed_ = std::make_shared<const Packed>(cfg, *this);
}

VelocityTransformer VelocityTransformer::load(const wf::WeightsFile& file) {
  check_architecture(file, kVelocityArchitecture);
  const VelocityConfig cfg = VelocityConfig::from_json(file.manifest().config, file.path());
  file.validate(velocity_tensor_specs(cfg));
  return VelocityTransformer(cfg, file_tensors(file));
}

VelocityTransformer VelocityTransformer::load(const std::string& path) { return load(wf::WeightsFile::open(path)); }

const Tensor& VelocityTransformer::param(const std::string& name) const {
  return find_param(params_, name, "velocity transformer");
}
const Tensor& VelocityTransformer::global_mean() const { return param("global_mean"); }
const Tensor& VelocityTransformer::global_std() const { return param("global_std"); }

VelocityTransformer::Window VelocityTransformer::condition(const Tensor& obj_pose_in, const Tensor& obj_bps_in,
                                                           const Tensor& contact_points_in,
                                                           const Tensor& contact_valid_in,
                                                           const Tensor& contact_normals_in) const {
  const int64_t T = obj_pose_in.ndim() > 0 ? obj_pose_in.dim(0) : 0;
  if (T <= 0 || T > cfg_.max_len)
    throw std::invalid_argument("velocity transformer: obj_pose: expected (T, 4, 4) with 1 <= T <= " +
                                std::to_string(cfg_.max_len) + ", got " + obj_pose_in.shape().str());
  require_shape(obj_pose_in, {T, 4, 4}, "obj_pose");
  const int64_t B = cfg_.bps_dim, c = cfg_.cond_dim, d = cfg_.d_model;
  const bool bps_per_frame = obj_bps_in.ndim() == 2;
  require_shape(obj_bps_in, bps_per_frame ? Shape{T, B} : Shape{B}, "obj_bps");
  require_shape(contact_points_in, {T, 2, 2, 3}, "contact_points");
  require_shape(contact_valid_in, {T, 2, 2}, "contact_valid");
  if (!contact_normals_in.empty()) require_shape(contact_normals_in, {T, 2, 2, 3}, "contact_normals");
  const Tensor obj_pose = obj_pose_in.contiguous(), bps = obj_bps_in.contiguous();
  const Tensor points = contact_points_in.contiguous(), valid = contact_valid_in.contiguous();
  const Tensor normals = contact_normals_in.empty() ? Tensor() : contact_normals_in.contiguous();

  const int64_t object_cond_dim = kObjectPoseDim + B + 28;
  Tensor pose12({T, kObjectPoseDim});       // pose12: (T, 12)
  Tensor bps_rows({T, B});                  // bps_rows: (T, bps_dim)
  Tensor contact_in({T, kContactCondDim});  // contact_in: (T, 16) = [points (12), valid (4)]
  Tensor object_in({T, object_cond_dim});   // object_in: (T, 1064) = [pose12, bps, points, normals, valid]
  for (int64_t t = 0; t < T; ++t) {
    const float* m = obj_pose.data() + t * 16;
    float* p12 = pose12.data() + t * kObjectPoseDim;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) p12[r * 3 + k] = m[r * 4 + k];
    for (int r = 0; r < 3; ++r) p12[9 + r] = m[r * 4 + 3];
    const float* b = bps.data() + (bps_per_frame ? t * B : 0);
    std::memcpy(bps_rows.data() + t * B, b, sizeof(float) * B);
    float* ci = contact_in.data() + t * kContactCondDim;
    std::memcpy(ci, points.data() + t * 12, sizeof(float) * 12);
    std::memcpy(ci + 12, valid.data() + t * 4, sizeof(float) * 4);
    float* oi = object_in.data() + t * object_cond_dim;
    std::memcpy(oi, p12, sizeof(float) * kObjectPoseDim);
    std::memcpy(oi + kObjectPoseDim, b, sizeof(float) * B);
    std::memcpy(oi + kObjectPoseDim + B, points.data() + t * 12, sizeof(float) * 12);
    if (normals.empty())
      std::memset(oi + kObjectPoseDim + B + 12, 0, sizeof(float) * 12);
    else
      std::memcpy(oi + kObjectPoseDim + B + 12, normals.data() + t * 12, sizeof(float) * 12);
    std::memcpy(oi + kObjectPoseDim + B + 24, valid.data() + t * 4, sizeof(float) * 4);
  }
  Tensor fused({T, 3 * c});  // fused: (T, 3c) = [traj, bps_c, con]
  {
    Tensor normed({T, object_cond_dim});  // normed: scratch for the LayerNorm outputs (widest input)
    Tensor part({T, c});                  // part: (T, c)
    const struct {
      const Tensor* x;
      int64_t in;
      const char* name;
    } parts[3] = {{&pose12, kObjectPoseDim, "project"},
                  {&bps_rows, B, "bps_project"},
                  {&contact_in, kContactCondDim, "contact_project"}};
    for (int k = 0; k < 3; ++k) {
      const std::string n = parts[k].name;
      ln_linear(parts[k].x->data(), T, parts[k].in, c, p(n + ".0.weight"), p(n + ".0.bias"), cfg_.layer_norm_eps,
                p(n + ".1.weight"), p(n + ".1.bias"), normed.data(), part.data());
      for (int64_t t = 0; t < T; ++t)
        std::memcpy(fused.data() + t * 3 * c + k * c, part.data() + t * c, sizeof(float) * c);
    }
  }
  Window w;
  w.frames = T;
  w.obj_pose = obj_pose.clone();
  w.cond = Tensor({T, c});
  linear_forward_f32(fused.data(), p("cond_fusion.weight").data(), p("cond_fusion.bias").data(), T, 3 * c, c,
                     w.cond.data());
  w.feature_emb = Tensor({T, d});
  linear_forward_f32(w.cond.data(), p("feature_embed.weight").data(), p("feature_embed.bias").data(), T, c, d,
                     w.feature_emb.data());
  // object_feature_proj: LN → Linear → GELU → Linear.
  Tensor normed({T, object_cond_dim});  // normed: (T, 1064)
  Tensor hidden({T, d});                // hidden: (T, d)
  ln_linear(object_in.data(), T, object_cond_dim, d, p("object_feature_proj.0.weight"), p("object_feature_proj.0.bias"),
            cfg_.layer_norm_eps, p("object_feature_proj.1.weight"), p("object_feature_proj.1.bias"), normed.data(),
            hidden.data());
  activation_forward_f32(Activation::GeluErf, hidden.data(), T * d, hidden.data());
  w.obj_tokens = Tensor({T, d});
  linear_forward_f32(hidden.data(), p("object_feature_proj.3.weight").data(), p("object_feature_proj.3.bias").data(), T,
                     d, d, w.obj_tokens.data());
  return w;
}

Tensor VelocityTransformer::time_embedding(float t) const {
  const int64_t d = cfg_.d_model, fd = cfg_.time_fourier_dim;
  Tensor fourier({fd});  // fourier: (fd) = [sin(t f), cos(t f)]
  timestep_embedding_forward_f32(&t, 1, fd, fourier.data());
  Tensor hidden({d});  // hidden: (d)
  linear_forward_f32(fourier.data(), p("time_mlp.1.weight").data(), p("time_mlp.1.bias").data(), 1, fd, d,
                     hidden.data());
  activation_forward_f32(Activation::GeluErf, hidden.data(), d, hidden.data());
  Tensor out({d});  // out: (d)
  linear_forward_f32(hidden.data(), p("time_mlp.3.weight").data(), p("time_mlp.3.bias").data(), 1, d, d, out.data());
  return out;
}

void VelocityTransformer::velocity(const Window& w, const Tensor& x, float t, Tensor& out, Arena& scratch) const {
  scratch.reset();
  run(w, x, t, out, scratch, nullptr);
}

Tensor VelocityTransformer::velocity(const Window& w, const Tensor& x, float t) const {
  Arena arena;
  Tensor out;
  run(w, x, t, out, arena, nullptr);
  return out;
}

Tensor VelocityTransformer::velocity_traced(const Window& w, const Tensor& x, float t, Trace* trace) const {
  Arena arena;
  Tensor out;
  run(w, x, t, out, arena, trace);
  return out;
}

}  // namespace stacom::models
