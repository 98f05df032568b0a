// tests/sampling/fixture_arrays.h — reads a fixture array of any rank (e.g. the 5-D (1, T, 2, 2, 3) contact
// points) into a Tensor of a given ≤4-D shape with the same element count, and checks a result against one.
#pragma once
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "kernels/tensor.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

namespace stacom::test {

inline Tensor read_as(const wf::NpzReader& z, const std::string& key, const Shape& shape) {
  const std::vector<float> values = z.read(key).to_float32();
  const std::string message = key + " does not hold " + shape.str();
  REQUIRE_MESSAGE(static_cast<int64_t>(values.size()) == shape.numel(), message);
  Tensor t(shape);
  for (size_t i = 0; i < values.size(); ++i) t.data()[i] = values[i];
  return t;
}

// CHECKs max|ours − ref| ≤ tolerance·max|ref| (shapes must match) and prints the worst element either way.
inline void check_close(const Tensor& ours, const Tensor& ref, double tolerance, const std::string& what) {
  const DiffReport d = compare(ours, ref);
  const std::string report = what + ": " + d.str();
  CHECK_MESSAGE(d.max_abs_diff <= tolerance * d.max_abs_ref, report);
  MESSAGE(report);
}

}  // namespace stacom::test
