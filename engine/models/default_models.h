// engine/models/default_models.h — the default models this project trained on its procedural data
// (models/default/, docs/TRAINING.md), embedded in the library at build time (the assembler's .incbin), so that
// Engine::load({}) and `stacom generate` with no arguments use them wherever the binary runs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "weights_format/manifest.h"

namespace stacom::models {

enum class DefaultModel { Velocity, Contact, BodyDiscriminator, InteractionDiscriminator, MotionFeatures };
inline constexpr DefaultModel kAllDefaultModels[] = {DefaultModel::Velocity, DefaultModel::Contact,
                                                     DefaultModel::BodyDiscriminator,
                                                     DefaultModel::InteractionDiscriminator,
                                                     DefaultModel::MotionFeatures};

// "velocity.npz", ... (the file under models/default/).
const char* default_model_file(DefaultModel which);
// The label errors and logs use: "embedded models/default/velocity.npz".
std::string default_model_name(DefaultModel which);
// The embedded weights, opened (the archive is copied out of the binary's read-only data).
wf::WeightsFile open_default_model(DefaultModel which);

}  // namespace stacom::models
