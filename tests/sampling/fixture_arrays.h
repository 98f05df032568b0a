// tests/sampling/fixture_arrays.h — reads a fixture array of any rank (e.g. the 5-D (1, T, 2, 2, 3) contact
// points) into a Tensor of a given ≤4-D shape with the same element count.
#pragma once
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "kernels/tensor.h"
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

}  // namespace stacom::test
