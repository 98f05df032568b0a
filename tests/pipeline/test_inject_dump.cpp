// tests/pipeline/test_inject_dump.cpp — `--inject` reading (shapes, unknown keys, probe) and `--dump` writing with
// the keys of docs/ARCHITECTURE.md §3.
#include <doctest/doctest.h>

#include "engine/pipeline/inject_dump.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::pipeline;

TEST_CASE("inject: known keys are read with their shapes, bad ones are rejected by name") {
  const std::string dir = test::temp_dir("sampling_inject");
  const Tensor x0 = test::random_tensor({2, 4, 2, 235}, 1), sp = test::random_tensor({16, 3}, 2);
  const float t = 0.25f;
  wf::write_npz(dir + "/in.npz", {{"x0", wf::NpyArray::from_tensor(x0)},
                                  {"surface_points", wf::NpyArray::from_tensor(sp)},
                                  {"probe_x", wf::NpyArray::from_tensor(test::random_tensor({4, 2, 235}, 3))},
                                  {"probe_t", wf::NpyArray::from_float32(&t, {})}});
  const Injection in = read_injection(dir + "/in.npz");
  CHECK(test::compare(in.x0, x0).max_abs_diff == 0.0);
  CHECK(in.surface_points.shape() == Shape({16, 3}));
  CHECK(in.surface_normals.empty());
  CHECK(in.has_probe_t);
  CHECK(in.probe_t == 0.25f);
  wf::write_npz(dir + "/bad_shape.npz", {{"x0", wf::NpyArray::from_tensor(test::random_tensor({4, 2, 234}, 1))}});
  CHECK_THROWS_AS(read_injection(dir + "/bad_shape.npz"), wf::FormatError);
  wf::write_npz(dir + "/typo.npz", {{"x_0", wf::NpyArray::from_tensor(x0)}});
  CHECK_THROWS_AS(read_injection(dir + "/typo.npz"), wf::FormatError);
  wf::write_npz(dir + "/probe.npz", {{"probe_x", wf::NpyArray::from_tensor(test::random_tensor({4, 2, 235}, 3))}});
  CHECK_THROWS_AS(read_injection(dir + "/probe.npz"), wf::FormatError);
  CHECK_THROWS(read_injection(dir + "/missing.npz"));
}

TEST_CASE("dump: steps are stacked and empty members are left out") {
  const std::string dir = test::temp_dir("sampling_dump");
  Dump d;
  d.out = test::random_tensor({1, 4, 2, 235}, 5);
  for (int k = 0; k < 3; ++k) d.x_steps.push_back(test::random_tensor({1, 4, 2, 235}, 10 + k));
  write_dump(dir + "/dump.npz", d);
  const wf::NpzReader z(dir + "/dump.npz");
  CHECK(z.has("out"));
  CHECK_FALSE(z.has("cond"));
  CHECK_FALSE(z.has("v_steps"));
  const wf::NpyArray xs = z.read("x_steps");
  CHECK(xs.shape == std::vector<int64_t>{3, 1, 4, 2, 235});
  const std::vector<float> v = xs.to_float32();
  CHECK(v[2 * 4 * 2 * 235 + 17] == d.x_steps[2].data()[17]);
}
