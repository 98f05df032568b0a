// tests/pipeline/reduced_weights.h — reduced-size random weight files of the release's velocity and contact
// networks (seed 3), written once per test binary and shared by the pipeline suites.
#pragma once

#include <string>

#include "engine/models/test_model_files.h"
#include "engine/stacom.h"
#include "tests/test_support.h"

namespace stacom::test {

inline const EngineOptions& reduced_weight_files() {
  static const EngineOptions options = [] {
    const std::string dir = temp_dir("pipeline_weights");
    models::write_release_test_weights(dir + "/velocity.npz", "velocity", "reduced", 3);
    models::write_release_test_weights(dir + "/contact.npz", "contact", "reduced", 3);
    EngineOptions o;
    o.motion_weights = dir + "/velocity.npz";
    o.contact_weights = dir + "/contact.npz";
    return o;
  }();
  return options;
}

// One engine with those weights for the whole test binary.
inline const Engine& reduced_engine() {
  static const Engine engine = Engine::load(reduced_weight_files());
  return engine;
}

}  // namespace stacom::test
