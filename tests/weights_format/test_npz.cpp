// tests/weights_format/test_npz.cpp — .npz archives: files written by NumPy (stored and deflate,
// with the ZIP64 extra fields NumPy's savez writes), our writer's round trips (stored, deflate,
// forced ZIP64), and the real archives of ../shared/data.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "tests/test_support.h"
#include "tests/weights_format/wf_test_util.h"
#include "weights_format/file_io.h"
#include "weights_format/npy.h"

using namespace stacom;
using namespace stacom::wf;

namespace {

void check_formula(const NpyArray& a, DType dtype, const std::vector<int64_t>& shape) {
  CHECK(a.dtype == dtype);
  CHECK(a.shape == shape);
  const std::vector<double> v = a.to_float64();
  int64_t bad = 0;
  for (int64_t i = 0; i < a.numel(); ++i) bad += v[size_t(i)] != testutil::fixture_value(dtype, i);
  CHECK_MESSAGE(bad == 0, bad << " elements differ from the fixture formula");
}

std::map<std::string, NpyArray> sample_arrays() {
  std::map<std::string, NpyArray> m;
  std::vector<float> f(1000);
  for (size_t i = 0; i < f.size(); ++i) f[i] = float(testutil::fixture_value(DType::f32, int64_t(i)));
  m["blocks.0.weight"] = NpyArray::from_float32(f.data(), {40, 25});
  const int64_t ints[4] = {1, -2, 3, -4};
  m["index"] = NpyArray::from_int64(ints, {2, 2});
  const uint8_t text[5] = {'h', 'e', 'l', 'l', 'o'};
  m["manifest.json"] = NpyArray::from_uint8(text, {5});
  m["scalar"] = NpyArray::from_float32(f.data(), {});
  return m;
}

}  // namespace

TEST_CASE("npz written by NumPy: np.savez (stored) and np.savez_compressed (deflate)") {
  const NpzReader stored(test::fixture_path("weights_format/stored.npz"));
  std::vector<std::string> keys = stored.keys();
  std::sort(keys.begin(), keys.end());
  CHECK(keys == std::vector<std::string>{"alpha", "beta", "gamma"});
  check_formula(stored.read("alpha"), DType::f32, {4, 4});
  check_formula(stored.read("beta"), DType::i64, {5});
  check_formula(stored.read("gamma"), DType::u8, {10});
  const NpzReader deflated(test::fixture_path("weights_format/deflate.npz"));
  CHECK(deflated.has("alpha"));
  CHECK(!deflated.has("alpha.npy"));
  check_formula(deflated.read("alpha"), DType::f32, {64, 33});
  check_formula(deflated.read("beta"), DType::f16, {9});
  testutil::require_format_error([&] { deflated.read("nope"); }, "deflate.npz", "nope");
}

TEST_CASE("npz with a pickled object array (like SMPL-X's): numeric keys read, the object key refused clearly") {
  const std::string path = test::fixture_path("weights_format/pickled.npz");
  const NpzReader r(path);
  CHECK(r.has("joint2num"));
  check_formula(r.read("numbers"), DType::f32, {6});
  testutil::require_format_error([&] { r.read("joint2num"); }, "pickled.npz:joint2num.npy", "header.descr");
}

TEST_CASE("npz round trips: stored, deflate, forced ZIP64, file and memory") {
  const std::map<std::string, NpyArray> arrays = sample_arrays();
  const std::string dir = test::temp_dir("npz_roundtrip");
  for (bool compress : {false, true}) {
    for (bool zip64 : {false, true}) {
      CAPTURE(compress);
      CAPTURE(zip64);
      const std::vector<uint8_t> bytes = serialize_npz(arrays, compress, zip64);
      const NpzReader r = open_npz_memory(bytes, "memory.npz");
      CHECK(r.keys().size() == arrays.size());
      for (const auto& [key, a] : arrays) {
        const NpyArray b = r.read(key);
        CHECK(b.dtype == a.dtype);
        CHECK(b.shape == a.shape);
        CHECK(b.bytes == a.bytes);
        CHECK(r.entry_size(key) == serialize_npy(a).size());
      }
    }
    const std::string path = dir + (compress ? "/c.npz" : "/s.npz");
    write_npz(path, arrays, compress);
    const NpzReader r(path);
    CHECK(r.read("blocks.0.weight").bytes == arrays.at("blocks.0.weight").bytes);
  }
  // Deflate really compresses the repetitive formula data.
  CHECK(serialize_npz(arrays, true).size() < serialize_npz(arrays, false).size() / 2);
  // Only the two archives, no temporaries.
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) n += e.path().extension() == ".npz" ? 0 : 1;
  CHECK(n == 0);
}

TEST_CASE("npz writer is reproducible (fixed timestamps)") {
  const auto arrays = sample_arrays();
  CHECK(serialize_npz(arrays, true) == serialize_npz(arrays, true));
}

TEST_CASE("real data: gt_contact.npz and affordance.npz") {
  const auto p = test::shared_data("stacom_test01/gt_contact.npz");
  if (!p) return;
  const NpzReader r(*p);
  const NpyArray points = r.read("points");
  const NpyArray valid = r.read("valid");
  CHECK(points.dtype == DType::f32);
  CHECK(points.shape == std::vector<int64_t>{156, 2, 2, 3});
  CHECK(valid.shape == std::vector<int64_t>{156, 2, 2});
  int64_t ones = 0, others = 0;
  for (float v : valid.to_float32()) {
    ones += v == 1.f;
    others += v != 0.f && v != 1.f;
  }
  CHECK(others == 0);
  CHECK(ones > 0);
  // Contacts span frames 48-117 (person 0): frame 0 has none (README of the data).
  const Tensor vt = valid.to_tensor(*p, "valid");
  CHECK(vt.at(0, 0, 0) == 0.f);
  if (const auto q = test::shared_data("stacom_test01/affordance.npz")) {
    const NpzReader a(*q);
    const NpyArray s = a.read("sampled_scores");
    CHECK(s.shape == std::vector<int64_t>{1024});
    for (float v : s.to_float32()) CHECK(std::isfinite(v));
  }
}
