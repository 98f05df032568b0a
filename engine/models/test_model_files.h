// engine/models/test_model_files.h — random-weight models of the release's architectures for
// `stacom make-test-weights --arch velocity|contact|body-disc|interaction-disc --size full|reduced`: the tensors of the test models
// (engine/models/test_models.h, the deterministic test-weight generator) with the manifest that
// tools/reference/make_random_weights.py writes (architecture, config with the sampler settings,
// normalisation, BPS, provenance), so that tests can use small reduced-size weight files.
#pragma once

#include <cstdint>
#include <string>

#include "weights_format/manifest.h"

namespace stacom::models {

// arch: "velocity", "contact", "body-disc" or "interaction-disc"; size: "full" or "reduced". Fills `m` and returns the tensors in state_dict
// order, then bps_basis (velocity, contact). Throws std::invalid_argument for an unknown arch/size.
wf::NamedArrays release_test_tensors(const std::string& arch, const std::string& size, uint64_t seed, wf::Manifest& m);
// The same, written as a weights folder or (path ending in .npz) one .npz file.
void write_release_test_weights(const std::string& path, const std::string& arch, const std::string& size,
                                uint64_t seed);

}  // namespace stacom::models
