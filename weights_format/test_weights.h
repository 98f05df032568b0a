// weights_format/test_weights.h — the deterministic test-weight generator of SPEC.md ("Test
// weights"): value = f(seed, tensor name, flat index), identical bit for bit to
// tools/reference/test_weights.py. Used for small seeded models (tests, the embedded default until
// trained models exist) so that no weights need committing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/tensor.h"
#include "weights_format/npy.h"

namespace stacom::wf {

uint64_t fnv1a64(const std::string& bytes);  // FNV-1a 64 of the UTF-8 bytes
uint64_t splitmix64(uint64_t x);             // one splitmix64 step (Steele, Lea, Flood 2014; Vigna's constants)

struct TestWeightScale {
  float offset = 0.f;
  float scale = 0.1f;
};
// rank ≥ 2 → (0, 1/sqrt(prod(shape[1:]))); rank 1 named "...weight" (a LayerNorm γ) → (1, 0.1);
// anything else (biases, other rank 1 and 0) → (0, 0.1).
TestWeightScale test_weight_scale(const std::string& name, const std::vector<int64_t>& shape);

// Element `index` (flat C order) of the test tensor `name` for `seed`.
float test_weight_value(uint64_t seed, uint64_t name_hash, uint64_t index, TestWeightScale s);

// The whole tensor: (shape) float32 values, in C order.
std::vector<float> test_weight_values(uint64_t seed, const std::string& name, const std::vector<int64_t>& shape);
NpyArray test_weight_array(uint64_t seed, const std::string& name, const std::vector<int64_t>& shape);
Tensor test_weight_tensor(uint64_t seed, const std::string& name, const Shape& shape);

}  // namespace stacom::wf
