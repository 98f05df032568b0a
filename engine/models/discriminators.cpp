// engine/models/discriminators.cpp — see discriminators.h. Module trees and forwards from
// tools/reference/release_models.py (AMPDiscriminator, InteractionAMPDiscriminator), which follow the
// release's model/amp_discriminator.py: the body model's 1×1 convolutions act on each joint's 9-vector
// separately, so they are per-joint linear layers (weight (C, 9, 1, 1) read as (C, 9)); the flattening before
// D_alljoints_fc1 is channel-major (feature index c·21 + j, from reshape of the (N, C, 21, 1) conv output).
#include "engine/models/discriminators.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "engine/models/weights_spec.h"
#include "kernels/ops/activation.h"
#include "kernels/ops/linear.h"
#include "kernels/ops/reference/activation_ref.h"

namespace stacom::models {

namespace {

// The discriminators' sizes: integers in [1, 2^20].
int config_size(const nlohmann::json& c, const char* key, int fallback, const std::string& file) {
  return config_int(c, key, fallback, file, 1 << 20, "expected an integer in [1, 2^20]");
}

// A parameter widened to T (the reference path).
template <class T>
std::vector<T> widened(const Tensor& t) {
  return std::vector<T>(t.data(), t.data() + t.numel());
}

// Naive y (rows, out) = x (rows, in) · Wᵀ + b, W (out, in), in T.
template <class T>
void dense_ref(const T* x, const std::vector<T>& w, const std::vector<T>& b, int64_t rows, int64_t in, int64_t out,
               T* y) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t o = 0; o < out; ++o) {
      T acc = b[size_t(o)];
      for (int64_t i = 0; i < in; ++i) acc += x[r * in + i] * w[size_t(o * in + i)];
      y[r * out + o] = acc;
    }
}
// Inverts dense_ref for x: dx (rows, in) = dy (rows, out) · W (overwritten).
template <class T>
void dense_backward_ref(const T* dy, const std::vector<T>& w, int64_t rows, int64_t in, int64_t out, T* dx) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t i = 0; i < in; ++i) {
      T acc = T(0);
      for (int64_t o = 0; o < out; ++o) acc += dy[r * out + o] * w[size_t(o * in + i)];
      dx[r * in + i] = acc;
    }
}

// Rectifier masks applied to a gradient in place. `h` is the activation's OUTPUT: for ReLU and for LeakyReLU
// with a positive slope, h > 0 exactly where the input was > 0 (torch's threshold_backward and leaky_relu
// backward with inplace=True test the same thing).
template <class T>
void relu_backward_inplace(const T* h, int64_t n, T* d) {
  for (int64_t i = 0; i < n; ++i) d[i] = h[i] > T(0) ? d[i] : T(0);
}
template <class T>
void leaky_backward_inplace(const T* h, int64_t n, T slope, T* d) {
  for (int64_t i = 0; i < n; ++i) d[i] = h[i] > T(0) ? d[i] : d[i] * slope;
}
template <class T>
void relu_inplace(T* x, int64_t n) {
  for (int64_t i = 0; i < n; ++i) x[i] = x[i] > T(0) ? x[i] : T(0);
}

// log σ(s) and ∂/∂s = σ(−s), both written so that neither overflows for any s.
template <class T>
T log_sigmoid(T s) {
  return std::fmin(s, T(0)) - std::log1p(std::exp(-std::fabs(s)));
}

// The input of evaluate() as n rows of `width` values.
int64_t rows_of(const Tensor& x, int64_t width, const char* model, const char* expected) {
  const int64_t n = x.ndim() >= 1 ? x.dim(0) : 0;
  if (n < 1 || x.numel() != n * width)
    throw std::invalid_argument(std::string(model) + ": expected " + expected + " with N >= 1, got " + x.shape().str());
  return n;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// Configurations and tensor lists
// ---------------------------------------------------------------------------------------------------------
std::vector<float> BodyDiscConfig::release_joint_weights() {
  std::vector<float> w(kBodyDiscJoints + 1, 1.0f);
  for (int j = 16; j <= 19; ++j) w[size_t(j)] = 1.5f;
  w[20] = 2.0f;  // the release sets 20 and 21 to 2.0, then joint_weights[-1] = 1.0
  return w;
}
BodyDiscConfig BodyDiscConfig::full() { return BodyDiscConfig{}; }
BodyDiscConfig BodyDiscConfig::reduced() {
  BodyDiscConfig c;
  c.channels = 8;
  c.hidden_dim = 64;
  return c;
}
BodyDiscConfig BodyDiscConfig::from_json(const nlohmann::json& config, const std::string& file) {
  if (!config.is_object()) throw wf::FormatError(file, "config", "expected an object");
  BodyDiscConfig c;
  c.num_joints = config_size(config, "num_joints", c.num_joints, file);
  if (c.num_joints != kBodyDiscJoints)
    throw wf::FormatError(file, "config.num_joints",
                          "expected 21 (SMPL joints 1..21), got " + std::to_string(c.num_joints));
  c.channels = config_size(config, "channels", c.channels, file);
  c.hidden_dim = config_size(config, "hidden_dim", c.hidden_dim, file);
  if (config.contains("joint_weights")) {
    const auto& w = config.at("joint_weights");
    if (!w.is_array() || w.size() != size_t(c.num_joints + 1))
      throw wf::FormatError(file, "config.joint_weights", "expected an array of 22 numbers");
    for (size_t i = 0; i < w.size(); ++i) {
      if (!w[i].is_number() || !std::isfinite(w[i].get<double>()) || w[i].get<double>() < 0)
        throw wf::FormatError(file, "config.joint_weights",
                              "entry " + std::to_string(i) + " is not a finite number >= 0: " + w[i].dump());
      c.joint_weights[i] = w[i].get<float>();
    }
  }
  double total = 0;
  for (float v : c.joint_weights) total += v;
  if (!(total > 0)) throw wf::FormatError(file, "config.joint_weights", "the weights sum to 0");
  return c;
}

InteractionDiscConfig InteractionDiscConfig::full() { return InteractionDiscConfig{}; }
InteractionDiscConfig InteractionDiscConfig::reduced() {
  InteractionDiscConfig c;
  c.hidden1 = 64;
  c.hidden2 = 32;
  return c;
}
InteractionDiscConfig InteractionDiscConfig::from_json(const nlohmann::json& config, const std::string& file) {
  if (!config.is_object()) throw wf::FormatError(file, "config", "expected an object");
  InteractionDiscConfig c;
  c.input_dim = config_size(config, "input_dim", c.input_dim, file);
  c.hidden1 = config_size(config, "hidden1", c.hidden1, file);
  c.hidden2 = config_size(config, "hidden2", c.hidden2, file);
  if (config.contains("negative_slope")) {
    const auto& v = config.at("negative_slope");
    // A positive slope keeps the sign of the output equal to the sign of the input (the backward relies on it).
    if (!v.is_number() || !(v.get<double>() > 0 && v.get<double>() < 1))
      throw wf::FormatError(file, "config.negative_slope", "expected a number in (0, 1), got " + v.dump());
    c.negative_slope = v.get<float>();
  }
  return c;
}

std::vector<wf::TensorSpec> body_disc_tensor_specs(const BodyDiscConfig& cfg) {
  const int64_t C = cfg.channels, J = cfg.num_joints;
  std::vector<wf::TensorSpec> s;
  s.push_back({"D_conv1.weight", {C, kRotationEntries, 1, 1}});
  s.push_back({"D_conv1.bias", {C}});
  s.push_back({"D_conv2.weight", {C, C, 1, 1}});
  s.push_back({"D_conv2.bias", {C}});
  for (int64_t j = 0; j < J; ++j) add_linear(s, "pose_out." + std::to_string(j), C, 1);
  add_linear(s, "D_alljoints_fc1", C * J, cfg.hidden_dim);
  add_linear(s, "D_alljoints_fc2", cfg.hidden_dim, cfg.hidden_dim);
  add_linear(s, "D_alljoints_out", cfg.hidden_dim, 1);
  return s;
}

std::vector<wf::TensorSpec> interaction_disc_tensor_specs(const InteractionDiscConfig& cfg) {
  std::vector<wf::TensorSpec> s;
  add_linear(s, "net.0", cfg.input_dim, cfg.hidden1);
  add_linear(s, "net.2", cfg.hidden1, cfg.hidden2);
  add_linear(s, "net.4", cfg.hidden2, 1);
  return s;
}

// ---------------------------------------------------------------------------------------------------------
// Body discriminator
// ---------------------------------------------------------------------------------------------------------
AMPDiscriminator::AMPDiscriminator(const BodyDiscConfig& cfg, const TensorSource& source)
    : cfg_(cfg), params_(take_params(body_disc_tensor_specs(cfg), source, "body discriminator")) {
  if (cfg_.num_joints != kBodyDiscJoints || cfg_.joint_weights.size() != size_t(cfg_.num_joints + 1))
    throw std::invalid_argument("body discriminator: 21 joints and 22 joint weights expected");
  for (float w : cfg_.joint_weights) weight_sum_ += w;  // torch: weights.sum() in float32
  const int64_t C = cfg_.channels;
  pose_out_w_ = Tensor({kBodyDiscJoints, C});
  pose_out_b_ = Tensor({kBodyDiscJoints});
  for (int j = 0; j < kBodyDiscJoints; ++j) {
    const std::string p = "pose_out." + std::to_string(j);
    std::memcpy(&pose_out_w_.at(j, 0), param(p + ".weight").data(), sizeof(float) * size_t(C));
    pose_out_b_.at(j) = param(p + ".bias").data()[0];
  }
}

AMPDiscriminator AMPDiscriminator::load(const wf::WeightsFile& file) {
  check_architecture(file, kBodyDiscArchitecture);
  const BodyDiscConfig cfg = BodyDiscConfig::from_json(file.manifest().config, file.path());
  file.validate(body_disc_tensor_specs(cfg));
  return AMPDiscriminator(cfg, file_tensors(file));
}
AMPDiscriminator AMPDiscriminator::load(const std::string& path) { return load(wf::WeightsFile::open(path)); }

const Tensor& AMPDiscriminator::param(const std::string& name) const {
  return find_param(params_, name, "body discriminator");
}

void AMPDiscriminator::log_d_grad(const float* rot, int64_t n, float* log_d, float* grad, Arena& scratch,
                                  float* logits_out, float* score_out) const {
  scratch.reset();
  const int64_t J = kBodyDiscJoints, C = cfg_.channels, H = cfg_.hidden_dim, R = n * J;
  auto P = [&](const char* name) { return param(name).data(); };
  // Forward. The convolutions are linear layers over the R = n·21 joint rows (the conv weight (C, 9, 1, 1) is
  // the (C, 9) matrix of a linear layer).
  float* h1 = scratch.alloc({R, C}).data();          // h1: (n·21, C) relu(conv1)
  float* h2 = scratch.alloc({R, C}).data();          // h2: (n·21, C) relu(conv2)
  float* flat = scratch.alloc({n, C * J}).data();    // flat: (n, C·21), index c·21 + j
  float* g1 = scratch.alloc({n, H}).data();          // g1: (n, H) relu(fc1)
  float* g2 = scratch.alloc({n, H}).data();          // g2: (n, H) relu(fc2)
  float* logits = scratch.alloc({n, J + 1}).data();  // logits: (n, 22)
  linear_forward_f32(rot, P("D_conv1.weight"), P("D_conv1.bias"), R, kRotationEntries, C, h1);
  relu_inplace(h1, R * C);
  linear_forward_f32(h1, P("D_conv2.weight"), P("D_conv2.bias"), R, C, C, h2);
  relu_inplace(h2, R * C);
  for (int64_t r = 0; r < n; ++r)
    for (int64_t j = 0; j < J; ++j) {
      const float* h = h2 + (r * J + j) * C;
      const float* w = pose_out_w_.data() + j * C;
      float acc = 0.f;
      for (int64_t c = 0; c < C; ++c) {
        acc += h[c] * w[c];
        flat[r * C * J + c * J + j] = h[c];
      }
      logits[r * (J + 1) + j] = acc + pose_out_b_.data()[j];
    }
  linear_forward_f32(flat, P("D_alljoints_fc1.weight"), P("D_alljoints_fc1.bias"), n, C * J, H, g1);
  relu_inplace(g1, n * H);
  linear_forward_f32(g1, P("D_alljoints_fc2.weight"), P("D_alljoints_fc2.bias"), n, H, H, g2);
  relu_inplace(g2, n * H);
  float* global = scratch.alloc({n}).data();  // global: (n) D_alljoints_out
  linear_forward_f32(g2, P("D_alljoints_out.weight"), P("D_alljoints_out.bias"), n, H, 1, global);
  float* score = scratch.alloc({n}).data();  // score: (n)
  for (int64_t r = 0; r < n; ++r) {
    logits[r * (J + 1) + J] = global[r];
    float acc = 0.f;  // (pred · w).sum(1) / w.sum()
    for (int64_t j = 0; j <= J; ++j) acc += logits[r * (J + 1) + j] * cfg_.joint_weights[size_t(j)];
    score[r] = acc / weight_sum_;
    log_d[r] = log_sigmoid(score[r]);
  }
  if (logits_out) std::memcpy(logits_out, logits, sizeof(float) * size_t(n * (J + 1)));
  if (score_out) std::memcpy(score_out, score, sizeof(float) * size_t(n));
  if (!grad) return;

  // Backward of log D = log σ(s), s = Σ_j w_j·logit_j / Σw: ∂/∂logit_j = σ(−s)·w_j/Σw.
  float* dlogit = scratch.alloc({n, J + 1}).data();  // dlogit: (n, 22)
  for (int64_t r = 0; r < n; ++r) {
    const float ds = ref::sigmoid_ref(-score[r]);
    for (int64_t j = 0; j <= J; ++j) dlogit[r * (J + 1) + j] = ds * cfg_.joint_weights[size_t(j)] / weight_sum_;
  }
  // global = fc_out(g2) → dg2 = dglobal·W_out; g2 = relu(fc2(g1)) → dg1 = mask·dg2·W2; g1 = relu(fc1(flat)).
  float* dg2 = scratch.alloc({n, H}).data();        // dg2: (n, H)
  float* dg1 = scratch.alloc({n, H}).data();        // dg1: (n, H)
  float* dflat = scratch.alloc({n, C * J}).data();  // dflat: (n, C·21)
  const float* w_out = P("D_alljoints_out.weight");
  for (int64_t r = 0; r < n; ++r)
    for (int64_t k = 0; k < H; ++k) dg2[r * H + k] = dlogit[r * (J + 1) + J] * w_out[k];
  relu_backward_inplace(g2, n * H, dg2);
  std::memset(dg1, 0, sizeof(float) * size_t(n * H));
  linear_backward_input_f32(dg2, P("D_alljoints_fc2.weight"), n, H, H, dg1);
  relu_backward_inplace(g1, n * H, dg1);
  std::memset(dflat, 0, sizeof(float) * size_t(n * C * J));
  linear_backward_input_f32(dg1, P("D_alljoints_fc1.weight"), n, C * J, H, dflat);
  // h2 feeds both the per-joint heads (logit_j = pose_out_j(h2_j)) and the flattening (flat[c·21 + j] = h2_j[c]).
  float* dh2 = scratch.alloc({R, C}).data();  // dh2: (n·21, C)
  for (int64_t r = 0; r < n; ++r)
    for (int64_t j = 0; j < J; ++j) {
      const float dl = dlogit[r * (J + 1) + j];
      const float* w = pose_out_w_.data() + j * C;
      float* d = dh2 + (r * J + j) * C;
      for (int64_t c = 0; c < C; ++c) d[c] = dflat[r * C * J + c * J + j] + dl * w[c];
    }
  relu_backward_inplace(h2, R * C, dh2);
  float* dh1 = scratch.alloc({R, C}).data();  // dh1: (n·21, C)
  std::memset(dh1, 0, sizeof(float) * size_t(R * C));
  linear_backward_input_f32(dh2, P("D_conv2.weight"), R, C, C, dh1);
  relu_backward_inplace(h1, R * C, dh1);
  std::memset(grad, 0, sizeof(float) * size_t(R * kRotationEntries));
  linear_backward_input_f32(dh1, P("D_conv1.weight"), R, kRotationEntries, C, grad);
}

template <class T>
void AMPDiscriminator::log_d_grad_ref(const T* rot, int64_t n, T* log_d, T* grad, T* logits_out) const {
  const int64_t J = kBodyDiscJoints, C = cfg_.channels, H = cfg_.hidden_dim;
  const auto w1 = widened<T>(param("D_conv1.weight")), b1 = widened<T>(param("D_conv1.bias"));
  const auto w2 = widened<T>(param("D_conv2.weight")), b2 = widened<T>(param("D_conv2.bias"));
  const auto wf1 = widened<T>(param("D_alljoints_fc1.weight")), bf1 = widened<T>(param("D_alljoints_fc1.bias"));
  const auto wf2 = widened<T>(param("D_alljoints_fc2.weight")), bf2 = widened<T>(param("D_alljoints_fc2.bias"));
  const auto wo = widened<T>(param("D_alljoints_out.weight")), bo = widened<T>(param("D_alljoints_out.bias"));
  const auto wp = widened<T>(pose_out_w_), bp = widened<T>(pose_out_b_);
  T wsum = T(0);
  for (float w : cfg_.joint_weights) wsum += T(w);
  for (int64_t r = 0; r < n; ++r) {
    // One row: h (21, C) after the two convolutions, in the (N, C, 21, 1) layout's meaning.
    const auto zeros = [](int64_t count) { return std::vector<T>(size_t(count), T(0)); };
    std::vector<T> h1 = zeros(J * C), h2 = zeros(J * C), flat = zeros(C * J), g1 = zeros(H), g2 = zeros(H);
    std::vector<T> logit = zeros(J + 1);
    dense_ref(rot + r * J * kRotationEntries, w1, b1, J, kRotationEntries, C, h1.data());
    relu_inplace(h1.data(), J * C);
    dense_ref(h1.data(), w2, b2, J, C, C, h2.data());
    relu_inplace(h2.data(), J * C);
    for (int64_t j = 0; j < J; ++j) {
      T acc = bp[size_t(j)];
      for (int64_t c = 0; c < C; ++c) acc += h2[size_t(j * C + c)] * wp[size_t(j * C + c)];
      logit[size_t(j)] = acc;
      for (int64_t c = 0; c < C; ++c) flat[size_t(c * J + j)] = h2[size_t(j * C + c)];
    }
    dense_ref(flat.data(), wf1, bf1, 1, C * J, H, g1.data());
    relu_inplace(g1.data(), H);
    dense_ref(g1.data(), wf2, bf2, 1, H, H, g2.data());
    relu_inplace(g2.data(), H);
    dense_ref(g2.data(), wo, bo, 1, H, 1, &logit[size_t(J)]);
    T s = T(0);
    for (int64_t j = 0; j <= J; ++j) s += logit[size_t(j)] * T(cfg_.joint_weights[size_t(j)]);
    s /= wsum;
    log_d[r] = log_sigmoid(s);
    if (logits_out)
      for (int64_t j = 0; j <= J; ++j) logits_out[r * (J + 1) + j] = logit[size_t(j)];
    if (!grad) continue;
    const T ds = ref::sigmoid_ref(-s);
    std::vector<T> dg2 = zeros(H), dg1 = zeros(H), dflat = zeros(C * J), dh2 = zeros(J * C), dh1 = zeros(J * C);
    const T dglobal = ds * T(cfg_.joint_weights[size_t(J)]) / wsum;
    for (int64_t k = 0; k < H; ++k) dg2[size_t(k)] = dglobal * wo[size_t(k)];
    relu_backward_inplace(g2.data(), H, dg2.data());
    dense_backward_ref(dg2.data(), wf2, 1, H, H, dg1.data());
    relu_backward_inplace(g1.data(), H, dg1.data());
    dense_backward_ref(dg1.data(), wf1, 1, C * J, H, dflat.data());
    for (int64_t j = 0; j < J; ++j) {
      const T dl = ds * T(cfg_.joint_weights[size_t(j)]) / wsum;
      for (int64_t c = 0; c < C; ++c) dh2[size_t(j * C + c)] = dflat[size_t(c * J + j)] + dl * wp[size_t(j * C + c)];
    }
    relu_backward_inplace(h2.data(), J * C, dh2.data());
    dense_backward_ref(dh2.data(), w2, J, C, C, dh1.data());
    relu_backward_inplace(h1.data(), J * C, dh1.data());
    dense_backward_ref(dh1.data(), w1, J, kRotationEntries, C, grad + r * J * kRotationEntries);
  }
}

DiscOutput AMPDiscriminator::evaluate(const Tensor& rotmats, bool with_grad) const {
  const int64_t n = rows_of(rotmats, kBodyDiscJoints * kRotationEntries, "body discriminator",
                            "rotmats (N, 21, 3, 3), (N, 21, 9) or (N, 189)");
  const Tensor rot = rotmats.contiguous();
  DiscOutput out;
  out.logits = Tensor({n, kBodyDiscJoints + 1});
  out.score = Tensor({n});
  out.log_d = Tensor({n});
  if (with_grad) out.grad = Tensor(rotmats.shape());
  Arena scratch;
  log_d_grad(rot.data(), n, out.log_d.data(), with_grad ? out.grad.data() : nullptr, scratch, out.logits.data(),
             out.score.data());
  return out;
}

// ---------------------------------------------------------------------------------------------------------
// Interaction discriminator
// ---------------------------------------------------------------------------------------------------------
InteractionAMPDiscriminator::InteractionAMPDiscriminator(const InteractionDiscConfig& cfg, const TensorSource& source)
    : cfg_(cfg), params_(take_params(interaction_disc_tensor_specs(cfg), source, "interaction discriminator")) {
  if (!(cfg_.negative_slope > 0.f))
    throw std::invalid_argument("interaction discriminator: negative_slope must be > 0");
}

InteractionAMPDiscriminator InteractionAMPDiscriminator::load(const wf::WeightsFile& file) {
  check_architecture(file, kInteractionDiscArchitecture);
  const InteractionDiscConfig cfg = InteractionDiscConfig::from_json(file.manifest().config, file.path());
  file.validate(interaction_disc_tensor_specs(cfg));
  return InteractionAMPDiscriminator(cfg, file_tensors(file));
}
InteractionAMPDiscriminator InteractionAMPDiscriminator::load(const std::string& path) {
  return load(wf::WeightsFile::open(path));
}

const Tensor& InteractionAMPDiscriminator::param(const std::string& name) const {
  return find_param(params_, name, "interaction discriminator");
}

void InteractionAMPDiscriminator::log_d_grad(const float* x, int64_t n, float* log_d, float* grad, Arena& scratch,
                                             float* logit_out) const {
  scratch.reset();
  const int64_t D = cfg_.input_dim, H1 = cfg_.hidden1, H2 = cfg_.hidden2;
  const float slope = cfg_.negative_slope;
  auto P = [&](const char* name) { return param(name).data(); };
  float* a1 = scratch.alloc({n, H1}).data();  // a1: (n, H1) leaky(net.0)
  float* a2 = scratch.alloc({n, H2}).data();  // a2: (n, H2) leaky(net.2)
  float* s = scratch.alloc({n}).data();       // s: (n) net.4, the logit
  linear_forward_f32(x, P("net.0.weight"), P("net.0.bias"), n, D, H1, a1);
  activation_forward_f32(Activation::LeakyRelu, a1, n * H1, a1, slope);
  linear_forward_f32(a1, P("net.2.weight"), P("net.2.bias"), n, H1, H2, a2);
  activation_forward_f32(Activation::LeakyRelu, a2, n * H2, a2, slope);
  linear_forward_f32(a2, P("net.4.weight"), P("net.4.bias"), n, H2, 1, s);
  for (int64_t r = 0; r < n; ++r) log_d[r] = log_sigmoid(s[r]);
  if (logit_out) std::memcpy(logit_out, s, sizeof(float) * size_t(n));
  if (!grad) return;
  // s = net.4(a2) → da2 = σ(−s)·W4; a2 = leaky(net.2(a1)) → da1 = mask·da2·W2; a1 = leaky(net.0(x)) → dx.
  float* da2 = scratch.alloc({n, H2}).data();  // da2: (n, H2)
  float* da1 = scratch.alloc({n, H1}).data();  // da1: (n, H1)
  const float* w4 = P("net.4.weight");
  for (int64_t r = 0; r < n; ++r) {
    const float ds = ref::sigmoid_ref(-s[r]);
    for (int64_t k = 0; k < H2; ++k) da2[r * H2 + k] = ds * w4[k];
  }
  leaky_backward_inplace(a2, n * H2, slope, da2);
  std::memset(da1, 0, sizeof(float) * size_t(n * H1));
  linear_backward_input_f32(da2, P("net.2.weight"), n, H1, H2, da1);
  leaky_backward_inplace(a1, n * H1, slope, da1);
  std::memset(grad, 0, sizeof(float) * size_t(n * D));
  linear_backward_input_f32(da1, P("net.0.weight"), n, D, H1, grad);
}

template <class T>
void InteractionAMPDiscriminator::log_d_grad_ref(const T* x, int64_t n, T* log_d, T* grad, T* logit_out) const {
  const int64_t D = cfg_.input_dim, H1 = cfg_.hidden1, H2 = cfg_.hidden2;
  const T slope = T(cfg_.negative_slope);
  const auto w0 = widened<T>(param("net.0.weight")), b0 = widened<T>(param("net.0.bias"));
  const auto w2 = widened<T>(param("net.2.weight")), b2 = widened<T>(param("net.2.bias"));
  const auto w4 = widened<T>(param("net.4.weight")), b4 = widened<T>(param("net.4.bias"));
  for (int64_t r = 0; r < n; ++r) {
    std::vector<T> a1(static_cast<size_t>(H1)), a2(static_cast<size_t>(H2));
    T s;
    dense_ref(x + r * D, w0, b0, 1, D, H1, a1.data());
    for (auto& v : a1) v = ref::activation_ref(Activation::LeakyRelu, v, slope);
    dense_ref(a1.data(), w2, b2, 1, H1, H2, a2.data());
    for (auto& v : a2) v = ref::activation_ref(Activation::LeakyRelu, v, slope);
    dense_ref(a2.data(), w4, b4, 1, H2, 1, &s);
    log_d[r] = log_sigmoid(s);
    if (logit_out) logit_out[r] = s;
    if (!grad) continue;
    std::vector<T> da2(static_cast<size_t>(H2)), da1(static_cast<size_t>(H1));
    const T ds = ref::sigmoid_ref(-s);
    for (int64_t k = 0; k < H2; ++k) da2[size_t(k)] = ds * w4[size_t(k)];
    leaky_backward_inplace(a2.data(), H2, slope, da2.data());
    dense_backward_ref(da2.data(), w2, 1, H1, H2, da1.data());
    leaky_backward_inplace(a1.data(), H1, slope, da1.data());
    dense_backward_ref(da1.data(), w0, 1, D, H1, grad + r * D);
  }
}

DiscOutput InteractionAMPDiscriminator::evaluate(const Tensor& features, bool with_grad) const {
  const int64_t n = rows_of(features, cfg_.input_dim, "interaction discriminator", "features (N, input_dim)");
  if (features.ndim() != 2)
    throw std::invalid_argument("interaction discriminator: expected features (N, input_dim), got " +
                                features.shape().str());
  const Tensor x = features.contiguous();
  DiscOutput out;
  out.logits = Tensor({n, 1});
  out.score = Tensor({n});
  out.log_d = Tensor({n});
  if (with_grad) out.grad = Tensor(features.shape());
  Arena scratch;
  log_d_grad(x.data(), n, out.log_d.data(), with_grad ? out.grad.data() : nullptr, scratch, out.logits.data());
  std::memcpy(out.score.data(), out.logits.data(), sizeof(float) * size_t(n));
  return out;
}

template void AMPDiscriminator::log_d_grad_ref<float>(const float*, int64_t, float*, float*, float*) const;
template void AMPDiscriminator::log_d_grad_ref<double>(const double*, int64_t, double*, double*, double*) const;
template void InteractionAMPDiscriminator::log_d_grad_ref<float>(const float*, int64_t, float*, float*, float*) const;
template void InteractionAMPDiscriminator::log_d_grad_ref<double>(const double*, int64_t, double*, double*,
                                                                  double*) const;

}  // namespace stacom::models
