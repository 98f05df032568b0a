// engine/pipeline/pipeline.h — the pipeline's fixed seeds and defaults, and the writer of the three output files
// (outputs.cpp); the stages themselves are in engine/pipeline/stages.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/body/body_model.h"
#include "engine/stacom.h"
#include "kernels/tensor.h"

namespace stacom::pipeline {

// Seeds of the object-side randomness. The surface samples and the two BPS vectors use their own fixed seed
// (42, the seed the release's demo asks for), so that --seed changes the noise only and every sample of a
// batch sees the same object features.
inline constexpr uint64_t kGeometrySeed = 42;
inline constexpr uint64_t kGeometryStreamContactSamples = 0;  // the contact model's N points (and normals)
inline constexpr uint64_t kGeometryStreamContactBps = 1;      // 4096 fresh samples → the contact model's BPS
inline constexpr uint64_t kGeometryStreamMotionBps = 2;       // 4096 fresh samples → the motion model's BPS
inline constexpr uint64_t kBpsBasisSeed = 42;                 // a basis when the weights do not carry one
inline constexpr int64_t kDefaultAffordanceSamples = 1024;    // N of the release's demo

// Writes the three files (see Engine::write_outputs).
void write_generation_outputs(const body::BodyModel& body, const Generation& generation, const ObjectInput& object,
                              const std::string& folder);
// preview.png alone (the contact sheet of write_generation_outputs, its camera from `azimuth_degrees` about +Y,
// from +Z towards +X), written atomically to `path`.
void write_generation_preview(const body::BodyModel& body, const Generation& generation, const ObjectInput& object,
                              const std::string& path, double azimuth_degrees = 30);

}  // namespace stacom::pipeline
