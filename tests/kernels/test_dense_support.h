// tests/kernels/test_dense_support.h — helpers for the dense op tests (test_linear.cpp, test_matmul.cpp,
// test_elementwise.cpp, ...): fixture loading, the required parity tolerances, the 1-vs-2-threads bitwise check,
// and (from tests/gradient_check.h) the central-difference gradient check in double.
#pragma once

#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "kernels/tape.h"
#include "kernels/tensor.h"
#include "tests/gradient_check.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

namespace stacom::test {

// The parity tolerances for C++ vs PyTorch (float32): forward max|diff| ≤ 1e-5·max|ref|,
// input gradients ≤ 1e-4·max|ref|.
constexpr double kForwardTol = 1e-5;
constexpr double kGradTol = 1e-4;

inline wf::NpzReader open_kernel_fixture(const std::string& name) {
  return wf::NpzReader(fixture_path("kernels/" + name + ".npz"));
}
inline Tensor fixture_tensor(const wf::NpzReader& z, const std::string& key) {
  return z.read(key).to_tensor(z.path(), key);
}
inline std::vector<int64_t> fixture_ints(const wf::NpzReader& z, const std::string& key) {
  return z.read(key).to_int64(z.path(), key);
}

// CHECKs got against ref with tol·max|ref| and reports the worst element.
inline void check_close(const Tensor& got, const Tensor& ref, double tol, const std::string& what) {
  INFO(what << ": got shape " << got.shape().str() << ", expected " << ref.shape().str());
  REQUIRE(got.shape() == ref.shape());
  const DiffReport d = compare(got, ref);
  INFO(what << ": " << d.str() << " (tolerance " << tol << "·max|ref|)");
  CHECK(d.max_abs_diff <= tol * d.max_abs_ref);
}

// Runs `run` (which writes its outputs into out) with 1 and then 2 OpenMP threads and CHECKs that the
// outputs are identical bit for bit.
inline void check_threads_bitwise(const std::function<void(std::vector<float>& out)>& run, const std::string& what) {
  const int saved = omp_get_max_threads();
  std::vector<float> one, two;
  omp_set_num_threads(1);
  run(one);
  omp_set_num_threads(2);
  run(two);
  omp_set_num_threads(saved);
  INFO(what);
  REQUIRE(one.size() == two.size());
  CHECK(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)) == 0);
}

inline std::vector<double> to_double(const Tensor& t) {
  const Tensor c = t.contiguous();
  return std::vector<double>(c.data(), c.data() + c.numel());
}
inline std::vector<float> to_vector(const Tensor& t) {
  const Tensor c = t.contiguous();
  return std::vector<float>(c.data(), c.data() + c.numel());
}

// Values spread over several orders of magnitude up to ±1e4 (for optimised-vs-reference checks).
inline Tensor wide_range_tensor(const Shape& shape, uint64_t seed) {
  Tensor t = random_tensor(shape, seed, -1.f, 1.f);
  Tensor e = random_tensor(shape, seed + 7, -2.f, 4.f);  // exponent: 1e-2 .. 1e4
  for (int64_t i = 0; i < t.numel(); ++i) t.data()[i] *= std::pow(10.f, e.data()[i]);
  return t;
}

}  // namespace stacom::test
