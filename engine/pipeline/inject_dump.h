// engine/pipeline/inject_dump.h — the `--inject FILE` / `--dump FILE` .npz files of docs/ARCHITECTURE.md §3: every random or
// sampled input can be given from a file, and the intermediate results can be written out, so that parity can be
// tested against any reference. All keys are optional on input; arrays are float32.
//
// Inject keys (S samples, T frames, P = 2, N surface samples):
//   x0 (S,T,P,235) normalised noise, surface_points (N,3), surface_normals (N,3) object frame, bps (1024,)
//   (or bps_contact / bps_motion), contact_points (T,P,2,3), contact_valid (T,P,2), affordance (N,),
//   probe_x (T,P,235) with probe_t ().
// Dump keys: contact_points, contact_logits (T,P,2), cond (T,256), obj_tokens (T,512), x_steps (K+1,S,T,P,235),
//   v_steps (K,S,T,P,235) normalised, probe_velocity (T,P,235), out (S,T,P,235) de-normalised.
#pragma once
#include <string>
#include <vector>

#include "kernels/tensor.h"

namespace stacom::pipeline {

struct Injection {
  Tensor x0, surface_points, surface_normals, bps, bps_contact, bps_motion, contact_points, contact_valid, affordance,
      probe_x;
  bool has_probe_t = false;
  float probe_t = 0.f;
};
// Reads and validates shapes (ranks and the fixed dims; cross-consistency such as N or T is the caller's).
// Unknown keys are an error naming the key (a typo must not silently fall back to sampling). Throws
// wf::FormatError.
Injection read_injection(const std::string& path);

struct Dump {
  Tensor contact_points, contact_logits, cond, obj_tokens, probe_velocity, out;
  std::vector<Tensor> x_steps;  // K+1 of (S,T,P,235)
  std::vector<Tensor> v_steps;  // K of (S,T,P,235)
};
// Writes the non-empty members (x_steps / v_steps stacked into 5-D arrays), atomically.
void write_dump(const std::string& path, const Dump& dump);

}  // namespace stacom::pipeline
