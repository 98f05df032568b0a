// engine/models/test_models.h — random-weight release-architecture models built in memory, exactly as
// tools/reference/make_random_weights.py builds them: every parameter from the test-weight generator
// (weights_format/test_weights.h, keyed by seed and state_dict name), the buffers by the architecture
// (sequence_pos_encoder.pe the interleaved sinusoid table, global_mean/global_std given or 0/1).
// Tests and benchmarks use these so that no weights file is needed.
#pragma once

#include <cstdint>

#include "engine/models/contact_regressor.h"
#include "engine/models/discriminators.h"
#include "engine/models/velocity_transformer.h"
#include "kernels/tensor.h"

namespace stacom::models {

// mean, std: (235,) normalisation statistics, or empty for mean 0 / std 1.
VelocityTransformer make_test_velocity(const VelocityConfig& cfg, uint64_t seed, const Tensor& mean = Tensor(),
                                       const Tensor& std = Tensor());
// The contact regressor has no buffers: every tensor comes from the generator.
ContactRegressor make_test_contact(const ContactConfig& cfg, uint64_t seed);
// The discriminators have no buffers either (make_random_weights.py kinds "body-disc", "interaction-disc").
AMPDiscriminator make_test_body_disc(const BodyDiscConfig& cfg, uint64_t seed);
InteractionAMPDiscriminator make_test_interaction_disc(const InteractionDiscConfig& cfg, uint64_t seed);

}  // namespace stacom::models
