// engine/metrics/motion_features.cpp — the learned motion feature extractor for FID (motion_features.h). Plain
// loops in double: a window is 128 frames, so a forward costs about 10 MFLOP.
#include "engine/metrics/motion_features.h"

#include <cmath>
#include <stdexcept>

#include "weights_format/manifest.h"

namespace stacom::metrics {

namespace {

constexpr const char* kArchitecture = "stacom-motion-features";
constexpr int kJoints = 22, kFeature = 64;

double gelu(double x) { return 0.5 * x * (1.0 + std::erf(x / std::sqrt(2.0))); }

std::vector<double> read_tensor(const wf::WeightsFile& file, const std::string& name, std::vector<int64_t> shape) {
  if (!file.has(name)) throw wf::FormatError(file.path(), name, "missing");
  const Tensor t = file.load(name).contiguous();
  std::vector<int64_t> got(t.shape().d.begin(), t.shape().d.begin() + t.shape().nd);
  if (got != shape) throw wf::FormatError(file.path(), name, "has shape " + t.shape().str());
  std::vector<double> out(t.data(), t.data() + t.numel());
  for (double v : out)
    if (!std::isfinite(v)) throw wf::FormatError(file.path(), name, "holds a NaN or an infinity");
  return out;
}

// y (n_out) = W (n_out, n_in) · x + b
void linear(const std::vector<double>& W, const std::vector<double>& b, const double* x, int64_t n_in, double* y) {
  const int64_t n_out = int64_t(b.size());
  for (int64_t o = 0; o < n_out; ++o) {
    double s = b[size_t(o)];
    const double* w = &W[size_t(o * n_in)];
    for (int64_t i = 0; i < n_in; ++i) s += w[i] * x[i];
    y[o] = s;
  }
}

// Conv1d without padding over (T, C) frame-major input, weights (C_out, C_in, K) as torch stores them → (T', C_out).
std::vector<double> conv1d_gelu(const std::vector<double>& W, const std::vector<double>& b, const std::vector<double>& x,
                                int64_t frames, int64_t channels, int64_t& out_frames) {
  const int64_t K = LearnedMotionFeatures::kKernel, S = LearnedMotionFeatures::kStride, C = int64_t(b.size());
  out_frames = (frames - K) / S + 1;
  std::vector<double> y(size_t(out_frames * C));
  for (int64_t t = 0; t < out_frames; ++t)
    for (int64_t o = 0; o < C; ++o) {
      double s = b[size_t(o)];
      for (int64_t i = 0; i < channels; ++i)
        for (int64_t k = 0; k < K; ++k) s += W[size_t((o * channels + i) * K + k)] * x[size_t((t * S + k) * channels + i)];
      y[size_t(t * C + o)] = gelu(s);
    }
  return y;
}

}  // namespace

LearnedMotionFeatures LearnedMotionFeatures::load(const std::string& path) {
  return load(wf::WeightsFile::open(path));
}

LearnedMotionFeatures LearnedMotionFeatures::load(const wf::WeightsFile& file) {
  const std::string& path = file.path();
  if (file.manifest().architecture != kArchitecture)
    throw wf::FormatError(path, "architecture",
                          "expected " + std::string(kArchitecture) + ", got " + file.manifest().architecture);
  LearnedMotionFeatures m;
  m.name_ = path;
  m.input_mean_ = read_tensor(file, "input_mean", {kFrameDim});
  m.input_std_ = read_tensor(file, "input_std", {kFrameDim});
  for (double v : m.input_std_)
    if (!(v > 0)) throw wf::FormatError(path, "input_std", "must be positive");
  m.frame_w_ = read_tensor(file, "frame.weight", {kHidden, kFrameDim});
  m.frame_b_ = read_tensor(file, "frame.bias", {kHidden});
  m.conv1_w_ = read_tensor(file, "conv1.weight", {kHidden, kHidden, kKernel});
  m.conv1_b_ = read_tensor(file, "conv1.bias", {kHidden});
  m.conv2_w_ = read_tensor(file, "conv2.weight", {kHidden, kHidden, kKernel});
  m.conv2_b_ = read_tensor(file, "conv2.bias", {kHidden});
  m.feature_w_ = read_tensor(file, "feature.weight", {kFeature, kHidden});
  m.feature_b_ = read_tensor(file, "feature.bias", {kFeature});
  return m;
}

std::vector<double> LearnedMotionFeatures::frame_inputs(const std::vector<double>& joints, int64_t frames) {
  const auto at = [&](int64_t t, int p, int j, int c) { return joints[size_t(((t * 2 + p) * kJoints + j) * 3 + c)]; };
  const double ox = 0.5 * (at(0, 0, 0, 0) + at(0, 1, 0, 0)), oz = 0.5 * (at(0, 0, 0, 2) + at(0, 1, 0, 2));
  const double yaw = std::atan2(at(0, 1, 0, 2) - at(0, 0, 0, 2), at(0, 1, 0, 0) - at(0, 0, 0, 0));
  const double c = std::cos(yaw), s = std::sin(yaw);
  std::vector<double> canon(size_t(frames * 2 * kJoints * 3));
  for (int64_t t = 0; t < frames; ++t)
    for (int p = 0; p < 2; ++p)
      for (int j = 0; j < kJoints; ++j) {
        const double x = at(t, p, j, 0) - ox, y = at(t, p, j, 1), z = at(t, p, j, 2) - oz;
        double* dst = &canon[size_t(((t * 2 + p) * kJoints + j) * 3)];
        dst[0] = c * x + s * z;
        dst[1] = y;
        dst[2] = -s * x + c * z;
      }
  std::vector<double> in(size_t(frames * kFrameDim), 0.0);
  for (int64_t t = 0; t < frames; ++t) {
    double* row = &in[size_t(t * kFrameDim)];
    for (int i = 0; i < 2 * kJoints * 3; ++i) row[i] = canon[size_t(t * 2 * kJoints * 3 + i)];
    if (t == 0) continue;
    for (int p = 0; p < 2; ++p)
      for (int k = 0; k < 3; ++k)
        row[2 * kJoints * 3 + p * 3 + k] =
            30.0 * (canon[size_t(((t * 2 + p) * kJoints) * 3 + k)] - canon[size_t((((t - 1) * 2 + p) * kJoints) * 3 + k)]);
  }
  return in;
}

std::vector<double> LearnedMotionFeatures::features_of_inputs(const std::vector<double>& inputs, int64_t frames) const {
  if (frames < kMinFrames)
    throw std::invalid_argument("the motion feature extractor needs at least " + std::to_string(kMinFrames) +
                                " frames, got " + std::to_string(frames));
  std::vector<double> h(size_t(frames * kHidden)), standard(kFrameDim);
  for (int64_t t = 0; t < frames; ++t) {
    for (int i = 0; i < kFrameDim; ++i)
      standard[size_t(i)] = (inputs[size_t(t * kFrameDim + i)] - input_mean_[size_t(i)]) / input_std_[size_t(i)];
    linear(frame_w_, frame_b_, standard.data(), kFrameDim, &h[size_t(t * kHidden)]);
    for (int64_t i = 0; i < kHidden; ++i) h[size_t(t * kHidden + i)] = gelu(h[size_t(t * kHidden + i)]);
  }
  int64_t t1 = 0, t2 = 0;
  const std::vector<double> h1 = conv1d_gelu(conv1_w_, conv1_b_, h, frames, kHidden, t1);
  const std::vector<double> h2 = conv1d_gelu(conv2_w_, conv2_b_, h1, t1, kHidden, t2);
  std::vector<double> pooled(kHidden, 0.0);
  for (int64_t t = 0; t < t2; ++t)
    for (int64_t i = 0; i < kHidden; ++i) pooled[size_t(i)] += h2[size_t(t * kHidden + i)] / double(t2);
  std::vector<double> f(kFeature);
  linear(feature_w_, feature_b_, pooled.data(), kHidden, f.data());
  return f;
}

std::vector<double> LearnedMotionFeatures::extract(const output::MotionFile& motion, int64_t sample) const {
  if (sample < 0 || sample >= motion.samples) throw std::invalid_argument("no sample " + std::to_string(sample));
  const int64_t T = motion.frames, J = output::kMotionJoints;
  std::vector<double> joints;
  int64_t frames = 0;
  for (int64_t t = 0; t < T; ++t) {
    if (!motion.valid[size_t(t)]) continue;
    for (int p = 0; p < 2; ++p)
      for (int j = 0; j < kJoints; ++j)
        for (int c = 0; c < 3; ++c) joints.push_back(motion.joints[size_t((((sample * 2 + p) * T + t) * J + j) * 3 + c)]);
    ++frames;
  }
  if (frames < kMinFrames)
    throw std::invalid_argument("FID needs at least " + std::to_string(kMinFrames) + " valid frames, the motion has " +
                                std::to_string(frames));
  return features_of_inputs(frame_inputs(joints, frames), frames);
}

}  // namespace stacom::metrics
