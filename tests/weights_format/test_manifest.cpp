// tests/weights_format/test_manifest.cpp — manifest parsing and writing, WeightsFile on folders and
// .npz (written by tools/reference/weights_io.py and by our writer), validation naming the first
// mismatch, and half-precision widening.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "tests/test_support.h"
#include "tests/weights_format/wf_test_util.h"
#include "weights_format/file_io.h"
#include "weights_format/manifest.h"
#include "weights_format/test_weights.h"

using namespace stacom;
using namespace stacom::wf;
namespace fs = std::filesystem;

namespace {

std::vector<TensorSpec> tiny_expected() {
  return {{"proj.weight", {3, 4}, DType::f32},
          {"proj.bias", {3}, DType::f32},
          {"norm.weight", {4}, DType::f32},
          {"proj_half.weight", {3, 4}, DType::f32},
          {"proj_bf16.weight", {3, 4}, DType::f32},
          {"mean", {4}, DType::f32},
          {"std", {4}, DType::f32},
          {"steps", {1}, DType::i64}};
}

std::string read_text(const std::string& path) {
  const std::vector<uint8_t> b = read_file(path, 1 << 24);
  return std::string(b.begin(), b.end());
}

}  // namespace

TEST_CASE("weights written by weights_io.py: folder and .npz") {
  for (const char* rel : {"weights_format/tiny_weights", "weights_format/tiny_weights.npz"}) {
    CAPTURE(rel);
    const WeightsFile w = WeightsFile::open(test::fixture_path(rel));
    CHECK(w.is_npz() == (std::string(rel).find(".npz") != std::string::npos));
    const Manifest& m = w.manifest();
    CHECK(m.architecture == "test-mlp");
    CHECK(m.config.at("d_in") == 4);
    CHECK(m.config.at("activation") == "gelu_erf");
    CHECK(m.normalisation.at("mean") == "mean");
    CHECK(m.provenance.at("seed") == 7);
    CHECK(m.tensors.size() == 8);
    CHECK(m.tensors[0].name == "proj.weight");  // state_dict order kept
    CHECK(m.find("proj_bf16.weight")->dtype == DType::bf16);
    CHECK(m.find("proj_half.weight")->dtype == DType::f16);
    w.validate(tiny_expected());
    w.verify_storage();
    // float32 tensors are the generator's values (seed 7) exactly.
    const Tensor proj = w.load("proj.weight");
    const Tensor gen = test_weight_tensor(7, "proj.weight", Shape({3, 4}));
    CHECK(test::compare(proj, gen).max_abs_diff == 0.0);
    const Tensor gamma = w.load("norm.weight");
    CHECK(test::compare(gamma, test_weight_tensor(7, "norm.weight", Shape({4}))).max_abs_diff == 0.0);
    // Widened half precision: float16 keeps ~11 bits, bfloat16 8 bits (relative rounding 2^-11, 2^-8).
    const Tensor half = w.load("proj_half.weight");
    const Tensor bf = w.load("proj_bf16.weight");
    for (int64_t i = 0; i < 12; ++i) {
      CHECK(std::fabs(half.data()[i] - gen.data()[i]) <= std::fabs(gen.data()[i]) * 0x1p-11f + 1e-7f);
      CHECK(std::fabs(bf.data()[i] - gen.data()[i]) <= std::fabs(gen.data()[i]) * 0x1p-8f);
      CHECK(bf.data()[i] == bfloat16_to_float32(float32_to_bfloat16(gen.data()[i])));  // same rounding as ours
    }
    CHECK(w.read("steps").to_int64() == std::vector<int64_t>{30});
  }
}

TEST_CASE("our writer: folder and .npz round trip through WeightsFile, replacing an existing folder") {
  const std::string dir = test::temp_dir("weights_write");
  Manifest m;
  m.architecture = "test-mlp";
  m.config = {{"d", 8}, {"eps", 1e-5}};
  m.normalisation = {{"mean", "stats.mean"}};
  m.provenance = {{"script", "test"}};
  NamedArrays tensors;
  tensors.emplace_back("z.weight", test_weight_array(3, "z.weight", {8, 8}));
  tensors.emplace_back("a.bias", test_weight_array(3, "a.bias", {8}));
  tensors.emplace_back("stats.mean", test_weight_array(3, "stats.mean", {8}));
  for (bool as_npz : {false, true}) {
    for (bool compress : {false, true}) {
      if (!as_npz && compress) continue;
      const std::string path = dir + (as_npz ? (compress ? "/w_c.npz" : "/w.npz") : "/w");
      write_weights(path, m, tensors, as_npz, compress);
      write_weights(path, m, tensors, as_npz, compress);  // replacing works too
      const WeightsFile w = WeightsFile::open(path);
      CHECK(w.manifest().tensors.size() == 3);
      CHECK(w.manifest().tensors[0].name == "z.weight");  // given order, not sorted
      CHECK(w.manifest().config == m.config);
      CHECK(w.read("a.bias").bytes == tensors[1].second.bytes);
      w.validate({{"z.weight", {8, 8}, DType::f32}});
    }
  }
  // Nothing but the outputs is left in the folder (no .tmp./.old. leftovers).
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>{"w", "w.npz", "w_c.npz"});
  // A bf16 tensor is stored as '<u2' and listed as "bfloat16".
  NamedArrays bf;
  NpyArray bits = test_weight_array(1, "b.weight", {2, 2});
  NpyArray b16;
  b16.dtype = DType::bf16;
  b16.shape = {2, 2};
  for (int i = 0; i < 4; ++i) {
    const uint16_t v = float32_to_bfloat16(bits.as<float>()[i]);
    b16.bytes.push_back(uint8_t(v));
    b16.bytes.push_back(uint8_t(v >> 8));
  }
  bf.emplace_back("b.weight", b16);
  m.normalisation = nullptr;  // "stats.mean" is not among these tensors
  write_weights(dir + "/bf", m, bf, false);
  const std::string text = read_text(dir + "/bf/manifest.json");
  CHECK(text.find("\"bfloat16\"") != std::string::npos);
  CHECK(read_npy(dir + "/bf/b.weight.npy").dtype == DType::u16);
  CHECK(WeightsFile::open(dir + "/bf").load("b.weight").data()[0] ==
        bfloat16_to_float32(float32_to_bfloat16(bits.as<float>()[0])));
  // Refuses to replace something that is not a weights folder.
  fs::create_directories(dir + "/not_weights");
  testutil::require_format_error([&] { write_weights(dir + "/not_weights", m, tensors, false); }, "not_weights",
                                 "write");
}

TEST_CASE("manifest_to_json and parse_manifest round trip") {
  Manifest m;
  m.architecture = "arch";
  m.config = {{"layers", 2}, {"nested", {{"a", {1, 2, 3}}}}};
  m.bps = {{"basis", "bps"}, {"seed", 42}};
  m.tensors = {{"bps", {1024, 3}, DType::f32}, {"flag", {}, DType::b1}};
  const Manifest back = parse_manifest(manifest_to_json(m), "m.json");
  CHECK(back.architecture == "arch");
  CHECK(back.config == m.config);
  CHECK(back.bps == m.bps);
  CHECK(back.normalisation.is_null());
  REQUIRE(back.tensors.size() == 2);
  CHECK(back.tensors[0].shape == std::vector<int64_t>{1024, 3});
  CHECK(back.tensors[1].dtype == DType::b1);
  CHECK(back.tensors[1].shape.empty());
}
