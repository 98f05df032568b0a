// engine/models/contact_regressor.h — the release's contact-point regressor (contact_point_generator,
// docs/RELEASE_NETWORKS.md §2; PyTorch reference tools/reference/release_models.py ContactPointGenerator):
// per frame, the object pose, its BPS and the affordance-weighted surface points → for each of the 4
// (person, hand) queries a contact point and a validity logit (sigmoid → probability; no threshold).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/models/velocity_transformer.h"  // TensorSource
#include "kernels/tensor.h"
#include "weights_format/manifest.h"

namespace stacom::models {

inline constexpr const char* kContactArchitecture = "stacom-release-contact";

struct ContactConfig {
  int hidden_dim = 256;
  int num_heads = 8;
  int num_layers = 4;
  int ff_size = 1024;
  int point_feat_dim = 128;
  int point_input_dim = 7;  // world xyz, local normal, affordance score
  int bps_dim = 1024;
  float layer_norm_eps = 1e-5f;

  static ContactConfig full();
  static ContactConfig reduced();  // release_models.REDUCED_CONTACT: 32 / 4 heads / 2 layers / 64, point feat 16
  static ContactConfig from_json(const nlohmann::json& config, const std::string& file);
};

std::vector<wf::TensorSpec> contact_tensor_specs(const ContactConfig& cfg);

class ContactRegressor {
 public:
  struct Output {
    Tensor points;  // (T, 2, 2, 3)  world contact point per (person, hand)
    Tensor logits;  // (T, 2, 2)     validity logits; probability = sigmoid(logit)
  };
  static ContactRegressor load(const wf::WeightsFile& file);
  static ContactRegressor load(const std::string& path);
  ContactRegressor(const ContactConfig& cfg, const TensorSource& source);

  const ContactConfig& config() const { return cfg_; }
  const Tensor& param(const std::string& name) const;

  // obj_bps (bps_dim) or (T, bps_dim); obj_pose (T, 4, 4); obj_points (T, N, 7).
  Output forward(const Tensor& obj_bps, const Tensor& obj_pose, const Tensor& obj_points) const;

 private:
  ContactConfig cfg_;
  std::map<std::string, Tensor> params_;
};

}  // namespace stacom::models
