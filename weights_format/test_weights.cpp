// weights_format/test_weights.cpp — the deterministic test-weight generator (SPEC.md, "Test weights").
//
// Floating point: every step is one IEEE float32 operation written as its own statement, so no
// compiler may fuse the multiply and the add (GCC in ISO C++ mode uses -ffp-contract=off; clang
// contracts only within one expression); the NumPy twin performs the same float32 operations.
#include "weights_format/test_weights.h"

#include <cmath>
#include <stdexcept>

namespace stacom::wf {

namespace {
constexpr uint64_t kFnvOffset = 0xcbf29ce484222325ull;
constexpr uint64_t kFnvPrime = 0x100000001b3ull;
constexpr uint64_t kGolden = 0x9E3779B97F4A7C15ull;     // 2^64 / golden ratio, splitmix64's increment
constexpr uint64_t kIndexMult = 0xD1B54A32D192ED03ull;  // odd multiplier spreading the element index
}  // namespace

uint64_t fnv1a64(const std::string& bytes) {
  uint64_t h = kFnvOffset;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= kFnvPrime;  // unsigned arithmetic wraps mod 2^64, as the definition requires
  }
  return h;
}

uint64_t splitmix64(uint64_t x) {
  x += kGolden;
  uint64_t z = x;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

TestWeightScale test_weight_scale(const std::string& name, const std::vector<int64_t>& shape) {
  if (shape.size() >= 2) {
    double fan_in = 1.0;
    for (size_t i = 1; i < shape.size(); ++i) fan_in *= double(shape[i]);
    // 1/sqrt in double, then one rounding to float32 (SPEC.md). A zero fan-in (empty tensor) has no elements.
    return {0.f, fan_in > 0 ? float(1.0 / std::sqrt(fan_in)) : 0.f};
  }
  const bool ends_with_weight = name.size() >= 6 && name.compare(name.size() - 6, 6, "weight") == 0;
  if (shape.size() == 1 && ends_with_weight) return {1.f, 0.1f};
  return {0.f, 0.1f};
}

float test_weight_value(uint64_t seed, uint64_t name_hash, uint64_t index, TestWeightScale s) {
  const uint64_t z = splitmix64((seed * kGolden) ^ name_hash ^ (index * kIndexMult));
  const float u = float(z >> 40) * 0x1p-24f;  // 24-bit integer times 2^-24: exact, in [0, 1)
  const float twice = 2.f * u;                // exact
  const float centred = twice - 1.f;          // exact: in [-1, 1)
  const float scaled = s.scale * centred;     // rounded once
  return s.offset + scaled;                   // rounded once
}

std::vector<float> test_weight_values(uint64_t seed, const std::string& name, const std::vector<int64_t>& shape) {
  uint64_t n = 1;
  for (int64_t d : shape) {
    if (d < 0 || __builtin_mul_overflow(n, uint64_t(d), &n) || n > (uint64_t(1) << 40))
      throw std::invalid_argument("test_weight_values: bad shape for '" + name + "'");
  }
  const TestWeightScale s = test_weight_scale(name, shape);
  const uint64_t h = fnv1a64(name);
  std::vector<float> v(n);  // v: (prod(shape),) C order
  for (uint64_t i = 0; i < n; ++i) v[i] = test_weight_value(seed, h, i, s);
  return v;
}

NpyArray test_weight_array(uint64_t seed, const std::string& name, const std::vector<int64_t>& shape) {
  const std::vector<float> v = test_weight_values(seed, name, shape);
  return NpyArray::from_float32(v.data(), shape);
}

Tensor test_weight_tensor(uint64_t seed, const std::string& name, const Shape& shape) {
  const std::vector<int64_t> dims(shape.d.begin(), shape.d.begin() + shape.nd);
  const std::vector<float> v = test_weight_values(seed, name, dims);
  Tensor t(shape);
  for (size_t i = 0; i < v.size(); ++i) t.data()[i] = v[i];
  return t;
}

}  // namespace stacom::wf
