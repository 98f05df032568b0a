// engine/models/default_models.cpp — models/default/*.npz embedded with the assembler's .incbin (default_models.h).
// STACOM_DEFAULT_MODELS_DIR is set by engine/CMakeLists.txt to the source tree's models/default; a change to a
// model rebuilds this file (OBJECT_DEPENDS).
#include "engine/models/default_models.h"

#include <cstddef>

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

const char* default_model_file(DefaultModel which) {
  switch (which) {
    case DefaultModel::Velocity: return "velocity.npz";
    case DefaultModel::Contact: return "contact.npz";
    case DefaultModel::BodyDiscriminator: return "body_discriminator.npz";
    case DefaultModel::InteractionDiscriminator: return "interaction_discriminator.npz";
    case DefaultModel::MotionFeatures: return "motion_features.npz";
  }
  return "";
}

std::string default_model_name(DefaultModel which) {
  return std::string("embedded models/default/") + default_model_file(which);
}

wf::WeightsFile open_default_model(DefaultModel which) {
  const unsigned char *begin = nullptr, *end = nullptr;
  switch (which) {
    case DefaultModel::Velocity: begin = stacom_default_velocity_begin, end = stacom_default_velocity_end; break;
    case DefaultModel::Contact: begin = stacom_default_contact_begin, end = stacom_default_contact_end; break;
    case DefaultModel::BodyDiscriminator:
      begin = stacom_default_body_disc_begin, end = stacom_default_body_disc_end;
      break;
    case DefaultModel::InteractionDiscriminator:
      begin = stacom_default_interaction_disc_begin, end = stacom_default_interaction_disc_end;
      break;
    case DefaultModel::MotionFeatures:
      begin = stacom_default_motion_features_begin, end = stacom_default_motion_features_end;
      break;
  }
  return wf::WeightsFile::open_memory(std::vector<uint8_t>(begin, end), default_model_name(which));
}

}  // namespace stacom::models
