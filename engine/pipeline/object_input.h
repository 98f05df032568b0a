// engine/pipeline/object_input.h — reading and validating what a generation is asked to do: the object's
// files (mesh, trajectory, optional affordance and contacts; stacom.h load_object) and the request (options
// resolved against the loaded models). Every error names the file or flag and the field.
#pragma once

#include <cstdint>
#include <string>

#include "engine/sampling/sampler.h"
#include "engine/stacom.h"
#include "kernels/tensor.h"

namespace stacom::models {
class VelocityTransformer;
}

namespace stacom::pipeline {

// `sampled_scores` (N,) of an affordance .npz, finite, N ≥ 1. Throws wf::FormatError.
Tensor read_affordance_file(const std::string& path);

struct ContactsFile {
  Tensor points;  // (T, 2, 2, 3) world, [person][left, right]
  Tensor valid;   // (T, 2, 2) in [0, 1]
};
// The gt_contact.npz layout for a trajectory of `frames` frames. Throws wf::FormatError.
ContactsFile read_contacts_file(const std::string& path, int64_t frames);

// A request with every default resolved: what the stages run with.
struct Request {
  int64_t samples = 1;
  int steps = 30;     // Euler steps K (the option, else the manifest's)
  float prior = 0.f;  // the discriminator prior's weight η (the option, else the manifest's)
};
// Validates the options and the object (shapes, ranges, finiteness, what the prior needs) against the loaded
// motion network; `have_discriminator` says whether any discriminator is loaded. Throws InputError.
Request resolve_request(const ObjectInput& object, const GenerateOptions& options,
                        const models::VelocityTransformer& velocity, bool have_discriminator);

}  // namespace stacom::pipeline
