// engine/models/velocity_transformer.cpp — the release's velocity network, fused inference path.
//
// Facts from RELEASE_ARCHITECTURE.md §1.1–1.4 and the PyTorch reference
// tools/reference/release_models.py (VelocityTransformer.condition_process / inference). Internally the
// motion tokens are kept person-major, h: (S, P, T, d), so that each (sample, person) sequence is one
// contiguous attention batch item; the output is written back in the release's (S, T, P, F) order.
//
// Work shared per call (DESIGN.md §10): the time embedding and every block's six AdaLN modulations
// (six GEMMs of width 2d per block on the T per-frame embeddings, used by both persons and all
// samples); the object tokens' OCA keys/values per block (one (T, 2d) projection, read by every sample
// and person through a zero batch stride); CA keys/values are projected once per row, from the other
// person's tokens written into the row of the person whose queries read them.
// Speed (measured with the stage profile below): weights packed once at construction, bias/GELU/
// residual fused into the GEMMs, a fused attention core, and the forward as a queue of units that free
// threads take in turn (VelocityTransformer::run).
#include "engine/models/velocity_transformer.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "engine/models/weights_spec.h"
#include "kernels/gemm.h"
#include "kernels/gemm/gemm_prepacked.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/attention.h"
#include "kernels/ops/embedding.h"
#include "kernels/ops/layer_norm.h"
#include "kernels/ops/linear.h"

namespace stacom::models {

namespace {

// Where the time of one run() goes: compile with -DSTACOM_PROFILE_VELOCITY and every call prints
// the wall time of each named stage (summed over the blocks) to stderr. Off by default: then
// mark() is an empty inline function and the profile costs nothing.
#ifdef STACOM_PROFILE_VELOCITY
class StageProfile {
 public:
  StageProfile() : last_wall_(wall_now()), last_cpu_(cpu_now()) {}
  StageProfile(const StageProfile&) = delete;
  StageProfile& operator=(const StageProfile&) = delete;
  // Charges the time since the previous mark to `stage` (a string literal).
  void mark(const char* stage) {
    const double wall = wall_now(), cpu = cpu_now();
    int i = 0;
    while (i < count_ && names_[i] != stage) ++i;
    if (i == kMaxStages) return;
    if (i == count_) names_[count_++] = stage;
    wall_[i] += wall - last_wall_;
    cpu_[i] += cpu - last_cpu_;
    last_wall_ = wall;
    last_cpu_ = cpu;
  }
  // Wall time, and the CPU time of the calling thread (less disturbed by other processes on a
  // shared machine; equal to the work done when the stage runs on one thread).
  ~StageProfile() {
    double wall = 0, cpu = 0;
    for (int i = 0; i < count_; ++i) wall += wall_[i], cpu += cpu_[i];
    std::fprintf(stderr, "velocity run: wall %.2f ms, calling thread's cpu %.2f ms\n", wall * 1e3, cpu * 1e3);
    for (int i = 0; i < count_; ++i)
      std::fprintf(stderr, "  %-12s wall %8.2f ms  cpu %8.2f ms %5.1f %%\n", names_[i], wall_[i] * 1e3, cpu_[i] * 1e3,
                   100 * cpu_[i] / cpu);
  }

 private:
  static constexpr int kMaxStages = 32;
  static double wall_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
  static double cpu_now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  }
  double last_wall_, last_cpu_;
  const char* names_[kMaxStages] = {};
  double wall_[kMaxStages] = {}, cpu_[kMaxStages] = {};
  int count_ = 0;
};
#else
struct StageProfile {
  void mark(const char*) {}
};
#endif

constexpr int kAdaLnPerBlock = 6;  // sa.norm, ca.norm, ca.xf_norm, oca.norm, oca.xf_norm, ffn.norm
const char* const kAdaLnNames[kAdaLnPerBlock] = {"sa_block.norm",          "ca_block.norm",
                                                 "ca_block.xf_norm",       "object_ca_block.norm",
                                                 "object_ca_block.xf_norm", "ffn.norm"};
using features::kHalpeDim;
using features::kNumBetas;
using features::kPoseDim;
using features::kTranslBegin;
using features::kTranslDim;
constexpr int kContactCondDim = 16;  // 12 points + 4 validities
constexpr int kObjectPoseDim = 12;   // R row-major (9) + translation (3)

std::string block_key(int i, const std::string& rest) { return "blocks." + std::to_string(i) + "." + rest; }

// y (rows, d) = LN(x)·(1 + scale[t]) + shift[t], the release's AdaLN (non-affine LN). Row r of x
// belongs to frame r % T (x starts at a sequence boundary). mod: (T, 2d) [1 + scale | shift] with row
// stride mod_stride (Packed folds the 1 into the modulation bias). One sweep per row, on the calling
// thread (run() is already inside its parallel region: no nested one opens).
void adaln_rows(const float* x, int64_t rows, int64_t T, int64_t d, float eps, const float* mod, int64_t mod_stride,
                float* y) {
  layer_norm_modulated_forward_f32(x, rows, d, eps, mod, mod + d, mod_stride, T, y);
}

// Progress counters that the threads of one forward publish and wait on: point-to-point waits instead
// of barriers, so a thread waits only for the work its own needs, and only until it is done. A waiting
// thread sleeps in the kernel (C++20 atomic wait: a short spin, then a futex), so that on a shared
// machine its core goes to a thread that has work, possibly the one it waits for, instead of spinning
// its time slice away.
class Progress {
 public:
  explicit Progress(int counters) : counts_(size_t(counters)) {}
  void publish(int counter, int value) {
    counts_[size_t(counter)].store(value, std::memory_order_release);
    counts_[size_t(counter)].notify_all();
  }
  // Returns once `value` or more has been published on `counter` (acquire: the writes before are visible).
  void wait_for(int counter, int value) {
    std::atomic<int>& c = counts_[size_t(counter)];
    for (int v = c.load(std::memory_order_acquire); v < value; v = c.load(std::memory_order_acquire))
      c.wait(v, std::memory_order_acquire);
  }

 private:
  std::vector<std::atomic<int>> counts_;  // value-initialised to 0
};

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

// The fused path's weights in the GEMM micro-kernel's panel layout (kernels/gemm/gemm_prepacked.h),
// packed once here instead of on every GEMM call (the packing copy of the weights was about a fifth
// of a forward's time).
struct VelocityTransformer::Packed {
  PrepackedB motion_embed;  // (238 → d)
  struct Block {
    // The block's six AdaLN emb_layers.1 (order kAdaLnNames), weight (2d, d) each, and their biases
    // (2d) with 1 added to the scale half, so that the GEMM writes [1 + scale | shift] (the factor the
    // AdaLN multiplies by; the +1 then costs nothing). Six GEMMs rather than one stacked (6·2d)-wide
    // one, so that each AdaLN's modulations land contiguous, (T, 2d), and the AdaLN reads one frame's
    // row per token row in order (with one table of all blocks' modulations, (T, L·6·2d), the rows
    // were 196 KB apart: the forward took 138.8 ms against 135.0; a per-block stacked table, rows
    // 24 KB apart, later timed the same as six products once the AdaLN prefetched its rows).
    PrepackedB adaln[kAdaLnPerBlock];
    Tensor adaln_bias[kAdaLnPerBlock];
    PrepackedB sa_qkv;           // in_proj (d → 3d)
    PrepackedB ca_q, ca_kv;      // in_proj rows [0, d) and [d, 3d)
    PrepackedB oca_q, oca_kv;
    PrepackedB sa_out, ca_out, oca_out;  // out_proj (d → d)
    PrepackedB ffn1, ffn2;       // d → ff → d
    // Biases (views of the state_dict tensors): in_proj (3d), out_proj (d), ffn (ff), (d).
    Tensor sa_in_bias, ca_in_bias, oca_in_bias, sa_out_bias, ca_out_bias, oca_out_bias, ffn1_bias, ffn2_bias;
  };
  std::vector<Block> blocks;
  // The four heads (head, shape_head, cam_head, joints_head), each LN(affine) → Linear, as one Linear
  // on the non-affine LN x̂ of the final tokens: W_i·(x̂ ⊙ γ_i + β_i) + b_i = (W_i diag γ_i)·x̂ + (W_i·β_i + b_i),
  // folded in double; rows in the output's feature order (144 + 10 + 3 + 78 = 235).
  PrepackedB heads;
  Tensor heads_bias;  // (235)

  Packed(const VelocityConfig& cfg, const VelocityTransformer& net);
};

VelocityTransformer::Packed::Packed(const VelocityConfig& cfg, const VelocityTransformer& net) {
  const int64_t d = cfg.d_model, L = cfg.num_layers, ff = cfg.ff_size;
  const auto P = [&](const std::string& name) -> const Tensor& { return net.param(name); };
  // Each weight with the faster GEMM for its shape (one-level Strassen for the 512-and-wider ones:
  // kernels/gemm/gemm_strassen.cpp), or Classic everywhere with STACOM_STRASSEN=0.
  const auto pack = [](const float* w, int64_t out, int64_t in) {
    return PrepackedB::linear_weight(w, out, in, PrepackedB::fastest_algorithm(in, out));
  };
  const auto linear = [&](const std::string& prefix) {
    const Tensor& w = P(prefix + ".weight");
    return pack(w.data(), w.dim(0), w.dim(1));
  };
  motion_embed = linear("motion_embed");
  for (int64_t i = 0; i < L; ++i) {
    const std::string bk = "blocks." + std::to_string(i) + ".";
    Block b;
    for (int j = 0; j < kAdaLnPerBlock; ++j) {
      const std::string prefix = bk + kAdaLnNames[j] + ".emb_layers.1";
      b.adaln[j] = linear(prefix);
      b.adaln_bias[j] = P(prefix + ".bias").clone();
      for (int64_t e = 0; e < d; ++e) b.adaln_bias[j].data()[e] += 1.f;
    }
    b.sa_in_bias = P(bk + "sa_block.attention.in_proj_bias");
    b.ca_in_bias = P(bk + "ca_block.attention.in_proj_bias");
    b.oca_in_bias = P(bk + "object_ca_block.attention.in_proj_bias");
    b.sa_out_bias = P(bk + "sa_block.attention.out_proj.bias");
    b.ca_out_bias = P(bk + "ca_block.attention.out_proj.bias");
    b.oca_out_bias = P(bk + "object_ca_block.attention.out_proj.bias");
    b.ffn1_bias = P(bk + "ffn.linear1.bias");
    b.ffn2_bias = P(bk + "ffn.linear2.bias");
    b.sa_qkv = pack(P(bk + "sa_block.attention.in_proj_weight").data(), 3 * d, d);
    const float* ca = P(bk + "ca_block.attention.in_proj_weight").data();
    b.ca_q = pack(ca, d, d);
    b.ca_kv = pack(ca + d * d, 2 * d, d);
    const float* oca = P(bk + "object_ca_block.attention.in_proj_weight").data();
    b.oca_q = pack(oca, d, d);
    b.oca_kv = pack(oca + d * d, 2 * d, d);
    b.sa_out = linear(bk + "sa_block.attention.out_proj");
    b.ca_out = linear(bk + "ca_block.attention.out_proj");
    b.oca_out = linear(bk + "object_ca_block.attention.out_proj");
    b.ffn1 = linear(bk + "ffn.linear1");
    b.ffn2 = linear(bk + "ffn.linear2");
    if (b.ffn1.n() != ff || b.ffn2.k() != ff) throw std::logic_error("velocity transformer: ffn sizes");
    blocks.push_back(std::move(b));
  }
  {
    const char* const names[4] = {"head", "shape_head", "cam_head", "joints_head"};
    Tensor folded({kFeatureDim, d});  // folded: (235, d)
    heads_bias = Tensor({kFeatureDim});
    int64_t row = 0;
    for (const char* n : names) {
      const std::string name = n;
      const Tensor& gamma = P(name + ".0.weight");  // (d)
      const Tensor& beta = P(name + ".0.bias");     // (d)
      const Tensor& w = P(name + ".1.weight");      // (width, d)
      const Tensor& b = P(name + ".1.bias");        // (width)
      for (int64_t o = 0; o < w.dim(0); ++o, ++row) {
        double acc = b.data()[o];
        for (int64_t e = 0; e < d; ++e) {
          const double we = w.data()[o * d + e];
          folded.data()[row * d + e] = float(we * double(gamma.data()[e]));
          acc += we * double(beta.data()[e]);
        }
        heads_bias.data()[row] = float(acc);
      }
    }
    if (row != kFeatureDim) throw std::logic_error("velocity transformer: head widths do not sum to 235");
    heads = pack(folded.data(), kFeatureDim, d);
  }
}

VelocityConfig VelocityConfig::full() { return VelocityConfig{}; }

VelocityConfig VelocityConfig::reduced() {
  VelocityConfig c;
  c.d_model = 64;
  c.num_heads = 4;
  c.num_layers = 2;
  c.ff_size = 128;
  c.cond_dim = 32;
  c.time_fourier_dim = 32;
  return c;
}

VelocityConfig VelocityConfig::from_json(const nlohmann::json& config, const std::string& file) {
  if (!config.is_object()) throw wf::FormatError(file, "config", "expected an object");
  VelocityConfig c;
  c.d_model = config_int(config, "d_model", c.d_model, file);
  c.num_heads = config_int(config, "num_heads", c.num_heads, file);
  c.num_layers = config_int(config, "num_layers", c.num_layers, file);
  c.ff_size = config_int(config, "ff_size", c.ff_size, file);
  c.cond_dim = config_int(config, "cond_dim", c.cond_dim, file);
  c.time_fourier_dim = config_int(config, "time_fourier_dim", c.time_fourier_dim, file);
  c.bps_dim = config_int(config, "bps_dim", c.bps_dim, file);
  c.max_len = config_int(config, "max_len", c.max_len, file);
  c.layer_norm_eps = config_positive_float(config, "layer_norm_eps", c.layer_norm_eps, file);
  c.adaln_eps = config_positive_float(config, "adaln_eps", c.adaln_eps, file);
  if (c.d_model % c.num_heads != 0)
    throw wf::FormatError(file, "config.num_heads", "d_model " + std::to_string(c.d_model) + " is not divisible by " +
                                                        std::to_string(c.num_heads) + " heads");
  if (c.d_model % 2 != 0) throw wf::FormatError(file, "config.d_model", "must be even (positional encoding)");
  if (c.time_fourier_dim % 2 != 0 || c.time_fourier_dim < 4)
    throw wf::FormatError(file, "config.time_fourier_dim", "must be even and >= 4");
  if (config.contains("feature_dim") && config.at("feature_dim") != kFeatureDim)
    throw wf::FormatError(file, "config.feature_dim", "expected 235, got " + config.at("feature_dim").dump());
  // config.sampler (convert_checkpoint.py SAMPLER_CONFIG): the sampling defaults that come with the weights.
  if (config.contains("sampler")) {
    const nlohmann::json& s = config.at("sampler");
    if (!s.is_object()) throw wf::FormatError(file, "config.sampler", "expected an object");
    if (s.contains("steps")) {
      const auto& v = s.at("steps");
      if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > 100000)
        throw wf::FormatError(file, "config.sampler.steps", "expected a positive integer, got " + v.dump());
      c.sampler.steps = v.get<int>();
    }
    auto weight = [&](const char* key, float& value, bool zero_allowed) {
      if (!s.contains(key)) return;
      const auto& v = s.at(key);
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 ||
          (!zero_allowed && v.get<double>() == 0))
        throw wf::FormatError(file, std::string("config.sampler.") + key,
                              std::string(zero_allowed ? "expected a number >= 0" : "expected a positive number") +
                                  ", got " + v.dump());
      value = v.get<float>();
    };
    weight("integration_strength", c.sampler.integration_strength, false);
    weight("contact_guidance", c.sampler.contact_guidance, true);
    weight("smooth_guidance", c.sampler.smooth_guidance, true);
    weight("prior_guidance", c.sampler.prior_guidance, true);
    if (s.contains("guidance_wrt")) {
      const auto& v = s.at("guidance_wrt");
      if (v != "x_k" && v != "x1_hat")
        throw wf::FormatError(file, "config.sampler.guidance_wrt", "expected \"x_k\" or \"x1_hat\", got " + v.dump());
      c.sampler.guidance_on_predicted_clean = v == "x1_hat";
    }
  }
  return c;
}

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
  Tensor pose12({T, kObjectPoseDim});          // pose12: (T, 12)
  Tensor bps_rows({T, B});                     // bps_rows: (T, bps_dim)
  Tensor contact_in({T, kContactCondDim});     // contact_in: (T, 16) = [points (12), valid (4)]
  Tensor object_in({T, object_cond_dim});      // object_in: (T, 1064) = [pose12, bps, points, normals, valid]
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
    } parts[3] = {{&pose12, kObjectPoseDim, "project"}, {&bps_rows, B, "bps_project"},
                  {&contact_in, kContactCondDim, "contact_project"}};
    for (int k = 0; k < 3; ++k) {
      const std::string n = parts[k].name;
      ln_linear(parts[k].x->data(), T, parts[k].in, c, p(n + ".0.weight"), p(n + ".0.bias"), cfg_.layer_norm_eps,
                p(n + ".1.weight"), p(n + ".1.bias"), normed.data(), part.data());
      for (int64_t t = 0; t < T; ++t) std::memcpy(fused.data() + t * 3 * c + k * c, part.data() + t * c, sizeof(float) * c);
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
  ln_linear(object_in.data(), T, object_cond_dim, d, p("object_feature_proj.0.weight"),
            p("object_feature_proj.0.bias"), cfg_.layer_norm_eps, p("object_feature_proj.1.weight"),
            p("object_feature_proj.1.bias"), normed.data(), hidden.data());
  activation_forward_f32(Activation::GeluErf, hidden.data(), T * d, hidden.data());
  w.obj_tokens = Tensor({T, d});
  linear_forward_f32(hidden.data(), p("object_feature_proj.3.weight").data(), p("object_feature_proj.3.bias").data(),
                     T, d, d, w.obj_tokens.data());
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

// The fused forward, as a queue of units (a block's modulations, one sequence's embedding, one block
// of one (sample, person) sequence, one sequence's heads) that the threads take in queue order, each
// unit run start to finish by one thread alone (its GEMMs, LayerNorms and attention heads serial, no
// nested parallel regions). A thread waits (point to point, sleeping) only when the unit it took needs
// a unit still running elsewhere: for the other person's previous block, whose output the
// cross-attention reads. Whichever thread is free takes the next unit, so a thread that the machine
// deschedules holds up at most the unit it is in: the previous split of each GEMM and attention call
// over the threads waited at about two hundred barriers a forward, each one a scheduler time slice
// on a shared machine.
// Bits: every unit computes the same rows in the same order whichever thread runs it (a GEMM sums each
// element over k in the same order for any tile), so the output does not depend on the thread count.
void VelocityTransformer::run(const Window& w, const Tensor& x_in, float t, Tensor& out, Arena& arena,
                              Trace* trace) const {
  const int64_t T = w.frames, d = cfg_.d_model, H = cfg_.num_heads, L = cfg_.num_layers, F = kFeatureDim;
  const int64_t ff = cfg_.ff_size;
  if (x_in.ndim() != 4 || x_in.dim(1) != T || x_in.dim(2) != kPersons || x_in.dim(3) != F || x_in.dim(0) < 1)
    throw std::invalid_argument("velocity transformer: x: expected (S, " + std::to_string(T) + ", 2, 235), got " +
                                x_in.shape().str());
  const int64_t S = x_in.dim(0), SP = S * kPersons, R = SP * T;  // R token rows, person-major (s, p, t)
  const Tensor x = x_in.contiguous();
  const Shape out_shape{S, T, kPersons, F};
  if (out.empty() || out.shape() != out_shape || !out.is_contiguous()) out = Tensor(out_shape);
  const Packed& pk = *packed_;
  StageProfile prof;

  // emb: (T, d) = time_mlp(t) + feature_embed(cond); silu_emb = SiLU(emb).
  const Tensor temb = time_embedding(t);
  float* silu_emb = arena.alloc({T, d}).data();
  for (int64_t f = 0; f < T; ++f)
    for (int64_t e = 0; e < d; ++e) silu_emb[f * d + e] = w.feature_emb.data()[f * d + e] + temb.data()[e];
  activation_forward_f32(Activation::Silu, silu_emb, T * d, silu_emb);

  // Buffers (all from the arena, reused by every call once it has grown).
  const int64_t mod_width = 2 * d;                          // row stride of one AdaLN's modulations
  float* mods = arena.alloc({L * kAdaLnPerBlock, T, 2 * d}).data();  // mods: (L·6, T, 2d) every AdaLN's [1 + scale | shift]
  const auto modulation = [&](int64_t i, int j) { return mods + (i * kAdaLnPerBlock + j) * T * mod_width; };  // (T, 2d)
  float* obj_kv = arena.alloc({L, T, 2 * d}).data();       // obj_kv: (L, T, 2d) each block's object K | V
  float* obj_a = arena.alloc({L, T, d}).data();            // obj_a: (L, T, d) OCA xf_norm(obj_tokens)
  float* motion_in = arena.alloc({R, F + 3}).data();       // motion_in: (R, 238) = [x_p, rel_p]
  float* h = arena.alloc({R, d}).data();                   // h: (R, d) block input tokens
  float* h1 = arena.alloc({R, d}).data();                  // h1: (R, d) residual stream inside a block
  float* a = arena.alloc({R, d}).data();                   // a: (R, d) AdaLN output (queries)
  float* kv_in = arena.alloc({R, d}).data();               // kv_in: (R, d) CA key/value input (other person)
  float* qkv = arena.alloc({R, 3 * d}).data();             // qkv: (R, 3d) projections
  float* ctx = arena.alloc({R, d}).data();                 // ctx: (R, d) attention context
  float* ffh = arena.alloc({R, ff}).data();                // ffh: (R, ff)
  MhaShape shape;
  shape.batch = SP;
  shape.q_len = T;
  shape.kv_len = T;
  shape.embed_dim = d;
  shape.num_heads = H;
  shape.add_zero_attn = true;
  const int threads = int(std::min<int64_t>(omp_get_max_threads(), SP));
  const int64_t attn_floats = attention_core_scratch_floats(shape);
  float* attn_scratch = static_cast<float*>(arena.alloc_bytes(size_t(threads * attn_floats) * sizeof(float)));
  if (trace) {
    trace->rel = Tensor({S, T, kPersons, 3});
    trace->tokens = Tensor({S, T, kPersons, d});
    trace->blocks.assign(size_t(L), Tensor());
    for (Tensor& b : trace->blocks) b = Tensor({S, T, kPersons, d});
  }
  const float eps = cfg_.adaln_eps;
  const float* mean = global_mean().data();
  const float* std_ = global_std().data();
  const float* pe = p("sequence_pos_encoder.pe").data();
  // The forward as a queue of units taken in order by whichever thread is free (see the comment
  // above run()): [0, L) block i's modulations and object K/V; [L, L + SP) sequence sp's token
  // embedding; then block i of the sequences for i = 0..L−1 (one unit per sequence, or per sample:
  // seqs_per_unit below); then sequence sp's heads.
  // Every unit depends only on units before it in the queue, so a thread waiting for one always waits
  // for a unit that some thread is running (no deadlock).
  //   mods_done[i] = 1: block i's modulations and object K/V are written.
  //   stage[sp] = 1: sequence sp's embedding (block 0's input) is written; i + 2: block i's output is.
  // Block i reads its input from buffer i % 2 (h, h1) and writes its output to the other one, which
  // held block i − 1's input: the partner sequence's block i − 1 read it (its CA keys), which
  // stage[partner] ≥ i + 1, needed anyway for the partner's block i input, guarantees.
  Progress mods_done{int(L)}, stage{int(SP)};
  // A block unit covers one sequence when threads can share a block's work, both persons of a sample
  // on one thread: there each weight and each AdaLN's modulations are read for the two persons back to
  // back (two T-row GEMMs in a row) while they are in cache, instead of once per person a whole block of
  // other reads apart (one thread, side by side, velocity_forward median of 8 runs' medians: 137.5 ms
  // against 141.6). The rows and their order of operations are the same, so are the bits (tests).
  const int64_t seqs_per_unit = threads == 1 ? kPersons : 1, block_units = SP / seqs_per_unit;
  const int64_t units = L + SP + L * block_units + SP;
  std::atomic<int64_t> next_unit{0};
  prof.mark("setup");

#pragma omp parallel num_threads(threads)
  {
    const int g = omp_get_thread_num();
    float* const scratch = attn_scratch + int64_t(g) * attn_floats;
    const auto mark = [&](const char* stage_name) {
      if (g == 0) prof.mark(stage_name);
    };
    // Copies sequence sp's rows of src (R, d), person-major, into dst (S, T, P, d).
    const auto to_release_layout = [&](int64_t sp, const float* src, Tensor& dst) {
      for (int64_t f = 0; f < T; ++f)
        std::memcpy(&dst.at(sp / kPersons, f, sp % kPersons, 0), src + (sp * T + f) * d, sizeof(float) * d);
    };

    // Block i's six modulations (six GEMMs on the T frame embeddings, shared by all sequences) and the
    // object tokens' OCA keys/values.
    const auto modulation_unit = [&](int64_t i) {
      const Packed::Block& pb = pk.blocks[size_t(i)];
      for (int j = 0; j < kAdaLnPerBlock; ++j)
        gemm_f32_prepacked(T, d, silu_emb, d, pb.adaln[j], 0.f, modulation(i, j), mod_width, pb.adaln_bias[j].data());
      float* oa = obj_a + i * T * d;
      adaln_rows(w.obj_tokens.data(), T, T, d, eps, modulation(i, 4), mod_width, oa);
      gemm_f32_prepacked(T, d, oa, d, pb.oca_kv, 0.f, obj_kv + i * T * 2 * d, 2 * d, pb.oca_in_bias.data() + d);
      mark("modulations");
      mods_done.publish(int(i), 1);
    };

    // Sequence sp's token embedding: rel = R_rootᵀ (obj translation − transl), de-normalised.
    const auto embedding_unit = [&](int64_t sp) {
      const int64_t s = sp / kPersons, pp = sp % kPersons;
      for (int64_t f = 0; f < T; ++f) {
        const float* xp = x.data() + ((s * T + f) * kPersons + pp) * F;  // xp: (235)
        float* row = motion_in + (sp * T + f) * (F + 3);
        std::memcpy(row, xp, sizeof(float) * F);
        float d6[6];
        for (int k = 0; k < 6; ++k) d6[k] = xp[k] * std_[k] + mean[k];
        // rotation_6d_to_matrix: rows b1, b2, b3 (F.normalize with eps 1e-12).
        float b1[3], b2[3], b3[3];
        float n1 = std::sqrt(d6[0] * d6[0] + d6[1] * d6[1] + d6[2] * d6[2]);
        n1 = std::max(n1, 1e-12f);
        for (int k = 0; k < 3; ++k) b1[k] = d6[k] / n1;
        const float dot = b1[0] * d6[3] + b1[1] * d6[4] + b1[2] * d6[5];
        float u[3];
        for (int k = 0; k < 3; ++k) u[k] = d6[3 + k] - dot * b1[k];
        float n2 = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        n2 = std::max(n2, 1e-12f);
        for (int k = 0; k < 3; ++k) b2[k] = u[k] / n2;
        b3[0] = b1[1] * b2[2] - b1[2] * b2[1];
        b3[1] = b1[2] * b2[0] - b1[0] * b2[2];
        b3[2] = b1[0] * b2[1] - b1[1] * b2[0];
        const float* m = w.obj_pose.data() + f * 16;
        float off[3];
        for (int k = 0; k < 3; ++k)
          off[k] = m[k * 4 + 3] - (xp[kTranslBegin + k] * std_[kTranslBegin + k] + mean[kTranslBegin + k]);
        // Rᵀ·off with R's rows b1, b2, b3: component k = Σ_r R[r][k]·off[r].
        for (int k = 0; k < 3; ++k) row[F + k] = b1[k] * off[0] + b2[k] * off[1] + b3[k] * off[2];
        if (trace)
          for (int k = 0; k < 3; ++k) trace->rel.at(s, f, pp, k) = row[F + k];
      }
      float* hs = h + sp * T * d;  // hs: (T, d)
      gemm_f32_prepacked(T, F + 3, motion_in + sp * T * (F + 3), F + 3, pk.motion_embed, 0.f, hs, d,
                         p("motion_embed.bias").data());
      for (int64_t f = 0; f < T; ++f)
        for (int64_t e = 0; e < d; ++e) hs[f * d + e] += pe[f * d + e];
      if (trace) to_release_layout(sp, h, trace->tokens);
      mark("embed");
      stage.publish(int(sp), 1);
    };

    // Block i of the n sequences sp0 .. sp0 + n − 1 (n·T token rows, contiguous in every row buffer; n
    // is 1, or 2 for both persons of one sample, see seqs_per_unit).
    const auto block_unit = [&](int64_t i, int64_t sp0, int64_t n) {
      const int64_t r0 = sp0 * T, M = n * T;
      mods_done.wait_for(int(i), 1);
      for (int64_t sp = sp0; sp < sp0 + n; ++sp) {
        stage.wait_for(int(sp), int(i) + 1);
        stage.wait_for(int(sp ^ 1), int(i) + 1);
      }
      const Packed::Block& pb = pk.blocks[size_t(i)];
      const auto mod = [&](int j) { return modulation(i, j); };
      float* const h_in = i % 2 == 0 ? h : h1;   // (R, d) block input
      float* const h_out = i % 2 == 0 ? h1 : h;  // (R, d) residual stream, then block output
      float *hm = h_in + r0 * d, *om = h_out + r0 * d, *am = a + r0 * d, *kvm = kv_in + r0 * d;  // (M, d)
      float *qkvm = qkv + r0 * 3 * d, *ctxm = ctx + r0 * d, *ffm = ffh + r0 * ff;
      const SeqView ctx_view{ctx, T * d, d};
      // The projections' views: q | k | v side by side in qkv (SA; CA writes its q and k|v there too).
      const SeqView q_view{qkv, T * 3 * d, 3 * d}, k_view{qkv + d, T * 3 * d, 3 * d}, v_view{qkv + 2 * d, T * 3 * d, 3 * d};
      // A linear layer on the unit's rows: one GEMM per sequence, T rows each (on this CPU two 128-row
      // products run faster than one of 256 rows; the second finds the weight in cache).
      const auto linear = [&](const float* A, int64_t lda, const PrepackedB& W, float beta, float* C, int64_t ldc,
                              const float* bias, GemmActivation act = GemmActivation::None) {
        for (int64_t q = 0; q < n; ++q)
          gemm_f32_prepacked(T, lda, A + q * T * lda, lda, W, beta, C + q * T * ldc, ldc, bias, act);
      };
      // --- SA: om = h + SA(AdaLN(h)).
      adaln_rows(hm, M, T, d, eps, mod(0), mod_width, am);
      mark("adaln");
      linear(am, d, pb.sa_qkv, 0.f, qkvm, 3 * d, pb.sa_in_bias.data());
      mark("sa_qkv");
      attention_core_serial_f32(shape, q_view, k_view, v_view, nullptr, nullptr, ctx_view, sp0, sp0 + n, scratch);
      mark("attention");
      std::memcpy(om, hm, sizeof(float) * size_t(M * d));
      linear(ctxm, d, pb.sa_out, 1.f, om, d, pb.sa_out_bias.data());
      mark("out_proj");
      // --- CA: om += CA(AdaLN(om), AdaLN_xf(block input of the other person of the same sample)).
      adaln_rows(om, M, T, d, eps, mod(1), mod_width, am);
      for (int64_t sp = sp0; sp < sp0 + n; ++sp)  // each sequence's keys/values: the other person's tokens
        adaln_rows(h_in + (sp ^ 1) * T * d, T, T, d, eps, mod(2), mod_width, kv_in + sp * T * d);
      mark("adaln");
      linear(am, d, pb.ca_q, 0.f, qkvm, 3 * d, pb.ca_in_bias.data());             // q: qkv[:, 0:d]
      linear(kvm, d, pb.ca_kv, 0.f, qkvm + d, 3 * d, pb.ca_in_bias.data() + d);  // k|v
      mark("ca_proj");
      attention_core_serial_f32(shape, q_view, k_view, v_view, nullptr, nullptr, ctx_view, sp0, sp0 + n, scratch);
      mark("attention");
      linear(ctxm, d, pb.ca_out, 1.f, om, d, pb.ca_out_bias.data());
      mark("out_proj");
      // --- OCA: om += OCA(AdaLN(om), AdaLN_xf(obj_tokens)), the object K/V from the modulation unit.
      adaln_rows(om, M, T, d, eps, mod(3), mod_width, am);
      mark("adaln");
      linear(am, d, pb.oca_q, 0.f, qkvm, 3 * d, pb.oca_in_bias.data());  // q: qkv[:, 0:d]
      mark("oca_proj");
      float* kv_i = obj_kv + i * T * 2 * d;  // (T, 2d), every batch item reads it (batch stride 0)
      attention_core_serial_f32(shape, q_view, SeqView{kv_i, 0, 2 * d}, SeqView{kv_i + d, 0, 2 * d}, nullptr, nullptr,
                                ctx_view, sp0, sp0 + n, scratch);
      mark("attention");
      linear(ctxm, d, pb.oca_out, 1.f, om, d, pb.oca_out_bias.data());
      mark("out_proj");
      // --- FFN: om += linear2(GELU(linear1(AdaLN(om)))): bias and GELU in the GEMM epilogue, the
      // residual as beta = 1.
      adaln_rows(om, M, T, d, eps, mod(5), mod_width, am);
      mark("adaln");
      linear(am, d, pb.ffn1, 0.f, ffm, ff, pb.ffn1_bias.data(), GemmActivation::GeluErf);
      mark("ffn1");
      linear(ffm, ff, pb.ffn2, 1.f, om, d, pb.ffn2_bias.data());
      mark("ffn2");
      for (int64_t sp = sp0; sp < sp0 + n; ++sp) {
        if (trace) to_release_layout(sp, h_out, trace->blocks[size_t(i)]);
        stage.publish(int(sp), int(i) + 2);
      }
    };

    // Sequence sp's heads: [head (144), shape_head (10), cam_head (3), joints_head (78)] as one folded
    // Linear on the non-affine LN of the final tokens (Packed::heads), written straight into
    // out (S, T, P, F) with output row stride P·F.
    const auto heads_unit = [&](int64_t sp) {
      stage.wait_for(int(sp), int(L) + 1);
      const float* hf = (L % 2 == 0 ? h : h1) + sp * T * d;  // the last block's output
      float* am = a + sp * T * d;
      layer_norm_forward_f32(hf, T, d, nullptr, nullptr, cfg_.layer_norm_eps, am, nullptr);
      gemm_f32_prepacked(T, d, am, d, pk.heads, 0.f, &out.at(sp / kPersons, 0, sp % kPersons, 0), kPersons * F,
                         pk.heads_bias.data());
      mark("heads");
    };

    for (int64_t u = next_unit.fetch_add(1); u < units; u = next_unit.fetch_add(1)) {
      if (u < L) {
        modulation_unit(u);
      } else if (u < L + SP) {
        embedding_unit(u - L);
      } else if (u < L + SP + L * block_units) {
        const int64_t b = u - L - SP;
        block_unit(b / block_units, (b % block_units) * seqs_per_unit, seqs_per_unit);
      } else {
        heads_unit(u - L - SP - L * block_units);
      }
    }
  }
}

}  // namespace stacom::models
