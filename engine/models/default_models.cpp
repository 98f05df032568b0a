// engine/models/default_models.cpp — models/default/*.npz embedded with the assembler's .incbin (default_models.h).
// STACOM_DEFAULT_MODELS_DIR is set by engine/CMakeLists.txt to the source tree's models/default; a change to a
// model rebuilds this file (OBJECT_DEPENDS).
#include "engine/models/default_models.h"

#include <cstddef>
#include <iterator>

#ifndef STACOM_DEFAULT_MODELS_DIR
#error "STACOM_DEFAULT_MODELS_DIR must name models/default (engine/CMakeLists.txt sets it)"
#endif

#define STACOM_EMBED(symbol, file)                                                   \
  __asm__(".section .rodata\n"                                                       \
          ".balign 64\n"                                                             \
          ".global " #symbol "_begin\n" #symbol "_begin:\n"                          \
          ".incbin \"" STACOM_DEFAULT_MODELS_DIR "/" file "\"\n"                     \
          ".global " #symbol "_end\n" #symbol "_end:\n"                              \
          ".previous\n");                                                            \
  extern "C" const unsigned char symbol##_begin[];                                   \
  extern "C" const unsigned char symbol##_end[];

STACOM_EMBED(stacom_default_velocity, "velocity.npz")
STACOM_EMBED(stacom_default_contact, "contact.npz")
STACOM_EMBED(stacom_default_body_disc, "body_discriminator.npz")
STACOM_EMBED(stacom_default_interaction_disc, "interaction_discriminator.npz")
STACOM_EMBED(stacom_default_motion_features, "motion_features.npz")

namespace stacom::models {

namespace {

struct Embedded {
  const char* file;
  const unsigned char* begin;
  const unsigned char* end;
};
// In DefaultModel's order.
const Embedded kEmbedded[] = {
    {"velocity.npz", stacom_default_velocity_begin, stacom_default_velocity_end},
    {"contact.npz", stacom_default_contact_begin, stacom_default_contact_end},
    {"body_discriminator.npz", stacom_default_body_disc_begin, stacom_default_body_disc_end},
    {"interaction_discriminator.npz", stacom_default_interaction_disc_begin, stacom_default_interaction_disc_end},
    {"motion_features.npz", stacom_default_motion_features_begin, stacom_default_motion_features_end},
};
static_assert(std::size(kEmbedded) == std::size(kAllDefaultModels));

const Embedded& embedded(DefaultModel which) { return kEmbedded[static_cast<size_t>(which)]; }

}  // namespace

const char* default_model_file(DefaultModel which) { return embedded(which).file; }

std::string default_model_name(DefaultModel which) {
  return std::string("embedded models/default/") + default_model_file(which);
}

wf::WeightsFile open_default_model(DefaultModel which) {
  const Embedded& e = embedded(which);
  return wf::WeightsFile::open_memory(std::vector<uint8_t>(e.begin, e.end), default_model_name(which));
}

}  // namespace stacom::models
