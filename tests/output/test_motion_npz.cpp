// tests/output/test_motion_npz.cpp — motion.npz: round trip, a file written by NumPy, every malformed-file
// error (missing key, shape, dtype, NaN, 0/1 values, metadata), and invalid input never written.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "engine/output/motion_npz.h"
#include "tests/test_support.h"
#include "weights_format/npy.h"

using namespace stacom;

namespace {

output::MotionFile random_motion(int64_t S, int64_t T, uint64_t seed) {
  auto m = output::MotionFile::zeros(S, T);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  for (auto* v : {&m.global_orient, &m.body_pose, &m.betas, &m.transl, &m.joints, &m.object_poses, &m.contact_points})
    for (float& x : *v) x = u(rng);
  for (float& x : m.contact_valid) x = u(rng) > 0 ? 1.f : 0.f;
  for (size_t t = 0; t < m.valid.size(); ++t) m.valid[t] = t + 2 < m.valid.size() ? 1 : 0;  // two padded frames
  m.meta_json = output::make_motion_meta({42, 10, "paper", {{"source", "test weights"}, {"seed", 3}}, std::nullopt});
  return m;
}

// The good file's arrays, to be altered one at a time.
std::map<std::string, wf::NpyArray> load_all(const std::string& path) {
  wf::NpzReader npz(path);
  std::map<std::string, wf::NpyArray> out;
  for (const auto& k : npz.keys()) out[k] = npz.read(k);
  return out;
}

}  // namespace

TEST_CASE("motion.npz round trip keeps every array bit for bit") {
  const std::string dir = test::temp_dir("motion_roundtrip");
  const auto m = random_motion(3, 17, 1);
  const std::string path = dir + "/motion.npz";
  output::write_motion_npz(path, m);
  const auto back = output::read_motion_npz(path);
  CHECK(back.samples == 3);
  CHECK(back.frames == 17);
  CHECK(back.global_orient == m.global_orient);
  CHECK(back.body_pose == m.body_pose);
  CHECK(back.betas == m.betas);
  CHECK(back.transl == m.transl);
  CHECK(back.joints == m.joints);
  CHECK(back.valid == m.valid);
  CHECK(back.object_poses == m.object_poses);
  CHECK(back.contact_points == m.contact_points);
  CHECK(back.contact_valid == m.contact_valid);
  CHECK(back.meta_json == m.meta_json);
  const auto meta = nlohmann::json::parse(back.meta_json);
  CHECK(meta["seed"] == 42);
  CHECK(meta["steps"] == 10);
  CHECK(meta["mode"] == "paper");
  CHECK(meta["weights_provenance"]["seed"] == 3);  // the provenance object, not a string of it
  CHECK(meta.contains("stacom_version"));

  // The layout on disk: the keys and shapes of docs/ARCHITECTURE.md §5b, in the documented dtypes.
  wf::NpzReader npz(path);
  CHECK(npz.read("body_pose").shape == std::vector<int64_t>{3, 2, 17, 21, 3});
  CHECK(npz.read("joints").shape == std::vector<int64_t>{3, 2, 17, 55, 3});
  CHECK(npz.read("contact_points").shape == std::vector<int64_t>{3, 17, 2, 2, 3});
  CHECK(npz.read("contact_valid").shape == std::vector<int64_t>{3, 17, 2, 2});
  CHECK(npz.read("betas").shape == std::vector<int64_t>{3, 2, 10});
  CHECK(npz.read("valid").dtype == wf::DType::u8);
  CHECK(npz.read("meta").dtype == wf::DType::u8);
  CHECK(npz.read("object_poses").dtype == wf::DType::f32);
  CHECK(npz.keys().size() == 10);
}

TEST_CASE("motion.npz written by NumPy's np.savez reads back with the fixture's values") {
  const auto m = output::read_motion_npz(test::fixture_path("output/motion_numpy.npz"));
  CHECK(m.samples == 1);
  CHECK(m.frames == 3);
  // Element i of the k-th float array is ((7 i + k) mod 101)/50 − 1 (make_motion_fixture.py).
  const std::vector<const std::vector<float>*> arrays = {&m.global_orient, &m.body_pose, &m.betas,
                                                         &m.transl,        &m.joints,    &m.contact_points};
  for (size_t k = 0; k < arrays.size(); ++k) {
    const auto& a = *arrays[k];
    int wrong = 0;
    for (size_t i = 0; i < a.size(); ++i) wrong += a[i] != float(double((i * 7 + k) % 101) / 50.0 - 1.0);
    INFO("array " << k);
    CHECK(wrong == 0);
  }
  CHECK(m.valid == std::vector<uint8_t>{1, 1, 0});  // stored as bool
  for (int64_t t = 0; t < 3; ++t) {
    CHECK(m.object_poses[size_t(t) * 16 + 3] == float(t));
    CHECK(m.object_poses[size_t(t) * 16 + 7] == 1.f);
    CHECK(m.object_poses[size_t(t) * 16 + 0] == 1.f);
  }
  for (size_t i = 0; i < m.contact_valid.size(); ++i) CHECK(m.contact_valid[i] == (i % 3 == 0 ? 1.f : 0.f));
  CHECK(nlohmann::json::parse(m.meta_json)["note"] == "written by NumPy");
}

TEST_CASE("malformed motion.npz files: each gives a clear error naming the key") {
  const std::string dir = test::temp_dir("motion_bad");
  const std::string good = dir + "/good.npz";
  output::write_motion_npz(good, random_motion(2, 5, 2));
  const auto arrays = load_all(good);
  int case_index = 0;
  auto expect = [&](std::map<std::string, wf::NpyArray> altered, const std::string& key, const std::string& fragment) {
    const std::string path = dir + "/bad" + std::to_string(case_index++) + ".npz";
    wf::write_npz(path, altered);
    INFO("key " << key << ", expected error containing: " << fragment);
    try {
      output::read_motion_npz(path);
      FAIL("no error");
    } catch (const wf::FormatError& e) {
      CHECK(e.field() == key);
      CHECK(std::string(e.what()).find(fragment) != std::string::npos);
      CHECK(std::string(e.what()).find(path) != std::string::npos);
    }
  };
  for (const char* key : {"global_orient", "body_pose", "betas", "transl", "joints", "valid", "object_poses",
                          "contact_points", "contact_valid", "meta"}) {
    auto a = arrays;
    a.erase(key);
    expect(a, key, "missing");
  }
  auto with = [&](const std::string& key, wf::NpyArray value) {
    auto a = arrays;
    a[key] = std::move(value);
    return a;
  };
  const std::vector<float> zeros(2 * 2 * 5 * 55 * 3 + 100, 0.f);
  // Shapes.
  expect(with("global_orient", wf::NpyArray::from_float32(zeros.data(), {2, 3, 5, 3})), "global_orient",
         "expected (S, 2, T, 3)");
  expect(with("global_orient", wf::NpyArray::from_float32(zeros.data(), {2, 2, 5})), "global_orient", "got (2, 2, 5)");
  expect(with("global_orient", wf::NpyArray::from_float32(zeros.data(), {0, 2, 5, 3})), "global_orient", "S ≥ 1");
  expect(with("body_pose", wf::NpyArray::from_float32(zeros.data(), {2, 2, 5, 22, 3})), "body_pose",
         "expected (2, 2, 5, 21, 3)");
  expect(with("betas", wf::NpyArray::from_float32(zeros.data(), {2, 2, 16})), "betas", "expected (2, 2, 10)");
  expect(with("transl", wf::NpyArray::from_float32(zeros.data(), {1, 2, 5, 3})), "transl", "for S = 2, T = 5");
  expect(with("joints", wf::NpyArray::from_float32(zeros.data(), {2, 2, 5, 24, 3})), "joints", "got (2, 2, 5, 24, 3)");
  expect(with("object_poses", wf::NpyArray::from_float32(zeros.data(), {6, 4, 4})), "object_poses",
         "expected (5, 4, 4)");
  expect(with("contact_points", wf::NpyArray::from_float32(zeros.data(), {2, 5, 2, 3})), "contact_points",
         "expected (2, 5, 2, 2, 3)");
  expect(with("contact_valid", wf::NpyArray::from_float32(zeros.data(), {2, 2, 5, 2})), "contact_valid",
         "expected (2, 5, 2, 2)");
  const std::vector<uint8_t> ones(8, 1);
  expect(with("valid", wf::NpyArray::from_uint8(ones.data(), {4})), "valid", "expected (5,)");
  // Dtypes.
  const std::vector<int64_t> ints(2 * 2 * 5 * 3, 0);
  expect(with("transl", wf::NpyArray::from_int64(ints.data(), {2, 2, 5, 3})), "transl", "expected float32");
  expect(with("valid", wf::NpyArray::from_float32(zeros.data(), {5})), "valid", "expected uint8");
  expect(with("meta", wf::NpyArray::from_float32(zeros.data(), {4})), "meta", "expected (N,) uint8");
  // Values.
  {
    auto a = arrays;
    std::vector<float> v = a["joints"].to_float32();
    v[17] = NAN;
    a["joints"] = wf::NpyArray::from_float32(v.data(), a["joints"].shape);
    expect(a, "joints", "element 17 is NaN");
  }
  {
    auto a = arrays;
    std::vector<float> v = a["object_poses"].to_float32();
    v[3] = INFINITY;
    a["object_poses"] = wf::NpyArray::from_float32(v.data(), a["object_poses"].shape);
    expect(a, "object_poses", "NaN or infinite");
  }
  {
    auto a = arrays;
    std::vector<float> v = a["contact_valid"].to_float32();
    v[6] = 0.5f;
    a["contact_valid"] = wf::NpyArray::from_float32(v.data(), a["contact_valid"].shape);
    expect(a, "contact_valid", "element 6 is 0.5");
  }
  {
    const std::vector<uint8_t> v = {1, 1, 2, 1, 1};
    expect(with("valid", wf::NpyArray::from_uint8(v.data(), {5})), "valid", "element 2 is 2");
  }
  {
    const std::string text = "{\"seed\": 1,";  // truncated JSON
    expect(
        with("meta", wf::NpyArray::from_uint8(reinterpret_cast<const uint8_t*>(text.data()), {int64_t(text.size())})),
        "meta", "not valid UTF-8 JSON");
    const std::string array = "[1, 2]";
    expect(
        with("meta", wf::NpyArray::from_uint8(reinterpret_cast<const uint8_t*>(array.data()), {int64_t(array.size())})),
        "meta", "expected a JSON object, got array");
    const std::string bad_utf8 = "{\"mode\": \"\xff\xfe\"}";
    expect(with("meta", wf::NpyArray::from_uint8(reinterpret_cast<const uint8_t*>(bad_utf8.data()),
                                                 {int64_t(bad_utf8.size())})),
           "meta", "not valid UTF-8 JSON");
  }
  // Extra keys are ignored (forward compatibility), float64 is widened.
  {
    auto a = arrays;
    a["extra"] = wf::NpyArray::from_uint8(ones.data(), {2});
    const auto betas = a["betas"].to_float64();
    a["betas"] = wf::NpyArray::from_raw(wf::DType::f64, a["betas"].shape, betas.data());
    const std::string path = dir + "/extra.npz";
    wf::write_npz(path, a);
    const auto m = output::read_motion_npz(path);
    CHECK(m.betas == arrays.at("betas").to_float32());
  }
}

TEST_CASE("a file that is not an npz, or absent, fails with a FormatError") {
  const std::string dir = test::temp_dir("motion_notzip");
  const std::string path = dir + "/motion.npz";
  { std::ofstream(path) << "this is not a zip archive at all, just text"; }
  CHECK_THROWS_AS(output::read_motion_npz(path), wf::FormatError);
  CHECK_THROWS_AS(output::read_motion_npz(dir + "/absent.npz"), wf::FormatError);
  // A truncated archive.
  output::write_motion_npz(path, random_motion(1, 4, 3));
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  CHECK_THROWS_AS(output::read_motion_npz(path), wf::FormatError);
}

TEST_CASE("invalid motion is never written") {
  const std::string dir = test::temp_dir("motion_write_bad");
  const std::string path = dir + "/motion.npz";
  auto expect_rejected = [&](const output::MotionFile& m, const std::string& fragment) {
    INFO("expected: " << fragment);
    CHECK_THROWS_WITH_AS(output::write_motion_npz(path, m), doctest::Contains(fragment.c_str()), std::invalid_argument);
    CHECK(std::filesystem::is_empty(dir));
  };
  const auto good = random_motion(2, 6, 4);
  {
    auto m = good;
    m.joints.pop_back();
    expect_rejected(m, "joints: expected (2, 2, 6, 55, 3)");
  }
  {
    auto m = good;
    m.transl[4] = NAN;
    expect_rejected(m, "transl: element 4 is NaN");
  }
  {
    auto m = good;
    m.valid[1] = 3;
    expect_rejected(m, "valid: expected 0 or 1");
  }
  {
    auto m = good;
    m.contact_valid[0] = 0.25f;
    expect_rejected(m, "contact_valid: expected 0 or 1");
  }
  {
    auto m = good;
    m.meta_json = "not json";
    expect_rejected(m, "meta: expected a JSON object");
  }
  {
    auto m = good;
    m.frames = 7;
    expect_rejected(m, "global_orient: expected (2, 2, 7, 3)");
  }
  CHECK_THROWS_AS(output::MotionFile::zeros(0, 3), std::invalid_argument);
  CHECK_THROWS_AS(output::write_motion_npz(dir + "/missing/motion.npz", good), std::exception);
  CHECK(std::filesystem::is_empty(dir));
}
