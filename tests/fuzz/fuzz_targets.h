// tests/fuzz/fuzz_targets.h — the fuzz entry points of the input readers besides the weights readers
// (fuzz_weights.h). Each takes the bytes of one input file and returns 1 when the reader accepted it, 0
// when it refused it with its normal error (wf::FormatError or InputError, one line naming the file);
// anything else (a crash, a sanitizer report, another exception, a broken invariant of the result) escapes
// or aborts. The libFuzzer binaries call one of them from fuzz_main.cpp, the replay (fuzz_replay.cpp) any.
#pragma once

#include <cstddef>
#include <cstdint>

namespace stacom::fuzz {

int run_obj_input(const uint8_t* data, size_t size);         // geometry::parse_obj
int run_gltf_input(const uint8_t* data, size_t size);        // geometry::load_mesh of a .gltf
int run_glb_input(const uint8_t* data, size_t size);         // geometry::load_mesh of a .glb
int run_trajectory_input(const uint8_t* data, size_t size);  // geometry::load_trajectory, as .npy and as .npz
int run_contacts_input(const uint8_t* data, size_t size);    // the gt_contact.npz reader
int run_affordance_input(const uint8_t* data, size_t size);  // the affordance .npz reader
int run_body_input(const uint8_t* data, size_t size);        // body::load_body_model

}  // namespace stacom::fuzz
