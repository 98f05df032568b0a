// engine/pipeline/pipeline.h — pieces of the generation pipeline behind engine/stacom.h that the API's two
// source files share (pipeline.cpp: loading and generating; outputs.cpp: the three output files) and that the
// tests use directly.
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
inline constexpr uint64_t kDefaultWeightsSeed = 1;            // the embedded default's random weights

// Decoded people → motion arrays: out (S, T, 2, 235) de-normalised → fills motion's global_orient, body_pose,
// betas (mean over the valid frames), transl and joints (the body model's 55 joints with those mean betas),
// and rotations (S, P, T, 22, 9).
void decode_motion(const body::BodyModel& body, const Tensor& out, const std::vector<uint8_t>& frame_valid,
                   output::MotionFile& motion, std::vector<float>& rotations);

// Writes the three files (see Engine::write_outputs).
void write_generation_outputs(const body::BodyModel& body, const Generation& generation, const ObjectInput& object,
                              const std::string& folder);

}  // namespace stacom::pipeline
