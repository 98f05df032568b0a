// tests/weights_format/test_test_weights.cpp — the C++ test-weight generator against the fixture
// written by its NumPy twin (tools/reference/test_weights.py): bit-identical, every seed and tensor.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

#include "tests/test_support.h"
#include "weights_format/npy.h"
#include "weights_format/test_weights.h"

using namespace stacom;
using namespace stacom::wf;

TEST_CASE("FNV-1a 64 and splitmix64 reference values") {
  // FNV-1a 64 of "" is the offset basis; of "a" it is 0xaf63dc4c8601ec8c (Fowler/Noll/Vo test vectors).
  CHECK(fnv1a64("") == 0xcbf29ce484222325ull);
  CHECK(fnv1a64("a") == 0xaf63dc4c8601ec8cull);
  CHECK(fnv1a64("foobar") == 0x85944171f73967e8ull);
  // splitmix64 seeded with 0: first output 0xe220a8397b1dcdaf (Vigna's splitmix64.c).
  CHECK(splitmix64(0) == 0xe220a8397b1dcdafull);
}

TEST_CASE("test-weight scales follow the name/shape rule") {
  CHECK(test_weight_scale("blocks.0.linear1.weight", {8, 16}).scale == float(1.0 / std::sqrt(16.0)));
  CHECK(test_weight_scale("conv.weight", {3, 5, 7}).scale == float(1.0 / std::sqrt(35.0)));
  CHECK(test_weight_scale("conv.weight", {3, 5, 7}).offset == 0.f);
  CHECK(test_weight_scale("norm.weight", {7}).offset == 1.f);
  CHECK(test_weight_scale("norm.weight", {7}).scale == 0.1f);
  CHECK(test_weight_scale("norm.bias", {7}).offset == 0.f);
  CHECK(test_weight_scale("gain_weight", {}).offset == 0.f);  // rank 0 is never a LayerNorm γ
}

TEST_CASE("C++ generator equals the NumPy generator bit for bit") {
  const NpzReader fixture(test::fixture_path("weights_format/test_weights.npz"));
  const std::vector<std::string> keys = fixture.keys();
  REQUIRE(keys.size() == 28);  // 4 seeds × 7 tensors (test_weights.py FIXTURE_*)
  for (const std::string& key : keys) {
    CAPTURE(key);
    const size_t bar = key.find('|');
    REQUIRE(bar != std::string::npos);
    const uint64_t seed = std::stoull(key.substr(0, bar));
    const std::string name = key.substr(bar + 1);
    const NpyArray expected = fixture.read(key);
    REQUIRE(expected.dtype == DType::f32);
    const NpyArray got = test_weight_array(seed, name, expected.shape);
    CHECK(got.shape == expected.shape);
    CHECK(got.bytes == expected.bytes);  // bitwise
  }
  // The fixture holds the 2^64 - 1 seed and the non-ASCII name, so wrap-around and UTF-8 are covered.
  CHECK(fixture.has("18446744073709551615|héllo.wörld"));
}

TEST_CASE("test weights: values in range, seeds and names decorrelate") {
  const std::vector<float> a = test_weight_values(1, "x.weight", {64, 16});
  const std::vector<float> b = test_weight_values(2, "x.weight", {64, 16});
  const std::vector<float> c = test_weight_values(1, "y.weight", {64, 16});
  int same_ab = 0, same_ac = 0;
  double mean = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    CHECK(std::fabs(a[i]) <= 0.25f);
    same_ab += a[i] == b[i];
    same_ac += a[i] == c[i];
    mean += a[i];
  }
  CHECK(same_ab < 5);
  CHECK(same_ac < 5);
  CHECK(std::fabs(mean / double(a.size())) < 0.02);  // uniform on [-0.25, 0.25): sd of the mean ≈ 0.0045
  const Tensor t = test_weight_tensor(1, "x.weight", Shape({64, 16}));
  CHECK(std::memcmp(t.data(), a.data(), a.size() * 4) == 0);
}
