// engine/metrics/motion_features.h — the project's motion feature extractor for FID (frechet.h): a small network
// trained to classify a two-person window by its motion type (tools/train/train_features.py); its 64-d
// penultimate layer is the feature. Weights: architecture "stacom-motion-features" (weights_format/SPEC.md), as
// models/default/motion_features.npz ships it.
//
// Input per frame (138), from the 22 body joints of motion.npz's `joints`: both persons' joints in a canonical
// frame (origin = the mid-point of the two pelvises at the first valid frame, on the floor; turned about +y so
// that person 0 → person 1 points along +x there), then both pelvises' velocities (m/s at 30 fps, 0 at the first
// frame). Network: (x − input_mean) / input_std → Linear(138,128) GELU → Conv1d(128,128,k5,s2) GELU →
// Conv1d(128,128,k5,s2) GELU → mean over time → Linear(128,64) = the feature. Needs at least 13 valid frames.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/metrics/frechet.h"
#include "weights_format/manifest.h"

namespace stacom::metrics {

class LearnedMotionFeatures : public MotionFeatureExtractor {
 public:
  // A weights folder or .npz of architecture "stacom-motion-features". Throws wf::FormatError.
  static LearnedMotionFeatures load(const std::string& path);
  static LearnedMotionFeatures load(const wf::WeightsFile& file);

  std::string name() const override { return name_; }
  int64_t feature_dim() const override { return int64_t(feature_b_.size()); }
  // Throws std::invalid_argument when the sample has fewer than kMinFrames valid frames or two persons are missing.
  std::vector<double> extract(const output::MotionFile& motion, int64_t sample) const override;

  // The canonical per-frame input (frames, 138) of a (frames, 2, 22, 3) joint array (exposed for tests).
  static std::vector<double> frame_inputs(const std::vector<double>& joints, int64_t frames);
  // The network on that input → the feature (64).
  std::vector<double> features_of_inputs(const std::vector<double>& inputs, int64_t frames) const;

  static constexpr int kFrameDim = 138, kHidden = 128, kKernel = 5, kStride = 2, kMinFrames = 13;

 private:
  std::string name_;
  std::vector<double> input_mean_, input_std_, frame_w_, frame_b_, conv1_w_, conv1_b_, conv2_w_, conv2_b_, feature_w_, feature_b_;
};

}  // namespace stacom::metrics
