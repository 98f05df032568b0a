// engine/models/test_models.cpp — see test_models.h. The buffer rules follow
// tools/reference/make_random_weights.py (ARCHITECTURE_BUFFERS) and release_models.py.
#include "engine/models/test_models.h"

#include <stdexcept>

#include "kernels/ops/embedding.h"
#include "weights_format/test_weights.h"

namespace stacom::models {

VelocityTransformer make_test_velocity(const VelocityConfig& cfg, uint64_t seed, const Tensor& mean,
                                       const Tensor& std) {
  auto statistic = [](const Tensor& given, float fallback, const char* what) {
    if (given.empty()) return Tensor::full({kFeatureDim}, fallback);
    if (given.shape() != Shape{kFeatureDim})
      throw std::invalid_argument(std::string("make_test_velocity: ") + what + ": expected (235), got " +
                                  given.shape().str());
    return given.clone();
  };
  const Tensor mean_t = statistic(mean, 0.f, "mean"), std_t = statistic(std, 1.f, "std");
  return VelocityTransformer(cfg, [&](const std::string& name, const Shape& shape) -> Tensor {
    if (name == "global_mean") return mean_t;
    if (name == "global_std") return std_t;
    if (name == "sequence_pos_encoder.pe") {
      Tensor pe(shape);  // pe: (max_len, d)
      positional_encoding_f32(shape[0], shape[1], pe.data());
      return pe;
    }
    return wf::test_weight_tensor(seed, name, shape);
  });
}

ContactRegressor make_test_contact(const ContactConfig& cfg, uint64_t seed) {
  return ContactRegressor(
      cfg, [&](const std::string& name, const Shape& shape) { return wf::test_weight_tensor(seed, name, shape); });
}

namespace {
// Every tensor from the test-weight generator (models without buffers).
TensorSource generated_weights(uint64_t seed) {
  return [seed](const std::string& name, const Shape& shape) { return wf::test_weight_tensor(seed, name, shape); };
}
}  // namespace

AMPDiscriminator make_test_body_disc(const BodyDiscConfig& cfg, uint64_t seed) {
  return AMPDiscriminator(cfg, generated_weights(seed));
}

InteractionAMPDiscriminator make_test_interaction_disc(const InteractionDiscConfig& cfg, uint64_t seed) {
  return InteractionAMPDiscriminator(cfg, generated_weights(seed));
}

}  // namespace stacom::models
