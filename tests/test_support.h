// tests/test_support.h — helpers shared by the test suites: where data lives, seeded random
// tensors, tolerance checks that report the worst element.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "kernels/tensor.h"

namespace stacom::test {

std::string fixture_path(const std::string& name);  // tests/fixtures/<name>
// ../shared/data/<rel>, or nullopt (and a printed skip message) when the folder is absent.
std::optional<std::string> shared_data(const std::string& rel);
std::string binary_dir();
// A fresh empty temporary directory under the build tree, unique per call.
std::string temp_dir(const std::string& tag);

// Uniform values in [lo, hi) from a seeded generator (std::mt19937_64).
Tensor random_tensor(const Shape& shape, uint64_t seed, float lo = -1.f, float hi = 1.f);
std::vector<double> random_doubles(size_t n, uint64_t seed, double lo = -1.0, double hi = 1.0);

struct DiffReport {
  double max_abs_diff = 0;  // max |a - b|
  double max_abs_ref = 0;   // max |b|
  int64_t worst_index = -1;
  double relative() const { return max_abs_ref > 0 ? max_abs_diff / max_abs_ref : max_abs_diff; }
  std::string str() const;
};
DiffReport compare(const float* a, const float* ref, int64_t n);
DiffReport compare(const double* a, const double* ref, int64_t n);
DiffReport compare(const Tensor& a, const Tensor& ref);  // shapes must match

}  // namespace stacom::test
